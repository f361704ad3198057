// Ranks without MPI (CASG_MPI=OFF): one process, and collectives that have no one to wait for.
#include <cstdio>
#include <cstdlib>

#include "dist/ranks.hpp"

namespace casg::dist {

Session::Session(int&, char**&) {
  const int n = launcher_size();
  if (n > 1) {
    // N copies of one command would write the same files over each other.
    std::fprintf(stderr,
                 "casg: error: started on %d MPI ranks, but this casg was built without MPI "
                 "(configure with -DCASG_MPI=ON, README \"On several GPUs\")\n",
                 n);
    std::exit(1);
  }
}
Session::~Session() = default;

void Ranks::sum(float*, size_t, const char*) {}
void Ranks::sum(double*, size_t, const char*) {}
void Ranks::broadcast(std::vector<uint8_t>&, const char*) {}
void Ranks::barrier(const char*) {}

void Ranks::abort(const std::string& message, int status) {
  std::fprintf(stderr, "casg: error: %s\n", message.c_str());
  std::exit(status);
}

}  // namespace casg::dist
