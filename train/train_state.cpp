#include "train/train_state.hpp"

#include <algorithm>
#include <map>
#include <string>
#include <vector>

namespace casg::train {

Adam make_adam(AdamConfig ac, const DataParallel& dp, int64_t train_windows, int64_t batch,
               Trainable& tr) {
  dp.check_same(train_windows, "training windows");
  dp.check_same(tr.params().numel(), "trained parameters");
  if (ac.decay_every <= 0)
    ac.decay_every = std::max<int64_t>(1, train_windows / dp.global_batch(batch));
  return Adam(ac);
}

void save_trained(Context& ctx, const Trainable& tr, const Adam& adam, Checkpoint& c) {
  tr.to_host(ctx, c.tensors);
  for (auto& [k, v] : adam.state(ctx, tr.params()))
    c.tensors["adam." + k] = {{int64_t(v.size())}, v};
}

void load_trained(Context& ctx, Trainable& tr, Adam& adam, const model::HostParams& base,
                  const Checkpoint& c) {
  model::HostParams hp = base;
  std::map<std::string, std::vector<float>> moments;
  for (const auto& [k, v] : c.tensors) {
    if (k.rfind("adam.", 0) == 0)
      moments[k.substr(5)] = v.data;
    else
      hp[k] = v;
  }
  tr.from_host(ctx, hp);
  adam.load_state(ctx, tr.params(), moments);
}

}  // namespace casg::train
