// Stage 2: audio encoder, gesture encoder, cell-state encoder and generator (model/*.hpp),
// teacher-forced: frame t's input pose is the ground-truth pose t − 1 (normalised encoder
// layout; the seed is pose s − 1 of the window, or the mean pose at a clip's start), so the
// generator's GRU runs in sequence mode over the whole window and trains by BPTT. The SEM is
// frozen and not in the graph (at generation it refines finished windows). Losses on the
// normalised prediction (prediction layout):
//   L = weighted MSE (λ_p positions, λ_r rotations, λ_vp velocities, λ_vr angular velocities;
//       the root position/rotation columns weigh 0: generation overwrites them with the
//       integrated root) + accel_weight · MAE of accelerations + kl_weight · KL(style ‖ N(0, I))
// The gesture encoder sees the window's own motion (as ZeroEGGS' style encoder does) and z is
// drawn with the reparameterisation trick (eps from a seeded RNG per iteration). A model with
// the WavLM branch reads the cache's WavLM features (already at the motion rate) through its
// high-level Linear + ELU; WavLM itself is frozen.
#include <cmath>
#include <random>

#include "core/error.hpp"
#include "io/json_value.hpp"
#include "kernels/concat.hpp"
#include "kernels/conv1d.hpp"
#include "kernels/elementwise.hpp"
#include "kernels/layernorm.hpp"
#include "kernels/mean_time.hpp"
#include "kernels/model_ops.hpp"
#include "kernels/reduce.hpp"
#include "kernels/transpose.hpp"
#include "model/audio_encoder.hpp"
#include "model/generator.hpp"
#include "model/gesture_encoder.hpp"
#include "train/trainable.hpp"
#include "train/trainer.hpp"

namespace casg::train {

namespace {

class GenTrainer : public Trainer {
 public:
  GenTrainer(Context& ctx, model::CasgModel& m, const Cache& cache, const TrainOptions& o)
      : ctx_(ctx), m_(m), cache_(cache), o_(o) {
    const model::ModelConfig& c = m.config;
    check(!c.has_wavlm() || cache.wavlm.dim == c.wavlm_dim,
          cache.dir.string() + ": no WavLM features of the model's width (prepare the cache with --wavlm)");
    T_ = o.window > 0 ? o.window : 64;
    const int64_t stride = o.stride > 0 ? o.stride : std::max<int64_t>(1, T_ / 4);
    train_windows_ = make_windows(cache, T_, stride, false);
    val_windows_ = make_windows(cache, T_, stride, true);
    sampler_ = WindowSampler(train_windows_, o.seed);
    in_mean_ = m.params.at("norm.input.mean").data;
    in_std_ = m.params.at("norm.input.std").data;
    out_mean_ = m.params.at("norm.output.mean").data;
    out_std_ = m.params.at("norm.output.std").data;
    pack(m.params);
    register_params();
    AdamConfig ac = o.adam;
    if (ac.decay_every <= 0) ac.decay_every = std::max<int64_t>(1, int64_t(train_windows_.size()) / o.batch);
    adam_ = Adam(ac);
    // Loss weights over the prediction layout.
    const motion::FeatureLayout lay = motion::FeatureLayout::prediction(c.joints);
    std::vector<float> w = feature_weights(lay, o.group);
    for (int i = 0; i < 3; ++i) w[size_t(lay.root_position + i)] = 0.0f;
    for (int i = 0; i < 6; ++i) w[size_t(lay.root_rotation + i)] = 0.0f;
    weights_ = ctx.from({int64_t(w.size())}, w);
    pe_ = ctx.from({T_, g_.S}, model::positional_encoding(T_, g_.S));
  }

  const char* stage() const override { return "gen"; }

  void pack(const model::HostParams& p) {
    const model::ModelConfig& c = m_.config;
    a_ = model::pack_audio_encoder(ctx_, p, c);
    g_ = model::pack_gesture_encoder(ctx_, p, c);
    gen_ = model::pack_generator(ctx_, p, c);
  }

