/// \file huge_pages.hpp
/// \brief An allocator for large arrays that asks the kernel for transparent huge pages.
#pragma once

#include <cstddef>
#include <new>

namespace fluctus::core {

/// \brief Blocks of at least this many bytes are mapped at a 2 MiB boundary
/// and marked for transparent huge pages; smaller ones come from operator new.
inline constexpr std::size_t kHugePageBytes = std::size_t{2} << 20;

/// \brief Allocates `bytes` (large blocks: an anonymous mapping aligned to
/// kHugePageBytes, with madvise(MADV_HUGEPAGE) where the system has it).
/// Throws std::bad_alloc if the memory cannot be had.
[[nodiscard]] void* allocate_large(std::size_t bytes);
/// \brief Frees a block of allocate_large(bytes), with the same `bytes`.
void deallocate_large(void* p, std::size_t bytes) noexcept;

/// \brief A std::allocator for the big per-particle arrays. Streaming passes
/// over several arrays of tens of megabytes at once pay for 4 KiB pages twice:
/// a TLB miss every 512 doubles of each array, and the hardware prefetcher,
/// which stops at every 4 KiB boundary. With the kernel's THP set to
/// "madvise" (Debian's default) only marked regions get 2 MiB pages; no
/// library the project depends on provides this, hence a hand-written allocator.
/// Nothing beyond the requested bytes is backed: the tail short of a huge
/// page stays in ordinary pages.
template <class T>
struct HugePageAllocator {
  using value_type = T;
  HugePageAllocator() noexcept = default;
  template <class U>
  explicit HugePageAllocator(const HugePageAllocator<U>& /*other*/) noexcept {}
  [[nodiscard]] T* allocate(std::size_t n) {
    if (n > static_cast<std::size_t>(-1) / sizeof(T)) throw std::bad_alloc();
    return static_cast<T*>(allocate_large(n * sizeof(T)));
  }
  void deallocate(T* p, std::size_t n) noexcept { deallocate_large(p, n * sizeof(T)); }
  template <class U>
  bool operator==(const HugePageAllocator<U>& /*other*/) const noexcept {
    return true;
  }
};

}  // namespace fluctus::core
