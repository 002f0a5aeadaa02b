/// \file huge_pages.cpp
/// \brief allocate_large / deallocate_large: 2 MiB-aligned anonymous mappings marked for THP.
#include "fluctus/core/huge_pages.hpp"

#include <cstdint>

#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace fluctus::core {

#if defined(__linux__) && defined(MADV_HUGEPAGE)

namespace {
constexpr std::size_t kPage = 4096;
std::size_t mapped_bytes(std::size_t bytes) { return (bytes + kPage - 1) / kPage * kPage; }
}  // namespace

void* allocate_large(std::size_t bytes) {
  if (bytes < kHugePageBytes) return ::operator new(bytes);
  const std::size_t len = mapped_bytes(bytes);
  // Map one huge page more than needed, then give back the unaligned head and the tail.
  const std::size_t span = len + kHugePageBytes;
  void* raw = mmap(nullptr, span, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
  if (raw == MAP_FAILED) throw std::bad_alloc();
  const auto base = reinterpret_cast<std::uintptr_t>(raw);
  const std::uintptr_t start = (base + kHugePageBytes - 1) & ~(std::uintptr_t{kHugePageBytes} - 1);
  if (start > base) munmap(raw, start - base);
  const std::uintptr_t end = start + len;
  if (base + span > end) munmap(reinterpret_cast<void*>(end), base + span - end);
  // Advice only: a kernel without THP leaves ordinary pages, which is correct.
  madvise(reinterpret_cast<void*>(start), len, MADV_HUGEPAGE);
  return reinterpret_cast<void*>(start);
}

void deallocate_large(void* p, std::size_t bytes) noexcept {
  if (p == nullptr) return;
  if (bytes < kHugePageBytes) {
    ::operator delete(p);
    return;
  }
  munmap(p, mapped_bytes(bytes));
}

#else

void* allocate_large(std::size_t bytes) { return ::operator new(bytes); }
void deallocate_large(void* p, std::size_t /*bytes*/) noexcept { ::operator delete(p); }

#endif

}  // namespace fluctus::core