  void register_params() {
    const model::ModelConfig& c = m_.config;
    ga_.c1w = tr_.plain(ctx_, "audio_low.conv1.weight", a_.c1w);
    ga_.c1b = tr_.plain(ctx_, "audio_low.conv1.bias", a_.c1b);
    ga_.c2w = tr_.plain(ctx_, "audio_low.conv2.weight", a_.c2w);
    ga_.c2b = tr_.plain(ctx_, "audio_low.conv2.bias", a_.c2b);
    ga_.lw = tr_.plain(ctx_, "audio_low.linear.weight", a_.lw);
    ga_.lb = tr_.plain(ctx_, "audio_low.linear.bias", a_.lb);
    if (a_.has_high) ga_.high = tr_.linear(ctx_, "audio_high.linear", a_.high);
    gg_.c1w = tr_.plain(ctx_, "gesture.conv1.weight", g_.c1w);
    gg_.c1b = tr_.plain(ctx_, "gesture.conv1.bias", g_.c1b);
    gg_.n1g = tr_.plain(ctx_, "gesture.norm1.weight", g_.n1g);
    gg_.n1b = tr_.plain(ctx_, "gesture.norm1.bias", g_.n1b);
    gg_.c2w = tr_.plain(ctx_, "gesture.conv2.weight", g_.c2w);
    gg_.c2b = tr_.plain(ctx_, "gesture.conv2.bias", g_.c2b);
    gg_.n2g = tr_.plain(ctx_, "gesture.norm2.weight", g_.n2g);
    gg_.n2b = tr_.plain(ctx_, "gesture.norm2.bias", g_.n2b);
    for (size_t i = 0; i < g_.attn.size(); ++i) {
      const std::string a = "gesture.attn" + std::to_string(i);
      gg_.attn.push_back(tr_.attention(ctx_, a, g_.attn[i]));
      gg_.ag.push_back(tr_.plain(ctx_, a + ".norm.weight", g_.attn_g[i]));
      gg_.ab.push_back(tr_.plain(ctx_, a + ".norm.bias", g_.attn_b[i]));
    }
    gg_.head = tr_.linear(ctx_, "gesture.head", g_.head);
    gc_.cell_in = tr_.linear(ctx_, "generator.cell.linear", gen_.cell_in);
    for (int64_t l = 0; l < gen_.L; ++l)
      gc_.cell_out.push_back(tr_.linear(ctx_, "generator.cell.out" + std::to_string(l), gen_.cell_out[size_t(l)]));
    gc_.input = tr_.linear(ctx_, "generator.input", gen_.input, c.input_dims());
    gc_.gru = tr_.gru(ctx_, "generator.gru", gen_.gru, gen_.H + c.input_dims());
    gc_.output = tr_.linear(ctx_, "generator.output", gen_.output);
  }

  // What a gesture-encoder block (conv1d -> ReLU -> LayerNorm over channels) keeps for its
  // backward: conv output, ReLU output, its time-major copy, the norm's output and statistics.
  struct ConvNormActs {
    Tensor conv, act, act_tc, out, mean, rstd;
  };

  // Everything one forward keeps for its backward.
  struct Fwd {
    int64_t B = 0;
    // host-built inputs
    Tensor feats, wavlm, style, pose_prev, seed, target, eps;
    // audio encoder (high: the WavLM branch, time-major)
    Tensor a1p, a1, a2p, a2, a3p, a3, a_bta, audio_tm, high_p, high;
    // gesture encoder
    ConvNormActs b1, b2;  // b1.out transposed to channel-first is n1c, b2's input
    Tensor n1c;
    std::vector<Tensor> hin, res, att, hm, hr;
    Tensor hfin, pooled, stats, z;
    // cell-state encoder
    Tensor cat, ep, e;
    std::vector<Tensor> hp, hl;
    Tensor hinit;
    // generator
    Tensor zrep, pad, x, eip, ei, g, out, pred;
    GruActivations acts;
    Tensor loss;
  };

  float norm_in(int64_t d, float v) const { return (v - in_mean_[size_t(d)]) / in_std_[size_t(d)]; }

