// Ranks on MPI (CASG_MPI=ON). Every collective is MPI's non-blocking one, completed by polling
// with a deadline: MPI's blocking collectives wait forever for a rank that died without taking
// the job down with it (or hangs), and a training run must end with an error instead.
#include <mpi.h>
#include <sched.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <limits>

#include "dist/ranks.hpp"

namespace casg::dist {

namespace {

bool mpi_running() {
  int started = 0, finished = 0;
  MPI_Initialized(&started);
  MPI_Finalized(&finished);
  return started && !finished;
}

// Elements one MPI call is given at most: its counts are ints, and a count near INT_MAX overflows
// byte sizes inside some MPI implementations.
constexpr size_t kMaxCount = size_t(std::numeric_limits<int>::max()) / 16;

// Completes `request`, or ends the job when the other ranks do not answer within the timeout.
void wait_for(Ranks& r, MPI_Request& request, const char* what) {
  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::duration<double>(r.timeout());
  for (uint64_t polls = 0;; ++polls) {
    int done = 0;
    MPI_Test(&request, &done, MPI_STATUS_IGNORE);
    if (done) return;
    // Yielding keeps MPI progressing the transfer (each test moves it on) without holding a
    // core another process on this machine needs.
    sched_yield();
    if (polls % 1024 == 1023 && std::chrono::steady_clock::now() > deadline)
      r.abort("no answer from the other ranks for " + std::to_string(int(r.timeout())) +
              " s while waiting for " + what +
              " (a rank died or hangs; --rank-timeout sets the wait)");
  }
}

template <class T>
void sum_as(Ranks& r, T* values, size_t n, MPI_Datatype type, const char* what) {
  for (size_t at = 0; at < n; at += kMaxCount) {
    MPI_Request request;
    MPI_Iallreduce(MPI_IN_PLACE, values + at, int(std::min(kMaxCount, n - at)), type, MPI_SUM,
                   MPI_COMM_WORLD, &request);
    wait_for(r, request, what);
  }
}

}  // namespace

Session::Session(int& argc, char**& argv) {
  Ranks& r = Ranks::world();
  if (launcher_size() == 0) return;  // no launcher: one rank, and MPI's runtime never loaded
  // Funneled: only the main thread calls MPI; the CPU backend's pool threads never do.
  int provided = 0;
  MPI_Init_thread(&argc, &argv, MPI_THREAD_FUNNELED, &provided);
  // Errors end the job with MPI's message rather than returning codes nobody could act on.
  MPI_Comm_set_errhandler(MPI_COMM_WORLD, MPI_ERRORS_ARE_FATAL);
  MPI_Comm_rank(MPI_COMM_WORLD, &r.rank_);
  MPI_Comm_size(MPI_COMM_WORLD, &r.size_);
  MPI_Comm local;
  MPI_Comm_split_type(MPI_COMM_WORLD, MPI_COMM_TYPE_SHARED, r.rank_, MPI_INFO_NULL, &local);
  MPI_Comm_rank(local, &r.local_rank_);
  MPI_Comm_size(local, &r.local_size_);
  MPI_Comm_free(&local);
  r.started_ = true;
}

Session::~Session() {
  if (Ranks::world().started_ && mpi_running()) MPI_Finalize();
}

void Ranks::sum(float* values, size_t n, const char* what) {
  if (single()) return;
  sum_as(*this, values, n, MPI_FLOAT, what);
  bytes_reduced_ += n * sizeof(float);
}

void Ranks::sum(double* values, size_t n, const char* what) {
  if (single()) return;
  sum_as(*this, values, n, MPI_DOUBLE, what);
  bytes_reduced_ += n * sizeof(double);
}

void Ranks::broadcast(std::vector<uint8_t>& bytes, const char* what) {
  if (single()) return;
  uint64_t n = bytes.size();
  MPI_Request request;
  MPI_Ibcast(&n, 1, MPI_UINT64_T, 0, MPI_COMM_WORLD, &request);
  wait_for(*this, request, what);
  bytes.resize(size_t(n));
  for (size_t at = 0; at < bytes.size(); at += kMaxCount) {
    MPI_Ibcast(bytes.data() + at, int(std::min(kMaxCount, bytes.size() - at)), MPI_BYTE, 0,
               MPI_COMM_WORLD, &request);
    wait_for(*this, request, what);
  }
}

void Ranks::barrier(const char* what) {
  if (single()) return;
  MPI_Request request;
  MPI_Ibarrier(MPI_COMM_WORLD, &request);
  wait_for(*this, request, what);
}

void Ranks::abort(const std::string& message, int status) {
  if (single() || !mpi_running()) {
    std::fprintf(stderr, "casg: error: %s\n", message.c_str());
    std::exit(status);
  }
  std::fprintf(stderr, "casg: error (rank %d of %d): %s\n", rank_, size_, message.c_str());
  std::fflush(stderr);
  MPI_Abort(MPI_COMM_WORLD, status);
  std::exit(status);  // MPI_Abort does not return; this keeps [[noreturn]] true if it did
}

}  // namespace casg::dist
