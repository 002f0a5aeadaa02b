/// \file particle_gather.hpp
/// \brief For the MPI particle tests: every particle of a distributed store
/// gathered on rank 0 in id order, and a hash of the gathered bytes.
#pragma once

#include <mpi.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <vector>

#include "fluctus/particles/particle_store.hpp"

namespace fluctus::test {

/// \brief One particle as the tests compare it (bit for bit).
struct Particle {
  std::uint64_t id;
  double x[3], v[3];
  std::uint64_t species;
};

/// \brief Every rank's records on rank 0 of `comm` (others: empty), sorted by
/// their `id` member (T trivially copyable, gathered as bytes).
template <class T>
std::vector<T> gather_sorted(const std::vector<T>& mine, MPI_Comm comm) {
  int rank = 0, size = 1;
  MPI_Comm_rank(comm, &rank);
  MPI_Comm_size(comm, &size);
  const int bytes = static_cast<int>(mine.size() * sizeof(T));
  std::vector<int> counts(static_cast<std::size_t>(size)), displs(static_cast<std::size_t>(size));
  MPI_Gather(&bytes, 1, MPI_INT, counts.data(), 1, MPI_INT, 0, comm);
  int total = 0;
  for (int r = 0; r < size; ++r) {
    displs[static_cast<std::size_t>(r)] = total;
    total += counts[static_cast<std::size_t>(r)];
  }
  std::vector<T> all(rank == 0 ? static_cast<std::size_t>(total) / sizeof(T) : 0);
  MPI_Gatherv(mine.data(), bytes, MPI_BYTE, all.data(), counts.data(), displs.data(), MPI_BYTE, 0, comm);
  std::sort(all.begin(), all.end(), [](const T& a, const T& b) { return a.id < b.id; });
  return all;
}

/// \brief Every particle of the store, on rank 0 of `comm` (others: empty), sorted by id.
inline std::vector<Particle> gather(const particles::ParticleStore& s, MPI_Comm comm) {
  std::vector<Particle> mine(s.size());
  for (std::size_t i = 0; i < s.size(); ++i) {
    mine[i].id = s.id()[i];
    for (int d = 0; d < 3; ++d) {
      mine[i].x[d] = s.x(d)[i];
      mine[i].v[d] = s.v(d)[i];
    }
    mine[i].species = s.species()[i];
  }
  return gather_sorted(mine, comm);
}

/// \brief FNV-1a over the particles' bytes (id order).
inline std::uint64_t hash(const std::vector<Particle>& ps) {
  std::uint64_t h = 0xcbf29ce484222325ull;
  for (const Particle& p : ps) {
    unsigned char b[sizeof(Particle)];
    std::memcpy(b, &p, sizeof(Particle));
    for (const unsigned char c : b) {
      h ^= c;
      h *= 0x100000001b3ull;
    }
  }
  return h;
}

}  // namespace fluctus::test
