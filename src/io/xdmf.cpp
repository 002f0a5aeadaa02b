#include "fluctus/io/xdmf.hpp"

#include <hdf5.h>

#include <charconv>
#include <filesystem>
#include <fstream>
#include <system_error>
#include <vector>

#include "fluctus/core/error.hpp"
#include "fluctus/io/h5_file.hpp"
#include "fluctus/io/output.hpp"

namespace fluctus::io {

namespace {

/// A one-rank communicator: the sidecar is made by rank 0 alone.
core::Comm self_comm() {
#if FLUCTUS_HAVE_MPI
  return core::Comm(MPI_COMM_SELF);
#else
  return core::Comm::world();
#endif
}

/// Shortest text that reads back as the same double.
std::string num(double v) {
  char buf[64];
  const auto [end, ec] = std::to_chars(buf, buf + sizeof buf, v);
  return ec == std::errc() ? std::string(buf, end) : std::string("nan");
}

std::string xml_escape(const std::string& s) {
  std::string o;
  for (char c : s) {
    switch (c) {
      case '&': o += "&amp;"; break;
      case '<': o += "&lt;"; break;
      case '>': o += "&gt;"; break;
      case '"': o += "&quot;"; break;
      case '\'': o += "&apos;"; break;
      default: o += c;
    }
  }
  return o;
}

/// Text safe inside an XML comment (which may not contain "--").
std::string comment_safe(std::string s) {
  for (std::size_t p = s.find("--"); p != std::string::npos; p = s.find("--", p)) s.replace(p, 2, "- -");
  return s;
}

std::string dims_text(const std::vector<std::uint64_t>& d, std::uint64_t add) {
  std::string t;
  for (std::size_t i = 0; i < d.size(); ++i) {
    if (i) t += ' ';
    t += std::to_string(d[i] + add);
  }
  return t;
}

std::string triple(const std::vector<double>& v) {
  return num(v[0]) + " " + num(v[1]) + " " + num(v[2]);
}

/// Element size in bytes if `path` is a floating-point dataset, else 0.
std::size_t float_dataset_size(const H5File& f, const std::string& path) {
  const hid_t obj = H5Oopen(f.id(), path.c_str(), H5P_DEFAULT);
  if (obj < 0) throw Error(ErrorKind::kIo, f.path(), "H5Oopen failed for " + path);
  std::size_t size = 0;
  if (H5Iget_type(obj) == H5I_DATASET) {
    const hid_t t = H5Dget_type(obj);
    if (t >= 0) {
      if (H5Tget_class(t) == H5T_FLOAT) size = H5Tget_size(t);
      H5Tclose(t);
    }
  }
  H5Oclose(obj);
  return size;
}

/// One iteration's Grid element (or only comments when nothing is cell-centred).
std::string iteration_grid(const H5File& f, std::int64_t step, const std::string& h5_name,
                           const std::string& indent) {
  const std::string it = iteration_path(step);
  const std::string meshes = it + "/meshes";
  std::string attributes, comments;
  std::vector<std::uint64_t> cells;  // (nz, ny, nx) of the cell-centred mesh
  std::vector<double> spacing{1, 1, 1}, offset{0, 0, 0};
  const std::vector<std::string> names = f.exists(meshes) ? f.children(meshes) : std::vector<std::string>{};
  for (const std::string& name : names) {
    const std::string path = meshes + "/" + name;
    const std::size_t precision = float_dataset_size(f, path);
    if (precision == 0) {
      comments += indent + "  <!-- not a floating-point dataset, not shown: " + comment_safe(path) + " -->\n";
      continue;
    }
    const std::vector<std::uint64_t> shape = f.shape(path);
    const std::vector<double> position = f.has_attribute(path, "position")
                                             ? f.read_attribute_doubles(path, "position")
                                             : std::vector<double>{};
    if (shape.size() != 3 || position != std::vector<double>{0.5, 0.5, 0.5}) {
      comments += indent + "  <!-- not cell-centred, not shown: " + comment_safe(path);
      if (position.size() == 3) comments += " (position z,y,x = " + triple(position) + ")";
      comments += " -->\n";
      continue;
    }
    if (cells.empty()) {
      cells = shape;
      if (f.has_attribute(path, "gridSpacing")) spacing = f.read_attribute_doubles(path, "gridSpacing");
      if (f.has_attribute(path, "gridGlobalOffset"))
        offset = f.read_attribute_doubles(path, "gridGlobalOffset");
      if (spacing.size() != 3 || offset.size() != 3)
        throw Error(ErrorKind::kIo, f.path(), "mesh " + path + " has no 3-D gridSpacing/gridGlobalOffset");
    } else if (shape != cells) {
      comments += indent + "  <!-- shape (" + dims_text(shape, 0) + ") differs from the grid's, not shown: " +
                  comment_safe(path) + " -->\n";
      continue;
    }
    attributes += indent + "  <Attribute Name=\"" + xml_escape(name) +
                  "\" AttributeType=\"Scalar\" Center=\"Cell\">\n" + indent +
                  "    <DataItem Dimensions=\"" + dims_text(shape, 0) + "\" NumberType=\"Float\" Precision=\"" +
                  std::to_string(precision) + "\" Format=\"HDF\">" + xml_escape(h5_name) + ":" +
                  xml_escape(path) + "</DataItem>\n" + indent + "  </Attribute>\n";
  }
  if (cells.empty())
    return indent + "<!-- iteration " + std::to_string(step) + ": no cell-centred mesh -->\n" + comments;
  const double time = f.has_attribute(it, "time") ? f.read_attribute_double(it, "time") : 0.0;
  std::string g;
  g += indent + "<Grid Name=\"step_" + std::to_string(step) + "\" GridType=\"Uniform\">\n";
  g += indent + "  <Time Value=\"" + num(time) + "\"/>\n";
  g += indent + "  <Topology TopologyType=\"3DCoRectMesh\" Dimensions=\"" + dims_text(cells, 1) + "\"/>\n";
  g += indent + "  <Geometry GeometryType=\"ORIGIN_DXDYDZ\">\n";
  g += indent + "    <DataItem Name=\"Origin\" Dimensions=\"3\" NumberType=\"Float\" Precision=\"8\" Format=\"XML\">" +
       triple(offset) + "</DataItem>\n";
  g += indent + "    <DataItem Name=\"Spacing\" Dimensions=\"3\" NumberType=\"Float\" Precision=\"8\" Format=\"XML\">" +
       triple(spacing) + "</DataItem>\n";
  g += indent + "  </Geometry>\n";
  g += attributes + comments;
  g += indent + "</Grid>\n";
  return g;
}

}  // namespace

std::string xdmf_path(const std::string& h5_path) {
  std::filesystem::path p(h5_path);
  if (p.extension() == ".h5") return p.replace_extension(".xmf").string();
  return h5_path + ".xmf";
}

std::string xdmf_text(const std::string& h5_path) {
  const H5File f = H5File::open(h5_path, self_comm());
  const std::string h5_name = std::filesystem::path(h5_path).filename().string();
  const std::vector<std::int64_t> steps = iterations(f);
  std::string body;
  if (steps.size() == 1) {
    body = iteration_grid(f, steps[0], h5_name, "    ");
  } else if (!steps.empty()) {
    body = "    <Grid Name=\"iterations\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
    for (const std::int64_t s : steps) body += iteration_grid(f, s, h5_name, "      ");
    body += "    </Grid>\n";
  } else {
    body = "    <!-- no iterations under /data -->\n";
  }
  return "<?xml version=\"1.0\" ?>\n<!DOCTYPE Xdmf SYSTEM \"Xdmf.dtd\" []>\n<Xdmf Version=\"2.0\">\n"
         "  <Domain>\n" +
         body + "  </Domain>\n</Xdmf>\n";
}

std::string write_xdmf(const std::string& h5_path, core::Comm comm) {
  const std::string path = xdmf_path(h5_path);
  std::string err;
  if (comm.is_root()) {
    try {
      const std::string text = xdmf_text(h5_path);
      const std::string part = partial_name(path);
      {
        std::ofstream out(part, std::ios::binary | std::ios::trunc);
        out << text;
        out.close();
        if (!out) err = "cannot write " + part;
      }
      std::error_code ec;
      if (err.empty()) std::filesystem::rename(part, path, ec);
      if (ec) err = "cannot rename " + part + " to " + path + ": " + ec.message();
      if (!err.empty()) std::filesystem::remove(part, ec);
    } catch (const Error& e) {
      err = e.message();
    } catch (const std::exception& e) {
      err = e.what();
    }
  }
  err = comm.broadcast(err);
  if (!err.empty()) throw Error(ErrorKind::kIo, h5_path, err);
  return path;
}

}  // namespace fluctus::io
