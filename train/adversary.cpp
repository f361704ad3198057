#include "train/adversary.hpp"

#include <map>
#include <string>

#include "core/error.hpp"
#include "kernels/concat.hpp"
#include "kernels/elementwise.hpp"
#include "kernels/lsgan.hpp"
#include "kernels/transpose.hpp"
#include "train/train_state.hpp"

namespace casg::train {

namespace fs = std::filesystem;

namespace {

constexpr const char* kAdamPrefix = "adversary.adam.";

// D's seed, apart from the generator's draws and the batches' noise of the same training seed.
uint64_t discriminator_seed(uint64_t seed) { return seed * 0x9E3779B97F4A7C15ull + 0xD15C; }

// D's starting weights: the model folder's, when it holds D of this shape, else seeded.
model::HostParams starting_weights(const model::DiscriminatorShape& s, uint64_t seed,
                                   const fs::path& model_dir, Checkpoint* saved) {
  model::HostParams init = model::init_discriminator(s, discriminator_seed(seed));
  const fs::path file = model_dir.empty() ? fs::path() : discriminator_state_path(model_dir);
  if (file.empty() || !fs::exists(file)) return init;
  *saved = load_checkpoint(file);
  for (const auto& [name, t] : init) {
    const auto it = saved->tensors.find(name);
    if (it == saved->tensors.end() || it->second.shape != t.shape) {
      *saved = Checkpoint();  // another shape of D: this run starts its own
      return init;
    }
  }
  return saved->tensors;
}

}  // namespace

fs::path discriminator_state_path(const fs::path& model_dir) {
  return model_dir / "train_state" / "discriminator.safetensors";
}

Adversary::Adversary(Context& ctx, const DataParallel& dp, int64_t motion, int64_t audio,
                     int64_t window, float weight, uint64_t seed, const AdamConfig& adam,
                     int64_t train_windows, int64_t batch, const fs::path& model_dir)
    : ctx_(ctx), dp_(dp), weight_(weight) {
  shape_.motion = motion;
  shape_.audio = audio;
  check(window >= shape_.receptive_field(), "train gen: --adversarial needs windows of at least " +
                                                std::to_string(shape_.receptive_field()) +
                                                " frames, the discriminator's patch (--window " +
                                                std::to_string(window) + ")");
  Checkpoint saved;
  d_ = model::pack_discriminator(ctx, starting_weights(shape_, seed, model_dir, &saved), shape_);
  Trainable::Registrar registrar(tr_, ctx);
  model::visit_discriminator_params(registrar, shape_, d_);
  adam_ = make_adam(adam, dp, train_windows, batch, tr_);
  if (!saved.tensors.empty()) load(saved);
  loss_ = ctx.zeros({kTerms});
}

Tensor Adversary::channels_first(const Tensor& x) const {
  check(x.rank() == 3 && x.dim(2) == shape_.motion, "adversary: motion " + shape_str(x.shape()) +
                                                        ", expected [T, B, " +
                                                        std::to_string(shape_.motion) + "]");
  const int64_t T = x.dim(0), B = x.dim(1);
  Tensor y = ctx_.zeros({B, shape_.motion, T}), rows = y.reshaped({B * shape_.motion, T});
  transpose(ctx_, x.reshaped({T, B * shape_.motion}), rows);
  return y;
}

void Adversary::step(const Tensor& real, const Tensor& fake, const Tensor& feats, bool train_d,
                     Tensor* dfake) {
  expect_shape("adversary", "real", real, fake.shape());
  const int64_t T = fake.dim(0), B = fake.dim(1), To = shape_.scores(T);
  check(feats.rank() == 3 && feats.dim(0) == B && feats.dim(1) == shape_.audio &&
            feats.dim(2) >= T && (feats.dim(2) - T) % 2 == 0,
        "adversary: audio features " + shape_str(feats.shape()) + " are not [B, F, T + 2p]");
  Tensor audio = ctx_.zeros({B, shape_.audio, T});
  slice(ctx_, feats, 2, (feats.dim(2) - T) / 2, T, audio);
  const Tensor fake_cf = channels_first(fake);
  loss_ = ctx_.zeros({kTerms});
  if (train_d) {
    tr_.params().zero_grads(ctx_);
    const Tensor real_cf = channels_first(real);
    for (const auto& [motion, target] : {std::pair{&real_cf, 1.0f}, std::pair{&fake_cf, 0.0f}}) {
      model::DiscriminatorActivations act;
      Tensor scores = ctx_.zeros({B, 1, To}), dscores = ctx_.zeros({B, 1, To});
      model::discriminator_forward(ctx_, d_, *motion, audio, scores, &act);
      lsgan_loss(ctx_, scores, target, 1.0f, loss_, kAdvD, &dscores);
      model::discriminator_backward(ctx_, d_, act, dscores, true, nullptr);
    }
    if (!dp_.single()) dp_.average_gradients(ctx_, tr_.params(), {});
    adam_.step(ctx_, tr_.params());
    tr_.refresh(ctx_);
  }
  // The generator's term, through D as it now is; D's weights take no gradient from it.
  Tensor scores = ctx_.zeros({B, 1, To});
  if (!dfake) {
    model::discriminator_forward(ctx_, d_, fake_cf, audio, scores);
    lsgan_loss(ctx_, scores, 1.0f, weight_, loss_, kAdvG, nullptr);
    return;
  }
  expect_shape("adversary", "dfake", *dfake, fake.shape());
  model::DiscriminatorActivations act;
  Tensor dscores = ctx_.zeros({B, 1, To}), dmotion = ctx_.zeros({B, shape_.motion, T}),
         dtime_major = ctx_.zeros(fake.shape());
  model::discriminator_forward(ctx_, d_, fake_cf, audio, scores, &act);
  lsgan_loss(ctx_, scores, 1.0f, weight_, loss_, kAdvG, &dscores);
  model::discriminator_backward(ctx_, d_, act, dscores, false, &dmotion);
  Tensor frames = dtime_major.reshaped({T, B * shape_.motion});
  transpose(ctx_, dmotion.reshaped({B * shape_.motion, T}), frames);
  add(ctx_, *dfake, dtime_major, *dfake);
}

void Adversary::add_terms(Terms& t, const std::vector<float>& loss) const {
  check(!t.empty() && t[0].first == "loss" && loss.size() == size_t(kTerms),
        "adversary: no total loss to add the adversarial term to");
  t[0].second += double(loss[kAdvG]);
  t.push_back({"adv_d", double(loss[kAdvD])});
  t.push_back({"adv_g", double(loss[kAdvG])});
}

void Adversary::save(Checkpoint& c) {
  tr_.to_host(ctx_, c.tensors);
  for (auto& [k, v] : adam_.state(ctx_, tr_.params()))
    c.tensors[kAdamPrefix + k] = {{int64_t(v.size())}, v};
}

void Adversary::load(const Checkpoint& c) {
  std::map<std::string, std::vector<float>> moments;
  const std::string prefix = kAdamPrefix;
  for (const auto& [k, v] : c.tensors)
    if (k.rfind(prefix, 0) == 0) moments[k.substr(prefix.size())] = v.data;
  // from_host names a missing tensor: a checkpoint of a run without the adversarial term.
  tr_.from_host(ctx_, c.tensors);
  adam_.load_state(ctx_, tr_.params(), moments);
}

void Adversary::write(const fs::path& model_dir) {
  const fs::path file = discriminator_state_path(model_dir);
  std::error_code ec;
  fs::create_directories(file.parent_path(), ec);
  check(!ec, file.parent_path().string() + ": cannot create the training-state folder");
  Checkpoint c;
  save(c);
  c.state = {{"module", "discriminator"},   {"motion", shape_.motion}, {"audio", shape_.audio},
             {"channels", shape_.channels}, {"kernel", shape_.kernel}, {"layers", shape_.layers}};
  save_checkpoint(file, c);
}

}  // namespace casg::train
