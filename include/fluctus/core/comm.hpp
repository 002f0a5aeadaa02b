/// \file comm.hpp
/// \brief A thin handle on an MPI communicator, with a serial fallback when MPI is off.
#pragma once

#include <cstdint>
#include <exception>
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
  /// \brief A communicator with its control communicator: a duplicate of it
  /// (same group, separate matching) that only agree() uses, so an agreement
  /// can never be matched with a collective that another rank is blocked in.
  Comm(MPI_Comm comm, MPI_Comm control) : comm_(comm), control_(control) {}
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

  /// \brief Runs `f` on every rank and agrees on whether it threw anywhere.
  ///
  /// Collective. If `f` threw on any rank, every rank throws the same Error:
  /// the one of the lowest rank that failed, marked Error::collective() (a
  /// non-fluctus exception becomes kRuntime "internal error: ..."). A rank
  /// that failed waits at most error_timeout() seconds for the others to
  /// arrive (they may be blocked elsewhere, waiting for it); past that it
  /// throws its own error, not collective, and the driver stops the job. Put
  /// agreement points where every rank runs the same code, between pieces
  /// that may fail on some ranks only.
  template <class F>
  void agree(F&& f) const {
    std::exception_ptr e;
    try {
      f();
    } catch (...) {
      e = std::current_exception();
    }
    settle(e);
  }
  /// \brief The agreement of agree() for an error already caught (null: none
  /// on this rank). Returns only if no rank failed.
  void settle(std::exception_ptr error) const;

 private:
#if FLUCTUS_HAVE_MPI
  MPI_Comm comm_ = MPI_COMM_NULL;
  MPI_Comm control_ = MPI_COMM_NULL;
#else
  Comm() = default;
#endif
};

/// \brief Seconds a rank that failed waits in Comm::agree for the others:
/// the environment variable FLUCTUS_ERROR_TIMEOUT, 60 if unset or invalid.
[[nodiscard]] double error_timeout();

/// \brief Initialises MPI if nobody has, and finalises it on destruction if it
/// did. One per program, in main(). It also makes the control communicator
/// of Comm::world() (see Comm::agree).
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
