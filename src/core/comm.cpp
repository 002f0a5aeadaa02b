#include "fluctus/core/comm.hpp"

#include <limits>

#include "fluctus/core/error.hpp"

namespace fluctus::core {

#if FLUCTUS_HAVE_MPI

namespace {
void check(int rc, const char* what) {
  if (rc != MPI_SUCCESS) throw Error(ErrorKind::kRuntime, "MPI", std::string(what) + " failed");
}
}  // namespace

Comm Comm::world() { return Comm(MPI_COMM_WORLD); }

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

MpiSession::MpiSession(int* argc, char*** argv) {
  int initialised = 0;
  MPI_Initialized(&initialised);
  if (!initialised) {
    check(MPI_Init(argc, argv), "MPI_Init");
    owns_ = true;
  }
}
MpiSession::~MpiSession() {
  int finalised = 0;
  MPI_Finalized(&finalised);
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
MpiSession::MpiSession(int*, char***) {}
MpiSession::~MpiSession() = default;

#endif

}  // namespace fluctus::core
