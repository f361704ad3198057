#pragma once
// Data parallelism over the ranks of a training run (dist/ranks.hpp; docs/TRAINING.md, "On
// several GPUs"). Every rank draws the same global batch from the one seeded sampler (the
// per-rank batch × the ranks), takes its own contiguous part of it, runs forward and backward on
// its device, and the gradients are summed over the ranks and divided by their number before
// the same optimizer step on every rank. A term that is a mean over the rank's windows is then
// the global batch's mean, so N ranks × batch B train as one rank × batch N·B, to float
// rounding; a term over a varying subset of the windows (the SEM's text term) is weighed by its
// part's share (sem_trainer.cpp). One rank: every call here returns at once.
#include <cstdint>
#include <utility>
#include <vector>

#include "dist/ranks.hpp"
#include "kernels/context.hpp"
#include "train/optimizer.hpp"

namespace casg::train {

// Rank `rank` of `ranks`' [begin, end) of n items: contiguous parts in rank order, sizes
// differing by at most one (equal when n is a multiple of the ranks, as a global batch is).
std::pair<size_t, size_t> rank_part(size_t n, int rank, int ranks);

class DataParallel {
 public:
  explicit DataParallel(dist::Ranks& ranks = dist::Ranks::world()) : ranks_(&ranks) {}
  dist::Ranks& ranks() const { return *ranks_; }
  bool single() const { return ranks_->single(); }
  int64_t size() const { return ranks_->size(); }

  // The windows one step draws over all ranks.
  int64_t global_batch(int64_t batch) const { return batch * size(); }
  // This rank's [begin, end) of n items (rank_part).
  std::pair<size_t, size_t> part(size_t n) const {
    return rank_part(n, ranks_->rank(), ranks_->size());
  }
  template <class T>
  std::vector<T> part_of(const std::vector<T>& all) const {
    const auto [b, e] = part(all.size());
    return std::vector<T>(all.begin() + int64_t(b), all.begin() + int64_t(e));
  }

  // Every gradient of `params` summed over the ranks and divided by their number, on the device
  // (the trainers call it with several ranks only: on one it would be a round trip for nothing);
  // the tensors in `summed` (loss values, code counts) are read in the same submission, summed
  // over the ranks (not divided) and returned as host values. One read, the reduction in
  // buckets of kBucketFloats, one write back.
  std::vector<std::vector<float>> average_gradients(Context& ctx, ParamSet& params,
                                                    const std::vector<const Tensor*>& summed) const;
  // Host values summed over the ranks, in place (validation sums).
  void sum(std::vector<double>& values, const char* what) const;
  // Fails on every rank unless every rank has rank 0's `value`, naming `what`: ranks that read
  // different caches or models would otherwise train apart, or wait for each other at different
  // steps.
  void check_same(int64_t value, const char* what) const;

  // Floats per reduction call: large enough that latency does not count, small enough that
  // MPI's temporary copies stay a few tens of MB.
  static constexpr size_t kBucketFloats = size_t(1) << 22;

 private:
  dist::Ranks* ranks_;
};

}  // namespace casg::train
