#include "model/discriminator.hpp"

#include <string>

#include "core/error.hpp"
#include "kernels/activation.hpp"
#include "kernels/concat.hpp"
#include "kernels/conv1d.hpp"

namespace casg::model {
namespace {

std::string conv_name(int64_t l) { return "discriminator.conv" + std::to_string(l); }

// Hidden layer l's conv (dilated by 2^l, so the patch doubles each layer at the same cost).
Conv1dArgs hidden_args(int64_t l) { return Conv1dArgs{.dilation = int64_t(1) << l}; }

}  // namespace

int64_t DiscriminatorShape::receptive_field() const {
  return 1 + (kernel - 1) * ((int64_t(1) << layers) - 1);
}

int64_t DiscriminatorShape::scores(int64_t T) const {
  const int64_t n = T - receptive_field() + 1;
  check(n >= 1, "discriminator: a window of " + std::to_string(T) +
                    " frames is shorter than its patch of " + std::to_string(receptive_field()));
  return n;
}

void visit_discriminator_params(ParamVisitor& v, const DiscriminatorShape& s,
                                DiscriminatorWeights& w) {
  check(s.motion >= 1 && s.audio >= 1 && s.channels >= 1 && s.kernel >= 1 && s.layers >= 0,
        "discriminator: bad shape");
  w.shape = s;
  const size_t convs = size_t(s.layers + 1);
  for (std::vector<Tensor>* t : {&w.w, &w.b, &w.grad.w, &w.grad.b}) t->resize(convs);
  int64_t in = s.motion + s.audio;
  for (int64_t l = 0; l < s.layers; ++l) {
    visit_conv(v, conv_name(l), s.channels, in, s.kernel, w.w[size_t(l)], w.b[size_t(l)],
               w.grad.w[size_t(l)], w.grad.b[size_t(l)]);
    in = s.channels;
  }
  const size_t last = size_t(s.layers);
  visit_conv(v, conv_name(s.layers), 1, in, 1, w.w[last], w.b[last], w.grad.w[last],
             w.grad.b[last]);
}

HostParams init_discriminator(const DiscriminatorShape& s, uint64_t seed) {
  DiscriminatorWeights w;
  return init_params(list_params([&](ParamVisitor& v) { visit_discriminator_params(v, s, w); }),
                     seed);
}

DiscriminatorWeights pack_discriminator(Context& ctx, const HostParams& p,
                                        const DiscriminatorShape& s) {
  DiscriminatorWeights w;
  PackVisitor pack(ctx, p);
  visit_discriminator_params(pack, s, w);
  return w;
}

void discriminator_forward(Context& ctx, const DiscriminatorWeights& w, const Tensor& motion,
                           const Tensor& audio, Tensor& scores, DiscriminatorActivations* saved) {
  const DiscriminatorShape& s = w.shape;
  check(motion.rank() == 3 && motion.dim(1) == s.motion,
        "discriminator: motion " + shape_str(motion.shape()) + ", expected [B, " +
            std::to_string(s.motion) + ", T]");
  const int64_t B = motion.dim(0), T = motion.dim(2);
  expect_shape("discriminator", "audio", audio, {B, s.audio, T});
  expect_shape("discriminator", "scores", scores, {B, 1, s.scores(T)});
  DiscriminatorActivations local;
  DiscriminatorActivations& a = saved ? *saved : local;
  a.input = ctx.zeros({B, s.motion + s.audio, T});
  concat(ctx, {motion, audio}, 1, a.input);
  a.pre.assign(size_t(s.layers), Tensor());
  a.post.assign(size_t(s.layers), Tensor());
  Tensor x = a.input;
  int64_t t = T;
  for (int64_t l = 0; l < s.layers; ++l) {
    const size_t i = size_t(l);
    t -= (s.kernel - 1) << l;
    a.post[i] = ctx.zeros({B, s.channels, t});
    Conv1dArgs args = hidden_args(l);
    if (saved) {
      a.pre[i] = ctx.zeros({B, s.channels, t});
      conv1d_forward(ctx, x, w.w[i], w.b[i], a.pre[i], args);
      activation_forward(ctx, a.pre[i], a.post[i], Activation::leaky_relu);
    } else {
      args.act = Activation::leaky_relu;
      conv1d_forward(ctx, x, w.w[i], w.b[i], a.post[i], args);
    }
    x = a.post[i];
  }
  conv1d_forward(ctx, x, w.w[size_t(s.layers)], w.b[size_t(s.layers)], scores, Conv1dArgs{});
}

void discriminator_backward(Context& ctx, DiscriminatorWeights& w,
                            const DiscriminatorActivations& a, const Tensor& dscores,
                            bool weight_grads, Tensor* dmotion) {
  const DiscriminatorShape& s = w.shape;
  const int64_t B = a.input.dim(0);
  check(int64_t(a.pre.size()) == s.layers && (s.layers == 0 || !a.pre[0].empty()),
        "discriminator backward: the forward kept no activations");
  const auto wgrad = [&](std::vector<Tensor>& g, int64_t l) {
    return weight_grads ? &g[size_t(l)] : nullptr;
  };
  // The gradient of each conv's input, from the score down to the concatenated input.
  const Tensor& top_in = s.layers > 0 ? a.post[size_t(s.layers - 1)] : a.input;
  Tensor dx = ctx.zeros(top_in.shape());
  conv1d_backward(ctx, dscores, top_in, w.w[size_t(s.layers)], &dx, wgrad(w.grad.w, s.layers),
                  wgrad(w.grad.b, s.layers), Conv1dArgs{});
  for (int64_t l = s.layers - 1; l >= 0; --l) {
    const size_t i = size_t(l);
    const Tensor& in = l > 0 ? a.post[i - 1] : a.input;
    Tensor dpre = ctx.zeros(a.pre[i].shape()), din = ctx.zeros(in.shape());
    activation_backward(ctx, a.pre[i], dx, dpre, Activation::leaky_relu);
    conv1d_backward(ctx, dpre, in, w.w[i], &din, wgrad(w.grad.w, l), wgrad(w.grad.b, l),
                    hidden_args(l));
    dx = din;
  }
  if (!dmotion) return;
  expect_shape("discriminator backward", "dmotion", *dmotion, {B, s.motion, a.input.dim(2)});
  slice(ctx, dx, 1, 0, s.motion, *dmotion);
}

}  // namespace casg::model