  void assemble(Fwd& f, const std::vector<Window>& ws, bool draw_eps) {
    const int64_t B = int64_t(ws.size()), T = T_, Dp = gen_.Dp, Dq = gen_.Dpred, F = a_.F, Dw = a_.high.in;
    const int64_t p = (a_.K - 1) / 2, Tf = T + 2 * p;
    std::vector<float> wavlm(a_.has_high ? size_t(T * B * Dw) : 0);
    std::vector<float> feats(size_t(B * F * Tf)), style(size_t(B * Dp * T)), prev(size_t(T * B * Dp)),
        seed(size_t(B * Dp)), target(size_t(T * B * Dq)), eps(size_t(B * g_.S), 0.0f);
    for (int64_t b = 0; b < B; ++b) {
      const CacheClip& c = cache_.clips[size_t(ws[size_t(b)].clip)];
      const int64_t s = ws[size_t(b)].start;
      for (int64_t i = 0; i < Tf; ++i) {
        const int64_t fr = std::clamp<int64_t>(s - p + i, 0, c.frames - 1);
        for (int64_t k = 0; k < F; ++k) feats[size_t((b * F + k) * Tf + i)] = c.audio[size_t(fr * F + k)];
      }
      for (int64_t t = 0; t < T; ++t) {
        const float* pose = c.pose.data() + (s + t) * Dp;
        for (int64_t d = 0; d < Dp; ++d) style[size_t((b * Dp + d) * T + t)] = norm_in(d, pose[d]);
        const float* pr = c.pred.data() + (s + t) * Dq;
        float* tg = target.data() + (t * B + b) * Dq;
        for (int64_t d = 0; d < Dq; ++d) tg[d] = (pr[d] - out_mean_[size_t(d)]) / out_std_[size_t(d)];
        if (a_.has_high)
          std::copy_n(c.wavlm.data() + (s + t) * Dw, Dw, wavlm.data() + (t * B + b) * Dw);
        float* pv = prev.data() + (t * B + b) * Dp;
        if (s + t - 1 >= 0) {
          const float* pp = c.pose.data() + (s + t - 1) * Dp;
          for (int64_t d = 0; d < Dp; ++d) pv[d] = norm_in(d, pp[d]);
        }  // else the mean pose: 0
      }
      std::copy(prev.begin() + b * Dp, prev.begin() + (b + 1) * Dp, seed.begin() + b * Dp);
    }
    if (draw_eps) {
      std::mt19937_64 rng(o_.seed * 0x2545F4914F6CDD1Dull + uint64_t(iteration_));
      std::normal_distribution<float> n(0.0f, 1.0f);
      for (float& v : eps) v = n(rng);
    }
    f.B = B;
    f.feats = ctx_.from({B, F, Tf}, feats);
    if (a_.has_high) f.wavlm = ctx_.from({T, B, Dw}, wavlm);
    f.style = ctx_.from({B, Dp, T}, style);
    f.pose_prev = ctx_.from({T, B, Dp}, prev);
    f.seed = ctx_.from({B, Dp}, seed);
    f.target = ctx_.from({T, B, Dq}, target);
    f.eps = ctx_.from({B, g_.S}, eps);
  }

  // Gesture-encoder block: x [B, Cin, T] -> conv1d (same length, replicate padding) -> ReLU ->
  // LayerNorm over channels -> s.out [B, T, Cout].
  Conv1dArgs gesture_conv_args() const {
    Conv1dArgs k;
    k.pad_left = k.pad_right = (g_.K - 1) / 2;
    k.padding = Padding::replicate;
    return k;
  }
  void conv_norm_forward(const Tensor& x, const Tensor& w, const Tensor& b, const Tensor& gamma,
                         const Tensor& beta, ConvNormActs& s) {
    const int64_t B = x.dim(0), Co = w.dim(0), T = x.dim(2);
    s.conv = ctx_.zeros({B, Co, T});
    s.act = ctx_.zeros({B, Co, T});
    s.act_tc = ctx_.zeros({B, T, Co});
    s.out = ctx_.zeros({B, T, Co});
    s.mean = ctx_.zeros({B * T});
    s.rstd = ctx_.zeros({B * T});
    conv1d_forward(ctx_, x, w, b, s.conv, gesture_conv_args());
    activation_forward(ctx_, s.conv, s.act, Activation::relu);
    transpose_last2(ctx_, s.act, s.act_tc);
    layernorm_forward(ctx_, s.act_tc, gamma, beta, 1e-5f, s.out, &s.mean, &s.rstd);
  }
  // dy [B, T, Cout] -> dx [B, Cin, T] (when wanted) and the block's parameter gradients.
  void conv_norm_backward(const Tensor& dy, const Tensor& x, const Tensor& w, const Tensor& gamma,
                          const ConvNormActs& s, Tensor* dx, Tensor& dw, Tensor& db, Tensor& dgamma,
                          Tensor& dbeta) {
    Tensor dact_tc = ctx_.zeros(s.act_tc.shape()), dact = ctx_.zeros(s.act.shape()),
           dconv = ctx_.zeros(s.conv.shape());
    layernorm_backward(ctx_, dy, s.act_tc, gamma, s.mean, s.rstd, &dact_tc, &dgamma, &dbeta);
    transpose_last2(ctx_, dact_tc, dact);
    activation_backward(ctx_, s.conv, dact, dconv, Activation::relu);
    conv1d_backward(ctx_, dconv, x, w, dx, &dw, &db, gesture_conv_args());
  }

