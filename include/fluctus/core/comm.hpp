/// \file comm.hpp
/// \brief A thin handle on an MPI communicator, with a serial fallback when MPI is off.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "fluctus/core/version.hpp"

#if FLUCTUS_HAVE_MPI
#include <mpi.h>
#endif

namespace fluctus::core {

/// \brief Non-owning handle on a communicator. Every reduction is collective
/// over the communicator; with MPI compiled out it is a one-rank communicator.
class Comm {
 public:
  /// \brief The world communicator (MPI must be initialised, see MpiSession).
  [[nodiscard]] static Comm world();
#if FLUCTUS_HAVE_MPI
  explicit Comm(MPI_Comm comm) : comm_(comm) {}
  [[nodiscard]] MPI_Comm native() const noexcept { return comm_; }
#endif

  [[nodiscard]] int rank() const;
  [[nodiscard]] int size() const;
  [[nodiscard]] bool is_root() const { return rank() == 0; }
  void barrier() const;

  [[nodiscard]] double sum(double x) const;
  [[nodiscard]] double min(double x) const;
  [[nodiscard]] double max(double x) const;
  [[nodiscard]] std::int64_t sum(std::int64_t x) const;
  [[nodiscard]] std::int64_t max(std::int64_t x) const;
  /// \brief True on every rank if `flag` is true on any rank.
  [[nodiscard]] bool any(bool flag) const;
  /// \brief Element-wise sum over ranks, in place.
  void sum_in_place(std::vector<double>& values) const;
  /// \brief The string of rank `root`, on every rank.
  [[nodiscard]] std::string broadcast(const std::string& s, int root = 0) const;
  /// \brief Every rank's value, gathered on every rank (index = rank).
  [[nodiscard]] std::vector<double> all_gather(double x) const;

 private:
#if FLUCTUS_HAVE_MPI
  MPI_Comm comm_ = MPI_COMM_NULL;
#else
  Comm() = default;
#endif
};

/// \brief Initialises MPI if nobody has, and finalises it on destruction if it
/// did. One per program, in main().
class MpiSession {
 public:
  MpiSession(int* argc, char*** argv);
  ~MpiSession();
  MpiSession(const MpiSession&) = delete;
  MpiSession& operator=(const MpiSession&) = delete;

 private:
  bool owns_ = false;
};

}  // namespace fluctus::core
