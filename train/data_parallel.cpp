#include "train/data_parallel.hpp"

#include <algorithm>
#include <cstring>
#include <string>

#include "core/error.hpp"

namespace casg::train {

std::pair<size_t, size_t> rank_part(size_t n, int rank, int ranks) {
  const size_t k = size_t(ranks);
  const auto start = [&](size_t i) { return i * (n / k) + std::min(i, n % k); };
  return {start(size_t(rank)), start(size_t(rank) + 1)};
}

std::vector<std::vector<float>> DataParallel::average_gradients(
    Context& ctx, ParamSet& params, const std::vector<const Tensor*>& summed) const {
  std::vector<const Tensor*> reads;
  for (const Param& p : params.params()) reads.push_back(&p.grad);
  reads.insert(reads.end(), summed.begin(), summed.end());
  std::vector<std::vector<float>> host = ctx.read(reads);
  // One flat buffer: the reduction's buckets do not follow the tensors' edges.
  size_t n = 0;
  for (const auto& h : host) n += h.size();
  std::vector<float> flat;
  flat.reserve(n);
  for (const auto& h : host) flat.insert(flat.end(), h.begin(), h.end());
  for (size_t at = 0; at < n; at += kBucketFloats)
    ranks_->sum(flat.data() + at, std::min(kBucketFloats, n - at), "the gradients");
  const float inv = 1.0f / float(size());
  size_t at = 0;
  std::vector<std::pair<Tensor*, const float*>> writes;
  for (size_t i = 0; i < host.size(); ++i) {
    const bool gradient = i < params.params().size();
    for (float& v : host[i]) v = flat[at++] * (gradient ? inv : 1.0f);
    if (gradient) writes.push_back({&params.params()[i].grad, host[i].data()});
  }
  ctx.write(writes);
  return {host.begin() + int64_t(params.params().size()), host.end()};
}

void DataParallel::sum(std::vector<double>& values, const char* what) const {
  ranks_->sum(values.data(), values.size(), what);
}

void DataParallel::check_same(int64_t value, const char* what) const {
  if (single()) return;
  std::vector<uint8_t> root(sizeof value);
  std::memcpy(root.data(), &value, sizeof value);
  ranks_->broadcast(root, what);
  int64_t expected = 0;
  std::memcpy(&expected, root.data(), sizeof expected);
  double differ = value == expected ? 0 : 1;
  ranks_->sum(&differ, 1, what);
  check(differ == 0, std::string("the ranks see different ") + what + " (" +
                         std::to_string(int64_t(differ)) + " rank(s) differ from rank 0's " +
                         std::to_string(expected) +
                         "): every rank must read the same cache and model");
}

}  // namespace casg::train