  void forward(Fwd& f) {
    const int64_t B = f.B, T = T_, C = a_.C, A = a_.A, Sh = g_.Sh, S = g_.S, H = gen_.H, L = gen_.L,
                  Dp = gen_.Dp, Kp = gen_.Kp, Dq = gen_.Dpred;
    const int64_t Tf = f.feats.dim(2);
    auto Z = [&](Shape s) { return ctx_.zeros(std::move(s)); };
    // Audio encoder.
    Conv1dArgs k1;
    f.a1p = Z({B, C, Tf});
    f.a1 = Z({B, C, Tf});
    conv1d_forward(ctx_, f.feats, a_.c1w, a_.c1b, f.a1p, k1);
    activation_forward(ctx_, f.a1p, f.a1, Activation::elu);
    f.a2p = Z({B, C, T});
    f.a2 = Z({B, C, T});
    conv1d_forward(ctx_, f.a1, a_.c2w, a_.c2b, f.a2p, k1);
    activation_forward(ctx_, f.a2p, f.a2, Activation::elu);
    f.a3p = Z({B, A, T});
    f.a3 = Z({B, A, T});
    conv1d_forward(ctx_, f.a2, a_.lw, a_.lb, f.a3p, k1);
    activation_forward(ctx_, f.a3p, f.a3, Activation::elu);
    f.a_bta = Z({B, T, A});
    transpose_last2(ctx_, f.a3, f.a_bta);
    f.audio_tm = Z({T, B, A});
    transpose_blocks(ctx_, f.a_bta, B, T, A, f.audio_tm);
    if (a_.has_high) {
      f.high_p = Z({T * B, a_.A2});
      f.high = Z({T, B, a_.A2});
      linear_forward(ctx_, f.wavlm.reshaped({T * B, a_.high.in}), a_.high, f.high_p);
      activation_forward(ctx_, f.high_p, f.high, Activation::elu);
    }
    // Gesture encoder on the window's own motion.
    conv_norm_forward(f.style, g_.c1w, g_.c1b, g_.n1g, g_.n1b, f.b1);
    f.n1c = Z({B, Sh, T});
    transpose_last2(ctx_, f.b1.out, f.n1c);
    conv_norm_forward(f.n1c, g_.c2w, g_.c2b, g_.n2g, g_.n2b, f.b2);
    Tensor h = Z({B, T, S});
    add(ctx_, f.b2.out, pe_, h);
    f.hin.clear();
    f.res.clear();
    f.att.clear();
    f.hm.clear();
    f.hr.clear();
    for (size_t i = 0; i < g_.attn.size(); ++i) {
      f.hin.push_back(h);
      Tensor att = Z({B, T, S}), res = Z({B, T, S}), out = Z({B, T, S}), mm = Z({B * T}), rr = Z({B * T});
      attention_block(ctx_, h, g_.attn[i], g_.heads, Tensor(), false, att);
      add(ctx_, h, att, res);
      layernorm_forward(ctx_, res, g_.attn_g[i], g_.attn_b[i], 1e-5f, out, &mm, &rr);
      f.att.push_back(att);
      f.res.push_back(res);
      f.hm.push_back(mm);
      f.hr.push_back(rr);
      h = out;
    }
    f.hfin = h;
    f.pooled = Z({B, S});
    mean_time_forward(ctx_, f.hfin, f.pooled);
    f.stats = Z({B, 2 * S});
    linear_forward(ctx_, f.pooled, g_.head, f.stats);
    f.z = Z({B, S});
    reparameterize(ctx_, f.stats, f.eps, 1.0f, f.z);
    // Cell-state encoder.
    f.cat = Z({B, Dp + S});
    concat(ctx_, {f.seed, f.z}, 1, f.cat);
    f.ep = Z({B, H});
    f.e = Z({B, H});
    linear_forward(ctx_, f.cat, gen_.cell_in, f.ep);
    activation_forward(ctx_, f.ep, f.e, Activation::elu);
    f.hp.clear();
    f.hl.clear();
    std::vector<Tensor> parts;
    for (int64_t l = 0; l < L; ++l) {
      Tensor hp = Z({B, H}), hl = Z({1, B, H});
      linear_forward(ctx_, f.e, gen_.cell_out[size_t(l)], hp);
      activation_forward(ctx_, hp, hl, Activation::tanh);
      f.hp.push_back(hp);
      f.hl.push_back(hl);
      parts.push_back(hl);
    }
    f.hinit = Z({L, B, H});
    concat(ctx_, parts, 0, f.hinit);
    // Generator, teacher-forced.
    f.zrep = Z({T, B, S});
    axpby(ctx_, 0.0f, f.zrep, 1.0f, f.z, f.zrep);
    const int64_t din = Dp + A + a_.A2 + S;
    std::vector<Tensor> xs{f.pose_prev, f.audio_tm};
    if (a_.has_high) xs.push_back(f.high);
    xs.push_back(f.zrep);
    if (Kp > din) {
      f.pad = Z({T, B, Kp - din});
      xs.push_back(f.pad);
    }
    f.x = Z({T, B, Kp});
    concat(ctx_, xs, 2, f.x);
    f.eip = Z({T * B, H});
    f.ei = Z({T, B, H});
    linear_forward(ctx_, f.x.reshaped({T * B, Kp}), gen_.input, f.eip);
    activation_forward(ctx_, f.eip, f.ei, Activation::elu);
    f.g = Z({T, B, H + Kp});
    concat(ctx_, {f.ei, f.x}, 2, f.g);
    f.out = Z({T, B, H});
    f.acts = gru_activations(ctx_, gen_.gru, T, B);
    gru_forward(ctx_, gen_.gru, f.g, f.hinit, f.out, nullptr, &f.acts);
    f.pred = Z({T, B, Dq});
    Tensor pflat = f.pred.reshaped({T * B, Dq});
    linear_forward(ctx_, f.out.reshaped({T * B, H}), gen_.output, pflat);
    f.loss = Z({3});
  }

