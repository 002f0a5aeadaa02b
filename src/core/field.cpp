#include "fluctus/core/field.hpp"

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <new>

#include "fluctus/core/error.hpp"

namespace fluctus::core {

namespace {
constexpr std::size_t kAlign = 64;                          // bytes: one cache line, one AVX-512 vector
constexpr std::size_t kPad = kAlign / sizeof(double);       // so every component starts aligned
}  // namespace

void Field::AlignedDeleter::operator()(double* p) const noexcept { std::free(p); }

Field::Buffer::Buffer(std::size_t n) : n_(n) {
  const std::size_t bytes = std::max<std::size_t>(kAlign, (n * sizeof(double) + kAlign - 1) / kAlign * kAlign);
  void* p = std::aligned_alloc(kAlign, bytes);
  if (p == nullptr) throw std::bad_alloc();
  p_.reset(static_cast<double*>(p));
  std::fill_n(p_.get(), n_, 0.0);
}
Field::Buffer::Buffer(const Buffer& o) : Buffer(o.n_) {
  if (n_ > 0) std::memcpy(p_.get(), o.p_.get(), n_ * sizeof(double));
}
Field::Buffer& Field::Buffer::operator=(const Buffer& o) {
  if (this != &o) *this = Buffer(o);
  return *this;
}

Field::Field(const FieldLayout& layout, std::vector<std::string> names)
    : layout_(layout), names_(std::move(names)) {
  if (names_.empty()) throw Error("Field: at least one component is needed");
  for (int d = 0; d < 3; ++d) {
    g_[d] = layout_.ghost[d];
    ext_[d] = layout_.extent(d);
  }
  stride_ = {1, ext_[0], ext_[0] * ext_[1]};
  padded_ = (layout_.volume() + kPad - 1) / kPad * kPad;
  data_ = Buffer(padded_ * names_.size());
}

int Field::component_index(const std::string& name) const {
  const auto it = std::find(names_.begin(), names_.end(), name);
  if (it == names_.end()) throw Error("Field: no component named '" + name + "'");
  return static_cast<int>(it - names_.begin());
}

void Field::fill(double value) { std::fill_n(data_.data(), data_.size(), value); }

std::size_t Field::copy_owned(int c, std::vector<double>& out) const {
  const auto& e = layout_.owned_extent;
  out.resize(static_cast<std::size_t>(e[0]) * e[1] * e[2]);
  std::size_t m = 0;
  const double* src = component(c);
  for (int k = 0; k < e[2]; ++k)
    for (int j = 0; j < e[1]; ++j)
      for (int i = 0; i < e[0]; ++i) out[m++] = src[index(i, j, k)];
  return m;
}

void Field::set_owned(int c, const std::vector<double>& in) {
  const auto& e = layout_.owned_extent;
  if (in.size() != static_cast<std::size_t>(e[0]) * e[1] * e[2])
    throw Error("Field::set_owned: size mismatch for component '" + names_[c] + "'");
  std::size_t m = 0;
  double* dst = component(c);
  for (int k = 0; k < e[2]; ++k)
    for (int j = 0; j < e[1]; ++j)
      for (int i = 0; i < e[0]; ++i) dst[index(i, j, k)] = in[m++];
}

}  // namespace fluctus::core
