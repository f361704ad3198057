// The extractor's network: layer table, parameters, forward, backward and loss on the kernels
// (eval/extractor_model.hpp describes the architecture).
#include "eval/extractor_model.hpp"

#include <cmath>
#include <random>

#include "core/error.hpp"
#include "kernels/activation.hpp"
#include "kernels/concat.hpp"
#include "kernels/elementwise.hpp"
#include "train/losses.hpp"

namespace casg::eval {

namespace {

// BEAT's LeakyReLU(0.2). The kernels' leaky_relu has slope 0.01, so it is built from ReLU:
// max(z, a z) = a z + (1 - a) relu(z) for 0 < a < 1.
constexpr float kSlope = 0.2f;

void leaky_forward(Context& ctx, const Tensor& z, Tensor& y) {
  activation_forward(ctx, z, y, Activation::relu);
  axpby(ctx, 1.0f - kSlope, y, kSlope, z, y);
}

// dz = dy (a + (1 - a) relu'(z)).
void leaky_backward(Context& ctx, const Tensor& z, const Tensor& dy, Tensor& dz) {
  activation_backward(ctx, z, dy, dz, Activation::relu);
  axpby(ctx, 1.0f - kSlope, dz, kSlope, dy, dz);
}

void conv_forward(Context& ctx, const ConvLayer& l, const Tensor& x, ConvTrace& t) {
  const int64_t T = conv1d_output_length(x.dim(2), l.spec.kernel, l.args());
  t.x = x;
  t.z = ctx.zeros({x.dim(0), l.spec.out, T});
  conv1d_forward(ctx, x, l.w, l.b, t.z, l.args());
  if (!l.spec.leaky) {
    t.y = t.z;
    return;
  }
  t.y = ctx.zeros(t.z.shape());
  leaky_forward(ctx, t.z, t.y);
}

// dy (d of the layer's output y) -> dx (null: not wanted) and the layer's gradients (+=).
void conv_backward(Context& ctx, const ConvLayer& l, const ConvTrace& t, const Tensor& dy,
                   Tensor* dx, ConvGrads& g) {
  Tensor dz = dy;
  if (l.spec.leaky) {
    dz = ctx.zeros(dy.shape());
    leaky_backward(ctx, t.z, dy, dz);
  }
  conv1d_backward(ctx, dz, t.x, l.w, dx, &g.w, &g.b, l.args());
}

// x [B, in] through a chain of Linears (no activation between: BEAT's slope-1 LeakyReLU);
// records each one's input.
Tensor linear_chain(Context& ctx, const std::vector<LinearLayer>& fc, Tensor x,
                    std::vector<Tensor>& inputs) {
  inputs.clear();
  for (const LinearLayer& l : fc) {
    inputs.push_back(x);
    Tensor y = ctx.zeros({x.dim(0), l.lw.out});
    linear_forward(ctx, x, l.lw, y);
    x = y;
  }
  return x;
}

Tensor linear_chain_backward(Context& ctx, const std::vector<LinearLayer>& fc,
                             const std::vector<Tensor>& inputs, Tensor dy,
                             std::vector<LinearGrads>& g) {
  for (size_t i = fc.size(); i-- > 0;) {
    Tensor dx = ctx.zeros(inputs[i].shape());
    linear_backward(ctx, dy, inputs[i], fc[i].lw, &dx, &g[i].w_t, &g[i].b);
    dy = dx;
  }
  return dy;
}

Tensor conv_chain_backward(Context& ctx, const std::vector<ConvLayer>& convs,
                           const std::vector<ConvTrace>& t, Tensor dy, std::vector<ConvGrads>& g,
                           bool want_dx) {
  for (size_t i = convs.size(); i-- > 0;) {
    Tensor dx;
    if (i > 0 || want_dx) {
      dx = ctx.zeros(t[i].x.shape());
    }
    conv_backward(ctx, convs[i], t[i], dy, dx.empty() ? nullptr : &dx, g[i]);
    dy = dx;
  }
  return dy;
}

// d[..., t] = a[..., t + 1] - a[..., t] along the last axis.
void frame_diff(Context& ctx, const Tensor& a, Tensor& d) {
  const int64_t W = a.dim(-1);
  Tensor hi = ctx.zeros(d.shape()), lo = ctx.zeros(d.shape());
  slice(ctx, a, -1, 1, W - 1, hi);
  slice(ctx, a, -1, 0, W - 1, lo);
  axpby(ctx, 1.0f, hi, -1.0f, lo, d);
}

}  // namespace

LayerTable extractor_layers(const ExtractorConfig& c) {
  c.validate();
  const int64_t D = c.input_dims(), C = c.channels, L = c.latent, Cd = c.decoder_channels,
                W = c.window;
  const int64_t T4 = (W - 8) / 2 + 1 - 2;  // 34 frames: 32, 30, 14, 12
  LayerTable t;
  t.enc_conv = {{"encoder.conv1", D, C, 3, 1, 0, true},
                {"encoder.conv2", C, 2 * C, 3, 1, 0, true},
                {"encoder.conv3", 2 * C, 2 * C, 4, 2, 0, true},
                {"encoder.conv4", 2 * C, C, 3, 1, 0, false}};
  t.enc_fc = {{"encoder.fc1", C * T4, 4 * C},
              {"encoder.fc2", 4 * C, 2 * C},
              {"encoder.fc3", 2 * C, L},
              {"encoder.mu", L, L}};
  t.dec_fc = {{"decoder.fc1", L, 2 * C}, {"decoder.fc2", 2 * C, Cd * W}};
  t.dec_conv = {{"decoder.tconv1", Cd, C, 3, 1, 2, true},
                {"decoder.tconv2", C, C, 3, 1, 2, true},
                {"decoder.conv1", C, 2 * C, 3, 1, 0, false},
                {"decoder.conv2", 2 * C, D, 3, 1, 0, false}};
  return t;
}

std::vector<model::ParamSpec> extractor_param_specs(const ExtractorConfig& c) {
  const LayerTable t = extractor_layers(c);
  std::vector<model::ParamSpec> s;
  auto add = [&](const std::string& name, std::vector<int64_t> w_shape, int64_t fan_in) {
    const double bound = 1.0 / std::sqrt(double(fan_in));
    s.push_back({name + ".weight", std::move(w_shape), model::ParamSpec::Init::Uniform, bound});
    s.push_back({name + ".bias", {s.back().shape[0]}, model::ParamSpec::Init::Uniform, bound});
  };
  auto convs = [&](const std::vector<ConvSpec>& v) {
    for (const ConvSpec& k : v) add(k.name, {k.out, k.in, k.kernel}, k.in * k.kernel);
  };
  auto linears = [&](const std::vector<LinearSpec>& v) {
    for (const LinearSpec& l : v) add(l.name, {l.out, l.in}, l.in);
  };
  convs(t.enc_conv);
  linears(t.enc_fc);
  linears(t.dec_fc);
  convs(t.dec_conv);
  return s;
}

model::HostParams init_extractor_params(const ExtractorConfig& c, uint64_t seed) {
  std::mt19937_64 rng(seed);
  model::HostParams out;
  for (const model::ParamSpec& p : extractor_param_specs(c)) {
    model::HostParam h{p.shape, std::vector<float>(size_t(shape_numel(p.shape)))};
    std::uniform_real_distribution<double> dist(-p.bound, p.bound);
    for (float& v : h.data) v = float(dist(rng));
    out[p.name] = std::move(h);
  }
  return out;
}

Conv1dArgs ConvLayer::args() const {
  return {.stride = spec.stride, .pad_left = spec.pad, .pad_right = spec.pad};
}

ExtractorNet pack_extractor(Context& ctx, const ExtractorConfig& c, const model::HostParams& p) {
  const LayerTable t = extractor_layers(c);
  auto get = [&](const std::string& name, int64_t numel) -> const std::vector<float>& {
    auto it = p.find(name);
    check(it != p.end(), "extractor: no tensor '" + name + "'");
    check(int64_t(it->second.data.size()) == numel,
          "extractor: '" + name + "' has " + std::to_string(it->second.data.size()) +
              " values, the config's size is " + std::to_string(numel));
    return it->second.data;
  };
  auto convs = [&](const std::vector<ConvSpec>& specs) {
    std::vector<ConvLayer> v;
    for (const ConvSpec& k : specs)
      v.push_back(
          {k, ctx.from({k.out, k.in, k.kernel}, get(k.name + ".weight", k.out * k.in * k.kernel)),
           ctx.from({k.out}, get(k.name + ".bias", k.out))});
    return v;
  };
  auto linears = [&](const std::vector<LinearSpec>& specs) {
    std::vector<LinearLayer> v;
    for (const LinearSpec& l : specs)
      v.push_back({l, pack_linear(ctx, get(l.name + ".weight", l.out * l.in).data(),
                                  get(l.name + ".bias", l.out).data(), l.out, l.in)});
    return v;
  };
  ExtractorNet n;
  n.enc_conv = convs(t.enc_conv);
  n.enc_fc = linears(t.enc_fc);
  n.dec_fc = linears(t.dec_fc);
  n.dec_conv = convs(t.dec_conv);
  n.D = c.input_dims();
  n.W = c.window;
  n.Cd = c.decoder_channels;
  n.L = c.latent;
  return n;
}

void encode_forward(Context& ctx, const ExtractorNet& n, const Tensor& x, Trace& t) {
  expect_shape("extractor", "input", x, {x.dim(0), n.D, n.W});
  const int64_t B = x.dim(0);
  t.enc_conv.resize(n.enc_conv.size());
  Tensor h = x;
  for (size_t i = 0; i < n.enc_conv.size(); ++i) {
    conv_forward(ctx, n.enc_conv[i], h, t.enc_conv[i]);
    h = t.enc_conv[i].y;
  }
  t.z = linear_chain(ctx, n.enc_fc, h.reshaped({B, h.numel() / B}), t.enc_fc_in);
}

void decode_forward(Context& ctx, const ExtractorNet& n, Trace& t) {
  const int64_t B = t.z.dim(0);
  Tensor h = linear_chain(ctx, n.dec_fc, t.z, t.dec_fc_in).reshaped({B, n.Cd, n.W});
  t.dec_conv.resize(n.dec_conv.size());
  for (size_t i = 0; i < n.dec_conv.size(); ++i) {
    conv_forward(ctx, n.dec_conv[i], h, t.dec_conv[i]);
    h = t.dec_conv[i].y;
  }
  t.recon = h;
}

ExtractorGrads register_extractor(Context& ctx, ExtractorNet& n, train::Trainable& tr) {
  ExtractorGrads g;
  auto convs = [&](std::vector<ConvLayer>& v, std::vector<ConvGrads>& out) {
    for (ConvLayer& l : v)
      out.push_back(
          {tr.plain(ctx, l.spec.name + ".weight", l.w), tr.plain(ctx, l.spec.name + ".bias", l.b)});
  };
  auto linears = [&](std::vector<LinearLayer>& v, std::vector<LinearGrads>& out) {
    for (LinearLayer& l : v) out.push_back(tr.linear(ctx, l.spec.name, l.lw));
  };
  convs(n.enc_conv, g.enc_conv);
  linears(n.enc_fc, g.enc_fc);
  linears(n.dec_fc, g.dec_fc);
  convs(n.dec_conv, g.dec_conv);
  return g;
}

void autoencoder_backward(Context& ctx, const ExtractorNet& n, const Trace& t, const Tensor& drecon,
                          ExtractorGrads& g) {
  const int64_t B = t.z.dim(0);
  Tensor d = conv_chain_backward(ctx, n.dec_conv, t.dec_conv, drecon, g.dec_conv, true);
  d = linear_chain_backward(ctx, n.dec_fc, t.dec_fc_in, d.reshaped({B, n.Cd * n.W}), g.dec_fc);
  d = linear_chain_backward(ctx, n.enc_fc, t.enc_fc_in, d, g.enc_fc);
  conv_chain_backward(ctx, n.enc_conv, t.enc_conv, d.reshaped(t.enc_conv.back().y.shape()),
                      g.enc_conv, false);
}

void reconstruction_loss(Context& ctx, const Tensor& recon, const Tensor& x, float delta_weight,
                         Tensor& value, Tensor* drecon) {
  train::l1_loss(ctx, recon, x, value, drecon, {1.0f, nullptr, false, 0});
  Shape s = recon.shape();
  s.back() -= 1;
  Tensor dr = ctx.zeros(s), dx = ctx.zeros(s), ddr = drecon ? ctx.zeros(s) : Tensor();
  frame_diff(ctx, recon, dr);
  frame_diff(ctx, x, dx);
  train::mse_loss(ctx, dr, dx, value, drecon ? &ddr : nullptr, {delta_weight, nullptr, false, 1});
  if (drecon) {  // d recon[t] += ddr[t - 1] - ddr[t]
    slice_backward(ctx, ddr, -1, 1, *drecon);
    scale(ctx, ddr, -1.0f, 0.0f, ddr);
    slice_backward(ctx, ddr, -1, 0, *drecon);
  }
}

void fill_window(const Extractor& e, const std::vector<int>& columns, const float* rows, int64_t Dp,
                 float* out) {
  const int64_t W = e.config.window;
  for (size_t d = 0; d < columns.size(); ++d) {
    const float* src = rows + columns[d];
    const float m = e.mean[d], s = e.std[d];
    float* dst = out + int64_t(d) * W;
    for (int64_t t = 0; t < W; ++t) dst[t] = (src[t * Dp] - m) / s;
  }
}

}  // namespace casg::eval