  void losses(Fwd& f, Tensor* dpred, Tensor* dstats) {
    mse_loss(ctx_, f.pred, f.target, f.loss, dpred, {1.0f, &weights_, false, 0});
    accel_l1_loss(ctx_, f.pred, f.target, true, f.loss, dpred, {o_.accel_weight, &weights_, true, 1});
    kl_loss(ctx_, f.stats, f.loss, dstats, {o_.kl_weight, nullptr, false, 2});
  }

  Terms terms(const std::vector<float>& l) const {
    return {{"loss", double(l[0]) + l[1] + l[2]}, {"mse", l[0]}, {"accel", l[1]}, {"kl", l[2]}};
  }

  void backward(Fwd& f, Tensor& dpred, Tensor& dstats) {
    const int64_t B = f.B, T = T_, A = a_.A, Sh = g_.Sh, S = g_.S, H = gen_.H, L = gen_.L, Dp = gen_.Dp,
                  Kp = gen_.Kp, Dq = gen_.Dpred;
    auto Z = [&](Shape s) { return ctx_.zeros(std::move(s)); };
    // Output Linear, GRU.
    Tensor dout = Z({T * B, H});
    linear_backward(ctx_, dpred.reshaped({T * B, Dq}), f.out.reshaped({T * B, H}), gen_.output, &dout,
                    &gc_.output.w_t, &gc_.output.b);
    Tensor dg = Z({T, B, H + Kp}), dh0 = Z({L, B, H});
    gru_backward(ctx_, gen_.gru, f.g, f.hinit, f.acts, f.out, dout.reshaped({T, B, H}), nullptr, &dg, &dh0, gc_.gru);
    Tensor dei = Z({T, B, H}), dxg = Z({T, B, Kp});
    concat_backward(ctx_, dg, 2, {&dei, &dxg});
    Tensor deip = Z({T * B, H});
    activation_backward(ctx_, f.eip, dei.reshaped({T * B, H}), deip, Activation::elu);
    Tensor dx = Z({T * B, Kp});
    linear_backward(ctx_, deip, f.x.reshaped({T * B, Kp}), gen_.input, &dx, &gc_.input.w_t, &gc_.input.b);
    add(ctx_, dx, dxg.reshaped({T * B, Kp}), dx);
    Tensor dpose = Z({T, B, Dp}), daud = Z({T, B, A}), dhigh, dzrep = Z({T, B, S}), dpad;
    std::vector<Tensor*> dxs{&dpose, &daud};
    if (a_.has_high) {
      dhigh = Z(f.high.shape());
      dxs.push_back(&dhigh);
    }
    dxs.push_back(&dzrep);
    if (!f.pad.empty()) {
      dpad = Z(f.pad.shape());
      dxs.push_back(&dpad);
    }
    concat_backward(ctx_, dx.reshaped({T, B, Kp}), 2, dxs);
    Tensor dz = Z({1, B * S});
    mean_time_forward(ctx_, dzrep.reshaped({1, T, B * S}), dz);
    scale(ctx_, dz, float(T), 0.0f, dz);
    dz = dz.reshaped({B, S});
    // Cell-state encoder.
    Tensor de = Z({B, H}), del = Z({B, H});
    for (int64_t l = 0; l < L; ++l) {
      Tensor dhl = Z({1, B, H}), dhp = Z({B, H});
      slice(ctx_, dh0, 0, l, 1, dhl);
      activation_backward(ctx_, f.hp[size_t(l)], dhl.reshaped({B, H}), dhp, Activation::tanh);
      linear_backward(ctx_, dhp, f.e, gen_.cell_out[size_t(l)], &del, &gc_.cell_out[size_t(l)].w_t,
                      &gc_.cell_out[size_t(l)].b);
      add(ctx_, de, del, de);
    }
    Tensor dep = Z({B, H}), dcat = Z({B, Dp + S});
    activation_backward(ctx_, f.ep, de, dep, Activation::elu);
    linear_backward(ctx_, dep, f.cat, gen_.cell_in, &dcat, &gc_.cell_in.w_t, &gc_.cell_in.b);
    Tensor dseed = Z({B, Dp}), dzc = Z({B, S});
    concat_backward(ctx_, dcat, 1, {&dseed, &dzc});
    add(ctx_, dz, dzc, dz);
    // Reparameterisation: d mu = dz, d logvar = ½ dz (z − mu).
    Tensor mu = Z({B, S}), zm = Z({B, S}), dlv = Z({B, S}), dst = Z({B, 2 * S});
    slice(ctx_, f.stats, 1, 0, S, mu);
    axpby(ctx_, 1.0f, f.z, -1.0f, mu, zm);
    mul(ctx_, dz, zm, dlv);
    scale(ctx_, dlv, 0.5f, 0.0f, dlv);
    concat(ctx_, {dz, dlv}, 1, dst);
    add(ctx_, dstats, dst, dstats);
    // Gesture encoder.
    Tensor dpooled = Z({B, S});
    linear_backward(ctx_, dstats, f.pooled, g_.head, &dpooled, &gg_.head.w_t, &gg_.head.b);
    Tensor dh = Z({B, T, S});
    mean_time_backward(ctx_, dpooled, dh);
    for (size_t ii = g_.attn.size(); ii-- > 0;) {
      Tensor dres = Z({B, T, S}), dhin = Z({B, T, S});
      layernorm_backward(ctx_, dh, f.res[ii], g_.attn_g[ii], f.hm[ii], f.hr[ii], &dres, &gg_.ag[ii], &gg_.ab[ii]);
      attention_block_backward(ctx_, f.hin[ii], g_.attn[ii], g_.heads, Tensor(), false, dres, &dhin, gg_.attn[ii]);
      add(ctx_, dres, dhin, dhin);
      dh = dhin;
    }
    Tensor dn1c = Z({B, Sh, T}), dn1 = Z({B, T, Sh});
    conv_norm_backward(dh, f.n1c, g_.c2w, g_.n2g, f.b2, &dn1c, gg_.c2w, gg_.c2b, gg_.n2g, gg_.n2b);
    transpose_last2(ctx_, dn1c, dn1);
    conv_norm_backward(dn1, f.style, g_.c1w, g_.n1g, f.b1, nullptr, gg_.c1w, gg_.c1b, gg_.n1g, gg_.n1b);
    // Audio encoder.
    const int64_t C = a_.C, Tf = f.feats.dim(2);
    Tensor dbta = Z({B, T, A}), da3 = Z({B, A, T}), da3p = Z({B, A, T});
    transpose_blocks(ctx_, daud, T, B, A, dbta);
    transpose_last2(ctx_, dbta, da3);
    activation_backward(ctx_, f.a3p, da3, da3p, Activation::elu);
    Conv1dArgs k1;
    Tensor da2 = Z({B, C, T}), da2p = Z({B, C, T}), da1 = Z({B, C, Tf}), da1p = Z({B, C, Tf});
    conv1d_backward(ctx_, da3p, f.a2, a_.lw, &da2, &ga_.lw, &ga_.lb, k1);
    activation_backward(ctx_, f.a2p, da2, da2p, Activation::elu);
    conv1d_backward(ctx_, da2p, f.a1, a_.c2w, &da1, &ga_.c2w, &ga_.c2b, k1);
    activation_backward(ctx_, f.a1p, da1, da1p, Activation::elu);
    conv1d_backward(ctx_, da1p, f.feats, a_.c1w, nullptr, &ga_.c1w, &ga_.c1b, k1);
    if (a_.has_high) {
      Tensor dhp = Z(f.high_p.shape());
      activation_backward(ctx_, f.high_p, dhigh.reshaped(f.high_p.shape()), dhp, Activation::elu);
      linear_backward(ctx_, dhp, f.wavlm.reshaped({T * B, a_.high.in}), a_.high, nullptr, &ga_.high.w_t,
                      &ga_.high.b);
    }
  }

