/// \file field.hpp
/// \brief Structure-of-arrays field storage with ghost layers, cell- or face-centred.
#pragma once

#include <array>
#include <memory>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "fluctus/core/grid.hpp"

namespace fluctus::core {

/// \brief Where the values of a field sit in a cell. `stagger[d] = 1` shifts the
/// field by half a cell to the low faces along d: (0,0,0) is cell-centred,
/// (1,0,0) sits on x-faces, (1,1,0) on z-edges (2D: nodes).
struct Centering {
  std::array<int, 3> stagger{0, 0, 0};

  [[nodiscard]] static Centering cell() { return {}; }
  [[nodiscard]] static Centering face(int d) {
    Centering c;
    c.stagger[static_cast<std::size_t>(d)] = 1;
    return c;
  }
  friend bool operator==(const Centering&, const Centering&) = default;
};

/// \brief Shape of a rank's part of a field. Along d, local indices run over
/// [-ghost, n + stagger + ghost); the owned values are [0, n), plus the top
/// face n of a staggered field on a non-periodic domain face (owned_extent()).
/// Inactive directions (one global cell) get no ghosts.
struct FieldLayout {
  Box box;                            ///< the rank's cells, in global indices
  std::array<int, 3> ghost{0, 0, 0};  ///< ghost width per direction
  Centering centering;
  std::array<int, 3> owned_extent{1, 1, 1};  ///< values this rank writes to a file, per direction

  [[nodiscard]] int extent(int d) const { return box.n[d] + centering.stagger[d] + 2 * ghost[d]; }
  [[nodiscard]] std::size_t volume() const {
    return static_cast<std::size_t>(extent(0)) * static_cast<std::size_t>(extent(1)) *
           static_cast<std::size_t>(extent(2));
  }
};

/// \brief `ncomp` named components of doubles on one layout, each component
/// contiguous (structure of arrays, x fastest) and 64-byte aligned.
class Field {
 public:
  Field() = default;
  Field(const FieldLayout& layout, std::vector<std::string> names);

  [[nodiscard]] const FieldLayout& layout() const { return layout_; }
  [[nodiscard]] int num_components() const { return static_cast<int>(names_.size()); }
  [[nodiscard]] const std::vector<std::string>& names() const { return names_; }
  /// \brief Index of the component named `name`; throws if there is none.
  [[nodiscard]] int component_index(const std::string& name) const;

  /// \brief Offset of local index (i, j, k) within a component; (0,0,0) is the
  /// first owned value, ghosts have negative indices.
  [[nodiscard]] std::ptrdiff_t index(int i, int j, int k) const {
    return ((static_cast<std::ptrdiff_t>(k) + g_[2]) * ext_[1] + (j + g_[1])) * ext_[0] +
           (i + g_[0]);
  }
  /// \brief Distance in memory between neighbours along d.
  [[nodiscard]] std::ptrdiff_t stride(int d) const { return stride_[d]; }

  [[nodiscard]] double* component(int c) { return data_.data() + static_cast<std::size_t>(c) * padded_; }
  [[nodiscard]] const double* component(int c) const {
    return data_.data() + static_cast<std::size_t>(c) * padded_;
  }
  /// \brief Pointer to the first owned value of component c: `origin(c)[index offset]`.
  [[nodiscard]] double* origin(int c) { return component(c) + index(0, 0, 0); }
  [[nodiscard]] const double* origin(int c) const { return component(c) + index(0, 0, 0); }

  [[nodiscard]] double& operator()(int c, int i, int j, int k) { return component(c)[index(i, j, k)]; }
  [[nodiscard]] double operator()(int c, int i, int j, int k) const {
    return component(c)[index(i, j, k)];
  }
  /// \brief Access by global index (must lie in this rank's local range, ghosts included).
  [[nodiscard]] double& at_global(int c, int gi, int gj, int gk) {
    const auto& lo = layout_.box.lo;
    return (*this)(c, gi - lo[0], gj - lo[1], gk - lo[2]);
  }
  [[nodiscard]] double at_global(int c, int gi, int gj, int gk) const {
    const auto& lo = layout_.box.lo;
    return (*this)(c, gi - lo[0], gj - lo[1], gk - lo[2]);
  }

  void fill(double value);
  /// \brief Copies the owned values of component c into `out` (x fastest) and returns the count.
  std::size_t copy_owned(int c, std::vector<double>& out) const;
  /// \brief Sets the owned values of component c from `in` (x fastest, owned_extent shape).
  void set_owned(int c, const std::vector<double>& in);
  /// \brief Elements per component including padding (the distance between components).
  [[nodiscard]] std::size_t component_stride() const { return padded_; }

 private:
  struct AlignedDeleter {
    void operator()(double* p) const noexcept;
  };
  class Buffer {
   public:
    Buffer() = default;
    explicit Buffer(std::size_t n);
    Buffer(const Buffer& o);
    Buffer& operator=(const Buffer& o);
    Buffer(Buffer&&) noexcept = default;
    Buffer& operator=(Buffer&&) noexcept = default;
    ~Buffer() = default;
    [[nodiscard]] double* data() { return p_.get(); }
    [[nodiscard]] const double* data() const { return p_.get(); }
    [[nodiscard]] std::size_t size() const { return n_; }

   private:
    std::unique_ptr<double[], AlignedDeleter> p_;
    std::size_t n_ = 0;
  };

  FieldLayout layout_;
  std::vector<std::string> names_;
  std::array<int, 3> g_{0, 0, 0};
  std::array<std::ptrdiff_t, 3> ext_{1, 1, 1};
  std::array<std::ptrdiff_t, 3> stride_{1, 1, 1};
  std::size_t padded_ = 0;
  Buffer data_;
};

}  // namespace fluctus::core
