/// \file xdmf.hpp
/// \brief XDMF sidecars, so ParaView (Xdmf reader) opens a field file directly.
///
/// The sidecar of `<name>.h5` is `<name>.xmf` in the same directory, written
/// from what the committed HDF5 file itself says (its openPMD mesh attributes),
/// so it can never disagree with the data. Per iteration /data/<step>:
///
///     <Grid GridType="Uniform">  one 3DCoRectMesh, node dimensions
///                                "nz+1 ny+1 nx+1", Origin and Spacing in
///                                (z, y, x) order (gridGlobalOffset, gridSpacing)
///       <Time Value="t"/>
///       <Attribute Center="Cell"> per cell-centred record (position all 0.5),
///                                DataItem "<file>.h5:/data/<step>/meshes/<name>",
///                                Dimensions "nz ny nx", Float, Precision 8
///
/// Staggered (face or edge) records are not cell data of that mesh: they are
/// left out, each named in an XML comment, e.g.
/// `<!-- not cell-centred, not shown: /data/5/meshes/u_x (position z,y,x = 0.5 0.5 0) -->`.
/// Several iterations in one file (not fluctus's layout, but valid openPMD)
/// become a Temporal collection. The HDF5 file is referred to by its base
/// name, so the pair can be moved together.
#pragma once

#include <string>

#include "fluctus/core/comm.hpp"

namespace fluctus::io {

/// \brief `<name>.xmf` next to `<name>.h5` (any other name gets ".xmf" appended).
[[nodiscard]] std::string xdmf_path(const std::string& h5_path);

/// \brief The XDMF text describing the openPMD meshes of a committed file.
/// Local: opens the file on this rank alone. \throws Error(kIo, h5_path, ...).
[[nodiscard]] std::string xdmf_text(const std::string& h5_path);

/// \brief Writes xdmf_path(h5_path) for a committed field file (rank 0 reads
/// the file and writes `<xmf>.part`, then renames it) and returns its path.
/// Collective: every rank gets the same result or the same Error.
std::string write_xdmf(const std::string& h5_path, core::Comm comm);

}  // namespace fluctus::io