  // One forward + backward (gradients accumulated into the ParamSet's); returns the loss terms.
  Terms forward_backward(const std::vector<Window>& ws) {
    Fwd f;
    assemble(f, ws, true);
    forward(f);
    Tensor dpred = ctx_.zeros(f.pred.shape()), dstats = ctx_.zeros(f.stats.shape());
    losses(f, &dpred, &dstats);
    backward(f, dpred, dstats);
    last_loss_ = f.loss;
    return {};
  }

  Terms probe(bool with_grads) override {
    std::vector<Window> ws(train_windows_.begin(),
                           train_windows_.begin() + std::min(train_windows_.size(), size_t(o_.batch)));
    if (with_grads) {
      tr_.params().zero_grads(ctx_);
      forward_backward(ws);
      ctx_.run();
      return terms(ctx_.read(last_loss_));
    }
    Fwd f;
    assemble(f, ws, true);
    forward(f);
    losses(f, nullptr, nullptr);
    return terms(ctx_.read(f.loss));
  }
  Trainable& trainable() override { return tr_; }

  Terms step() override {
    const std::vector<Window> ws = sampler_.next(o_.batch);
    tr_.params().zero_grads(ctx_);
    forward_backward(ws);
    Tensor clip = adam_.step(ctx_, tr_.params());
    tr_.refresh(ctx_);
    ctx_.run();
    ++iteration_;
    Terms t = terms(ctx_.read(last_loss_));
    if (!clip.empty()) t.push_back({"grad_norm", std::sqrt(double(ctx_.read(clip)[1]))});
    return t;
  }

