/// \file temp_dir.hpp
/// \brief A fresh directory under the build tree for one test, shared by every
/// rank of a communicator (named by rank 0), removed when the test ends.
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <string>

#include "fluctus/core/comm.hpp"

namespace fluctus::test {

class TempDir {
 public:
  /// \brief Collective over `comm`.
  explicit TempDir(const std::string& prefix = "t", core::Comm comm = core::Comm::world()) : comm_(comm) {
    namespace fs = std::filesystem;
    static int counter = 0;
    const auto* info = testing::UnitTest::GetInstance()->current_test_info();
    std::string name;
    if (comm_.is_root()) {
      name = (fs::path(FLUCTUS_BINARY_DIR) / "test_tmp" /
              (prefix + "_" + (info ? info->name() : "none") + "_" + std::to_string(::getpid()) + "_" +
               std::to_string(counter)))
                 .string();
      fs::remove_all(name);
      fs::create_directories(name);
    }
    ++counter;
    path_ = comm_.broadcast(name);
    comm_.barrier();
  }
  ~TempDir() {
    comm_.barrier();
    if (comm_.is_root()) {
      std::error_code ec;
      std::filesystem::remove_all(path_, ec);
    }
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;

  [[nodiscard]] const std::string& path() const { return path_; }
  [[nodiscard]] std::string file(const std::string& name) const { return path_ + "/" + name; }

 private:
  core::Comm comm_;
  std::string path_;
};

}  // namespace fluctus::test
