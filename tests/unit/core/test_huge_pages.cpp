// core::HugePageAllocator: large blocks on 2 MiB boundaries, marked for
// transparent huge pages; small ones from operator new; vectors work as usual.
#include <gtest/gtest.h>

#include <cstdint>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "fluctus/core/huge_pages.hpp"

using namespace fluctus;

namespace {

// The VmFlags line of the mapping in /proc/self/smaps that holds address p
// ("" if there is no such file or mapping).
std::string vm_flags_of(const void* p) {
  std::ifstream smaps("/proc/self/smaps");
  const auto a = reinterpret_cast<std::uintptr_t>(p);
  std::string line;
  bool inside = false;
  while (std::getline(smaps, line)) {
    std::uintptr_t lo = 0, hi = 0;
    char dash = 0;
    std::istringstream head(line);
    if (head >> std::hex >> lo >> dash >> hi && dash == '-') {
      inside = lo <= a && a < hi;
      continue;
    }
    if (inside && line.rfind("VmFlags:", 0) == 0) return line;
  }
  return "";
}

}  // namespace

TEST(HugePages, LargeBlocksAreAlignedAndAdvised) {
  const std::size_t n = 3 * core::kHugePageBytes / sizeof(double) + 123;  // not a whole number of huge pages
  std::vector<double, core::HugePageAllocator<double>> a(n);
  const auto addr = reinterpret_cast<std::uintptr_t>(a.data());
  EXPECT_EQ(addr % core::kHugePageBytes, 0u);
  for (std::size_t i = 0; i < n; ++i) EXPECT_EQ(a[i], 0.0) << i;  // value-initialised, all of it mapped
  for (std::size_t i = 0; i < n; ++i) a[i] = static_cast<double>(i);
  EXPECT_EQ(a[n - 1], static_cast<double>(n - 1));
#if defined(__linux__)
  const std::string flags = vm_flags_of(a.data());
  if (flags.empty()) GTEST_SKIP() << "no /proc/self/smaps";
  // "hg": the mapping carries MADV_HUGEPAGE (whether the kernel then backs it
  // with huge pages depends on its THP setting, not on us).
  EXPECT_NE(flags.find(" hg"), std::string::npos) << flags;
#endif
}

TEST(HugePages, VectorsGrowAndCopyAcrossTheThreshold) {
  std::vector<std::uint32_t, core::HugePageAllocator<std::uint32_t>> v;
  const std::size_t n = core::kHugePageBytes / sizeof(std::uint32_t) * 2;
  for (std::size_t i = 0; i < n; ++i) v.push_back(static_cast<std::uint32_t>(i * 7));  // small, then large blocks
  auto w = v;
  ASSERT_EQ(w.size(), n);
  for (std::size_t i = 0; i < n; i += 4093) EXPECT_EQ(w[i], i * 7);
  v.clear();
  v.shrink_to_fit();
  EXPECT_EQ(w.back(), (n - 1) * 7);
}
