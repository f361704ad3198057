// What the MPI and single-process builds share (ranks_mpi.cpp, ranks_single.cpp do the rest).
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <string>

#include "core/error.hpp"
#include "dist/ranks.hpp"

namespace casg::dist {

Ranks& Ranks::world() {
  static Ranks ranks;
  return ranks;
}

void Ranks::set_timeout(double seconds) {
  check(std::isfinite(seconds) && seconds > 0,
        "--rank-timeout: must be a positive number of seconds");
  timeout_s_ = seconds;
}

int launcher_size() {
  // Open MPI's mpirun, then MPICH / Intel MPI (Hydra's PMI).
  for (const char* name : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE"})
    if (const char* v = std::getenv(name)) return std::max(1, std::atoi(v));
  return 0;
}

}  // namespace casg::dist
