/// \file flux_register.hpp
/// \brief The time-integrated fluxes of an LLNS step through a set of faces,
/// and the AMAR reflux that swaps them for the particles' (docs/theory.md §5).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "fluctus/core/decomposition.hpp"
#include "fluctus/core/face_set.hpp"
#include "fluctus/core/field.hpp"

namespace fluctus::llns {

/// \brief Records, per face of a core::FaceSet and conserved component, the
/// flux of the last step exactly as the RK3 combination applied it,
/// Φ = Δt (F₁/6 + F₂/6 + 2F₃/3), stochastic part included, in conserved-quantity
/// units per face area (so a cell next to the face changed by ±Φ/Δx_axis); Φ is
/// along +axis. Like AMReX's FluxRegister; the schemes (CollocatedRK3,
/// StaggeredRK3) own one and fill it every advance().
///
/// A rank holds the value of every face that touches one of its cells (the low
/// or the high face of an owned cell; both ranks of a shared face compute the
/// same flux, bitwise); the face's owner — the rank of the cell above it, or of
/// the cell below for the top face of a non-periodic direction — is the one
/// rank that counts it in sums over ranks.
///
/// Where a face sits for each component is the scheme's: for the staggered
/// momentum j_a the register face (d, I) is the low d-face of the control
/// volume of the j_a value at index I (StaggeredRK3). For both schemes the cell
/// (or control volume) next to face (d, I) is index I − e_d below and I above.
class FluxRegister {
 public:
  static constexpr int kMaxComp = 6;  ///< values per face: ρ, j_x, j_y, j_z, E, ρc

  /// \brief A face's value as a scheme reads it: face number `n` is the low
  /// `axis`-face of local (ghosted-field) index `index`; index[axis] may be the
  /// block's size (its top face).
  struct LocalFace {
    std::size_t n = 0;
    std::array<int, 3> index{};
  };

  /// \brief An empty register on `decomposition` (which must outlive it).
  explicit FluxRegister(const core::Decomposition& decomposition);

  /// \brief Records through `faces` (of the decomposition's grid) from the next
  /// step on; the values are zeroed.
  void set_faces(const core::FaceSet& faces);
  [[nodiscard]] const core::FaceSet& faces() const { return faces_; }
  [[nodiscard]] std::size_t size() const { return face_.size(); }
  [[nodiscard]] bool empty() const { return face_.empty(); }
  [[nodiscard]] const core::Face& face(std::size_t n) const { return face_[n]; }
  /// \brief The orientation of face `n` against the box it bounds (core::FaceRect::outward).
  [[nodiscard]] int outward(std::size_t n) const { return outward_[n]; }
  /// \brief True if this rank holds face `n`'s value (the face touches one of its cells).
  [[nodiscard]] bool local(std::size_t n) const { return holder_[n] != 0; }
  /// \brief True if this rank owns face `n` (counts it in sums over ranks).
  [[nodiscard]] bool owned(std::size_t n) const { return holder_[n] == 2; }

  /// \brief Φ of face `n`, component `c` (valid where local(n)).
  [[nodiscard]] double flux(std::size_t n, int c) const {
    return values_[n * kMaxComp + static_cast<std::size_t>(c)];
  }
  /// \brief Every value, face n's component c at n·kMaxComp + c.
  [[nodiscard]] std::span<const double> values() const { return values_; }

  /// \brief The faces of this rank normal to `axis`, for the schemes' recording loops.
  [[nodiscard]] const std::vector<LocalFace>& local_faces(int axis) const {
    return local_[static_cast<std::size_t>(axis)];
  }
  /// \brief Zeroes every value (the schemes call it at the start of a step).
  void clear();
  /// \brief Adds `value` to Φ of face `n`, component `c`.
  void add(std::size_t n, int c, double value) { values_[n * kMaxComp + static_cast<std::size_t>(c)] += value; }

  /// \brief AMAR refluxing (docs/theory.md §5): on each owned cell of U next to
  /// an oriented face, on the face's outer side (the continuum side of the box
  /// the faces bound), U ← U − Φ_H + Φ_p, i.e. U += ±(Φ_p − Φ_H)/Δx_axis with +
  /// for the cell above the face and − below; cells outside a non-periodic grid
  /// are skipped. `particle_fluxes` has the layout of values() and the same
  /// units (per face area, along +axis); components beyond U's are ignored.
  /// Φ_p = Φ_H leaves U bitwise unchanged.
  /// \throws Error if a face is unoriented or the span has the wrong size.
  void reflux(core::Field& U, std::span<const double> particle_fluxes) const;

  /// \brief What a checkpoint keeps: the face rectangles (axis, lo, n, outward;
  /// 8 integers each) and every face's values as its owner holds them (the same
  /// on every rank). Rank-count independent.
  struct Saved {
    std::vector<std::int64_t> rects;
    std::vector<double> values;
  };
  /// \brief The register as a checkpoint keeps it. Collective.
  [[nodiscard]] Saved save() const;
  /// \brief The faces and values of `saved` (from any rank count), bitwise.
  /// \throws Error if `saved` is malformed.
  void restore(const Saved& saved);

 private:
  const core::Decomposition* dec_;
  core::FaceSet faces_;
  std::vector<core::Face> face_;
  std::vector<int> outward_;
  std::vector<std::uint8_t> holder_;  ///< 0: not here, 1: held, 2: owned
  std::array<std::vector<LocalFace>, 3> local_;
  std::vector<double> values_;
};

}  // namespace fluctus::llns