  Terms validate() override {
    if (val_windows_.empty()) return {};
    std::vector<double> sum(3, 0.0);
    int64_t n = 0;
    for (size_t i = 0; i < val_windows_.size(); i += size_t(o_.batch)) {
      std::vector<Window> ws(val_windows_.begin() + i,
                             val_windows_.begin() + std::min(val_windows_.size(), i + size_t(o_.batch)));
      Fwd f;
      assemble(f, ws, false);  // z = mu
      forward(f);
      losses(f, nullptr, nullptr);
      const std::vector<float> l = ctx_.read(f.loss);
      for (int k = 0; k < 3; ++k) sum[size_t(k)] += double(l[size_t(k)]) * double(ws.size());
      n += int64_t(ws.size());
    }
    std::vector<float> mean(3);
    for (int k = 0; k < 3; ++k) mean[size_t(k)] = float(sum[size_t(k)] / double(n));
    return terms(mean);
  }

  Checkpoint save_state() override {
    Checkpoint c;
    tr_.to_host(ctx_, c.tensors);
    for (auto& [k, v] : adam_.state(ctx_, tr_.params())) c.tensors["adam." + k] = {{int64_t(v.size())}, v};
    c.state = {{"stage", "gen"}, {"iteration", iteration_}, {"epoch", sampler_.epoch()},
               {"cursor", sampler_.cursor()}, {"seed", o_.seed}};
    return c;
  }

