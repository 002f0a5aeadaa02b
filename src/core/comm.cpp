#include "fluctus/core/comm.hpp"

#include <chrono>
#include <cstdlib>
#include <limits>
#include <new>
#include <thread>

#include "fluctus/core/error.hpp"

namespace fluctus::core {

double error_timeout() {
  const char* v = std::getenv("FLUCTUS_ERROR_TIMEOUT");
  if (v == nullptr) return 60.0;
  char* end = nullptr;
  const double t = std::strtod(v, &end);
  return (end != v && t >= 0 && t < 1e9) ? t : 60.0;
}

namespace {

/// The error `e` as a fluctus::Error (a foreign exception is an internal error).
Error as_error(std::exception_ptr e) {
  try {
    std::rethrow_exception(e);
  } catch (const Error& x) {
    return x;
  } catch (const std::bad_alloc&) {
    return Error(ErrorKind::kRuntime, "", "out of memory");
  } catch (const std::exception& x) {
    return Error(ErrorKind::kRuntime, "", std::string("internal error: ") + x.what());
  } catch (...) {
    return Error(ErrorKind::kRuntime, "", "internal error: unknown exception");
  }
}

}  // namespace

#if FLUCTUS_HAVE_MPI

namespace {
void check(int rc, const char* what) {
  if (rc != MPI_SUCCESS) throw Error(ErrorKind::kRuntime, "MPI", std::string(what) + " failed");
}

MPI_Comm g_world_control = MPI_COMM_NULL;  // made and freed by MpiSession
}  // namespace

Comm Comm::world() { return Comm(MPI_COMM_WORLD, g_world_control); }

int Comm::rank() const {
  int r = 0;
  check(MPI_Comm_rank(comm_, &r), "MPI_Comm_rank");
  return r;
}
int Comm::size() const {
  int s = 1;
  check(MPI_Comm_size(comm_, &s), "MPI_Comm_size");
  return s;
}
void Comm::barrier() const { check(MPI_Barrier(comm_), "MPI_Barrier"); }

double Comm::sum(double x) const {
  double r = 0;
  check(MPI_Allreduce(&x, &r, 1, MPI_DOUBLE, MPI_SUM, comm_), "MPI_Allreduce");
  return r;
}
double Comm::min(double x) const {
  double r = 0;
  check(MPI_Allreduce(&x, &r, 1, MPI_DOUBLE, MPI_MIN, comm_), "MPI_Allreduce");
  return r;
}
double Comm::max(double x) const {
  double r = 0;
  check(MPI_Allreduce(&x, &r, 1, MPI_DOUBLE, MPI_MAX, comm_), "MPI_Allreduce");
  return r;
}
std::int64_t Comm::sum(std::int64_t x) const {
  std::int64_t r = 0;
  check(MPI_Allreduce(&x, &r, 1, MPI_INT64_T, MPI_SUM, comm_), "MPI_Allreduce");
  return r;
}
std::int64_t Comm::max(std::int64_t x) const {
  std::int64_t r = 0;
  check(MPI_Allreduce(&x, &r, 1, MPI_INT64_T, MPI_MAX, comm_), "MPI_Allreduce");
  return r;
}
bool Comm::any(bool flag) const {
  int in = flag ? 1 : 0, out = 0;
  check(MPI_Allreduce(&in, &out, 1, MPI_INT, MPI_LOR, comm_), "MPI_Allreduce");
  return out != 0;
}
void Comm::sum_in_place(std::vector<double>& values) const {
  if (values.empty()) return;
  check(MPI_Allreduce(MPI_IN_PLACE, values.data(), static_cast<int>(values.size()), MPI_DOUBLE,
                      MPI_SUM, comm_),
        "MPI_Allreduce");
}
std::string Comm::broadcast(const std::string& s, int root) const {
  long long n = static_cast<long long>(s.size());
  check(MPI_Bcast(&n, 1, MPI_LONG_LONG, root, comm_), "MPI_Bcast");
  std::string out = rank() == root ? s : std::string(static_cast<std::size_t>(n), '\0');
  if (n > 0) check(MPI_Bcast(out.data(), static_cast<int>(n), MPI_CHAR, root, comm_), "MPI_Bcast");
  return out;
}
std::vector<double> Comm::all_gather(double x) const {
  std::vector<double> out(static_cast<std::size_t>(size()));
  check(MPI_Allgather(&x, 1, MPI_DOUBLE, out.data(), 1, MPI_DOUBLE, comm_), "MPI_Allgather");
  return out;
}

void Comm::settle(std::exception_ptr error) const {
  if (size() == 1) {
    if (error) throw as_error(error).as_collective();
    return;
  }
  const MPI_Comm control = control_ != MPI_COMM_NULL ? control_ : comm_;
  // The lowest rank that failed (size() if none): an allreduce every rank
  // enters; a rank that failed gives up after error_timeout().
  int mine = error ? rank() : size(), first = 0;
  MPI_Request request = MPI_REQUEST_NULL;
  check(MPI_Iallreduce(&mine, &first, 1, MPI_INT, MPI_MIN, control, &request), "MPI_Iallreduce");
  if (!error) {
    check(MPI_Wait(&request, MPI_STATUS_IGNORE), "MPI_Wait");
  } else {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(error_timeout());
    int done = 0;
    while (true) {
      check(MPI_Test(&request, &done, MPI_STATUS_IGNORE), "MPI_Test");
      if (done) break;
      // Some rank does not come: it waits for this one elsewhere. This
      // rank's error is its own; the driver stops the job.
      if (std::chrono::steady_clock::now() > deadline) throw as_error(error);
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  }
  if (first >= size()) return;
  const Error mine_error = error ? as_error(error) : Error("");
  const Comm c(control);
  int kind = static_cast<int>(mine_error.kind());
  check(MPI_Bcast(&kind, 1, MPI_INT, first, control), "MPI_Bcast");
  const std::string where = c.broadcast(mine_error.where(), first);
  const std::string message = c.broadcast(mine_error.message(), first);
  throw Error(static_cast<ErrorKind>(kind), where, message).as_collective();
}

MpiSession::MpiSession(int* argc, char*** argv) {
  int initialised = 0;
  MPI_Initialized(&initialised);
  if (!initialised) {
    // fluctus never uses shared file pointers; Open MPI's ompio opens its
    // shared-file-pointer components for every file all the same, and the
    // "sm" and "lockedfile" ones overflow a buffer on long paths (a 217-byte
    // directory, a 230-byte file name). "individual" makes no file at open.
    // A user's own choice (the environment, or an MCA file) is kept.
    setenv("OMPI_MCA_sharedfp", "individual", /*overwrite=*/0);
    check(MPI_Init(argc, argv), "MPI_Init");
    owns_ = true;
  }
  if (g_world_control == MPI_COMM_NULL) check(MPI_Comm_dup(MPI_COMM_WORLD, &g_world_control), "MPI_Comm_dup");
}
MpiSession::~MpiSession() {
  int finalised = 0;
  MPI_Finalized(&finalised);
  if (!finalised && g_world_control != MPI_COMM_NULL) MPI_Comm_free(&g_world_control);
  if (owns_ && !finalised) MPI_Finalize();
}

#else  // serial build: a communicator of one rank

Comm Comm::world() { return Comm(); }
int Comm::rank() const { return 0; }
int Comm::size() const { return 1; }
void Comm::barrier() const {}
double Comm::sum(double x) const { return x; }
double Comm::min(double x) const { return x; }
double Comm::max(double x) const { return x; }
std::int64_t Comm::sum(std::int64_t x) const { return x; }
std::int64_t Comm::max(std::int64_t x) const { return x; }
bool Comm::any(bool flag) const { return flag; }
void Comm::sum_in_place(std::vector<double>&) const {}
std::string Comm::broadcast(const std::string& s, int) const { return s; }
std::vector<double> Comm::all_gather(double x) const { return {x}; }
void Comm::settle(std::exception_ptr error) const {
  if (error) throw as_error(error).as_collective();
}
MpiSession::MpiSession(int*, char***) {}
MpiSession::~MpiSession() = default;

#endif

}  // namespace fluctus::core
