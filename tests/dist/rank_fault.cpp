// A two-rank job whose rank 1 fails its part, for data_parallel_cli_test: rank 0 waits in a
// sum (with a 2 s timeout) that rank 1 never joins, because rank 1
//   stall: sleeps for a minute (a rank that hangs);
//   die:   exits at once without a word to MPI (a rank that crashed).
// Rank 0 must end the job with the timeout's message (or mpirun must, for a dead rank) long
// before rank 1's minute is over.
#include <unistd.h>

#include <cstdio>
#include <cstring>

#include "dist/ranks.hpp"

int main(int argc, char** argv) {
  casg::dist::Session mpi(argc, argv);
  casg::dist::Ranks& ranks = casg::dist::Ranks::world();
  const bool die = argc > 1 && std::strcmp(argv[1], "die") == 0;
  ranks.set_timeout(2);
  if (ranks.rank() == 1) {
    if (die) _exit(3);
    sleep(60);
    return 0;
  }
  float value = 1;
  ranks.sum(&value, 1, "rank 1's value");
  std::printf("rank 0 got a sum it should not have: %g\n", value);
  return 0;
}
