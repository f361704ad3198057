#pragma once
// The processes of one data-parallel training run (docs/TRAINING.md, "On several GPUs"). Started
// by `mpirun -np N casg train ...`, casg is N ranks of one MPI job; started plainly it is one
// rank, and everything here is a no-op. Built without MPI (CASG_MPI=OFF), a casg that mpirun
// starts on several ranks fails at once instead of running N copies that overwrite each other.
//
// Every collective waits at most timeout() for the other ranks: a rank that died or hangs makes
// the others print which wait ran out and end the whole job (MPI_Abort), never hang.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace casg::dist {

class Ranks {
 public:
  // The job's ranks, known after Session (main) started them; one rank before or without it.
  static Ranks& world();

  int rank() const { return rank_; }
  int size() const { return size_; }
  int local_rank() const { return local_rank_; }  // among the ranks on this machine
  int local_size() const { return local_size_; }
  bool root() const { return rank_ == 0; }
  bool single() const { return size_ == 1; }

  // Seconds a collective waits for the other ranks before it ends the job (default 300).
  double timeout() const { return timeout_s_; }
  void set_timeout(double seconds);

  // Element-wise sums over the ranks, in place, identical on every rank. `what` names the wait
  // in the timeout's message.
  void sum(float* values, size_t n, const char* what);
  void sum(double* values, size_t n, const char* what);
  // Every rank gets rank 0's bytes (resized to its size).
  void broadcast(std::vector<uint8_t>& bytes, const char* what);
  // Every rank waits for the others to get here.
  void barrier(const char* what);

  // Bytes this rank has handed to collectives so far (sums count their payload once), so a
  // benchmark can report the communication volume per step.
  uint64_t bytes_reduced() const { return bytes_reduced_; }

  // Ends every rank of the job with `status` after printing `message` (one line) on stderr.
  [[noreturn]] void abort(const std::string& message, int status = 1);

 private:
  friend class Session;
  int rank_ = 0, size_ = 1, local_rank_ = 0, local_size_ = 1;
  double timeout_s_ = 300;
  uint64_t bytes_reduced_ = 0;
  bool started_ = false;
};

// MPI's lifetime: the first thing main makes and the last it destroys. Started by mpirun (its
// environment says so) it initialises MPI; otherwise it does nothing, so a plain `casg` never
// loads MPI's runtime.
class Session {
 public:
  Session(int& argc, char**& argv);
  ~Session();
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;
};

// How many ranks the launcher says this job has, from its environment (Open MPI's mpirun, MPICH /
// Intel MPI's Hydra), before or without MPI: 0 when no launcher started this process.
int launcher_size();

}  // namespace casg::dist