  void load_state(const Checkpoint& c) override {
    check(c.state.value("stage", "") == "gen", "train gen: the checkpoint is not a stage-2 (gen) checkpoint");
    model::HostParams hp = m_.params;
    for (const auto& [k, v] : c.tensors)
      if (hp.count(k)) hp[k] = v;
    // Re-pack on the CPU and copy every buffer into the trained tensors (handles stay valid).
    Context cpu = Context::cpu();
    model::AudioEncoderWeights a = model::pack_audio_encoder(cpu, hp, m_.config);
    model::GestureEncoderWeights g = model::pack_gesture_encoder(cpu, hp, m_.config);
    model::GeneratorWeights gen = model::pack_generator(cpu, hp, m_.config);
    auto cp = [&](Tensor& d, const Tensor& s) {
      if (!d.empty()) ctx_.write(d, s.data());
    };
    auto cpl = [&](LinearWeights& d, const LinearWeights& s) {
      cp(d.w, s.w);
      cp(d.w_t, s.w_t);
      cp(d.bias, s.bias);
    };
    cp(a_.c1w, a.c1w), cp(a_.c1b, a.c1b), cp(a_.c2w, a.c2w), cp(a_.c2b, a.c2b), cp(a_.lw, a.lw), cp(a_.lb, a.lb);
    if (a_.has_high) cpl(a_.high, a.high);
    cp(g_.c1w, g.c1w), cp(g_.c1b, g.c1b), cp(g_.n1g, g.n1g), cp(g_.n1b, g.n1b);
    cp(g_.c2w, g.c2w), cp(g_.c2b, g.c2b), cp(g_.n2g, g.n2g), cp(g_.n2b, g.n2b);
    for (size_t i = 0; i < g_.attn.size(); ++i) {
      cpl(g_.attn[i].in_proj, g.attn[i].in_proj);
      cpl(g_.attn[i].out_proj, g.attn[i].out_proj);
      cp(g_.attn_g[i], g.attn_g[i]);
      cp(g_.attn_b[i], g.attn_b[i]);
    }
    cpl(g_.head, g.head);
    cpl(gen_.cell_in, gen.cell_in);
    for (size_t l = 0; l < gen_.cell_out.size(); ++l) cpl(gen_.cell_out[l], gen.cell_out[l]);
    cpl(gen_.input, gen.input);
    cpl(gen_.output, gen.output);
    for (size_t l = 0; l < gen_.gru.layers.size(); ++l) {
      cpl(gen_.gru.layers[l].ih, gen.gru.layers[l].ih);
      cpl(gen_.gru.layers[l].hh, gen.gru.layers[l].hh);
      cp(gen_.gru.layers[l].b_hh, gen.gru.layers[l].b_hh);
    }
    std::map<std::string, std::vector<float>> st;
    for (const auto& [k, v] : c.tensors)
      if (k.rfind("adam.", 0) == 0) st[k.substr(5)] = v.data;
    adam_.load_state(ctx_, tr_.params(), st);
    const auto position = [&](const char* key) {
      return io::json_as<int64_t>(c.state.at(key), "train gen: the checkpoint's " + std::string(key));
    };
    iteration_ = position("iteration");
    sampler_.seek(position("epoch"), position("cursor"));
  }

  void write_back(model::CasgModel& m) override {
    tr_.to_model(ctx_, m.params);
    // Default style: mean mu over the training windows.
    const int64_t S = g_.S;
    std::vector<double> acc(static_cast<size_t>(S), 0.0);
    int64_t n = 0;
    for (size_t i = 0; i < train_windows_.size(); i += size_t(o_.batch)) {
      std::vector<Window> ws(train_windows_.begin() + i,
                             train_windows_.begin() + std::min(train_windows_.size(), i + size_t(o_.batch)));
      Fwd f;
      assemble(f, ws, false);
      forward(f);
      const std::vector<float> st = ctx_.read(f.stats);
      for (size_t b = 0; b < ws.size(); ++b)
        for (int64_t s = 0; s < S; ++s) acc[size_t(s)] += st[b * size_t(2 * S) + size_t(s)];
      n += int64_t(ws.size());
    }
    std::vector<float> style(static_cast<size_t>(S));
    for (int64_t s = 0; s < S; ++s) style[size_t(s)] = float(acc[size_t(s)] / double(std::max<int64_t>(n, 1)));
    m.params["style.default"].data = style;
  }


 private:
  Context& ctx_;
  model::CasgModel& m_;
  const Cache& cache_;
  TrainOptions o_;
  int64_t T_ = 64;
  std::vector<Window> train_windows_, val_windows_;
  WindowSampler sampler_;
  std::vector<float> in_mean_, in_std_, out_mean_, out_std_;
  model::AudioEncoderWeights a_;
  model::GestureEncoderWeights g_;
  model::GeneratorWeights gen_;
  Trainable tr_;
  struct {
    Tensor c1w, c1b, c2w, c2b, lw, lb;
    Trainable::LinearGrads high;
  } ga_;
  struct {
    Tensor c1w, c1b, n1g, n1b, c2w, c2b, n2g, n2b;
    std::vector<AttentionGrads> attn;
    std::vector<Tensor> ag, ab;
    Trainable::LinearGrads head;
  } gg_;
  struct {
    Trainable::LinearGrads cell_in, input, output;
    std::vector<Trainable::LinearGrads> cell_out;
    GruGrads gru;
  } gc_;
  Adam adam_;
  Tensor weights_, pe_, last_loss_;
};

}  // namespace

std::unique_ptr<Trainer> make_gen_trainer(Context& ctx, model::CasgModel& m, const Cache& cache,
                                          const TrainOptions& o) {
  return std::make_unique<GenTrainer>(ctx, m, cache, o);
}

}  // namespace casg::train
