// Stage 2: audio encoder, gesture encoder, cell-state encoder and generator (model/*.hpp), on
// windows of T frames whose first input pose is the recorded pose s − 1 (normalised encoder
// layout; the mean pose at a clip's start). The recipe (train/gen_recipe.hpp) chooses the
// rollout:
//   free-running (the default): every later frame's input pose is the model's own previous
//     prediction after generation's feedback (feedback_pose), one GRU step at a time, and the
//     backward runs through the whole rollout (BPTT across the GRU steps, the output Linear, the
//     feedback and the next input's assembly);
//   teacher-forced: frame t's input pose is the recorded pose t − 1, the GRU in sequence mode.
// Validation is always free-running, as generation is. Losses (each logged): L1 or MSE per
// feature group of the prediction layout (root velocity, root angular velocity, positions,
// rotations, velocities, angular velocities), in raw units by default; finite differences of the
// local positions and rotations; the integrated root against the recorded one; character-space
// joints after forward kinematics (positions, rotations, velocities, angular velocities and
// their differences; train/forward_kinematics); the MAE of accelerations; KL(style ‖ N(0, I))
// with an annealed weight. The SEM is frozen and not in the graph (at generation it refines
// finished windows).
// The gesture encoder sees a style clip of the recorded motion centred on the window and longer
// than it (as ZeroEGGS' style encoder does; style_start) and z is drawn with the reparameterisation
// trick (eps from a seeded RNG per iteration). A model with the WavLM branch reads the cache's
// WavLM features (already at the motion rate) through its high-level Linear + ELU; WavLM itself is
// frozen.
#include <cmath>
#include <random>

#include "core/error.hpp"
#include "kernels/concat.hpp"
#include "kernels/conv1d.hpp"
#include "kernels/elementwise.hpp"
#include "kernels/layernorm.hpp"
#include "kernels/mean_time.hpp"
#include "kernels/reduce.hpp"
#include "kernels/reparameterize.hpp"
#include "kernels/transpose.hpp"
#include "model/audio_encoder.hpp"
#include "model/generator.hpp"
#include "model/gesture_encoder.hpp"
#include "model/params.hpp"
#include "motion/rotations.hpp"
#include "train/forward_kinematics.hpp"
#include "train/root_integration_backward.hpp"
#include "train/trainable.hpp"
#include "train/trainer.hpp"

namespace casg::train {

namespace {

class GenTrainer : public Trainer {
 public:
  // A temporary of the step being recorded: on Vulkan it must outlive the recording until the
  // context runs it (model::scratch), or the next allocation would be handed its memory.

  GenTrainer(Context& ctx, model::CasgModel& m, const Cache& cache, const TrainOptions& o)
      : ctx_(ctx), m_(m), cache_(cache), o_(o) {
    const model::ModelConfig& c = m.config;
    check(!c.has_wavlm() || cache.wavlm.dim == c.wavlm_dim,
          cache.dir.string() +
              ": no WavLM features of the model's width (prepare the cache with --wavlm)");
    T_ = o.window > 0 ? o.window : 64;
    Ts_ = o.gen.style_frames > 0 ? o.gen.style_frames : 2 * T_;
    const int64_t stride = o.stride > 0 ? o.stride : std::max<int64_t>(1, T_ / 4);
    train_windows_ = make_windows(cache, T_, stride, false);
    val_windows_ = spread_windows(make_windows(cache, T_, stride, true), o.val_windows);
    dt_ = float(1.0 / cache.fps);
    lay_ = motion::FeatureLayout::prediction(c.joints);
    sampler_ = WindowSampler(train_windows_, o.seed);
    in_mean_ = m.params.at("norm.input.mean").data;
    in_std_ = m.params.at("norm.input.std").data;
    out_mean_ = m.params.at("norm.output.mean").data;
    out_std_ = m.params.at("norm.output.std").data;
    pack(m.params);
    register_params();
    AdamConfig ac = o.adam;
    if (ac.decay_every <= 0)
      ac.decay_every =
          std::max<int64_t>(1, int64_t(train_windows_.size()) / dp_.global_batch(o.batch));
    adam_ = Adam(ac);
    dp_.check_same(int64_t(train_windows_.size()), "training windows");
    dp_.check_same(tr_.params().numel(), "trained parameters");
    make_loss_weights();
    // The feedback's affine map over the pose columns (feedback_pose).
    std::vector<float> fs(size_t(gen_.Dp)), fc(size_t(gen_.Dp));
    for (size_t i = 0; i < fs.size(); ++i) {
      fs[i] = out_std_[lay_.root_velocity + i] / in_std_[i];
      fc[i] = (out_mean_[lay_.root_velocity + i] - in_mean_[i]) / in_std_[i];
    }
    fb_scale_ = ctx.from({gen_.Dp}, fs);
    fb_shift_ = ctx.from({gen_.Dp}, fc);
    out_std_t_ = ctx.from({gen_.Dpred}, out_std_);
    out_mean_t_ = ctx.from({gen_.Dpred}, out_mean_);
    std::vector<int> parents;
    for (const motion::Joint& j : m.skeleton.joints) parents.push_back(j.parent);
    fk_ = make_forward_kinematics(ctx, lay_, parents);
  }

  // Per-feature weights of each term over the prediction (frame, difference and acceleration
  // terms): λ over the term's groups scaled by Dq / (the groups' width), so a term is λ × the
  // mean over its own features (as ZeroEGGS' torch.mean per term), and in raw units the output
  // std (L1) or its square (MSE): |p·σ + μ − (t·σ + μ)| = σ |p − t|, so the normalised
  // prediction's loss with these weights is exactly the loss of the denormalised one.
  void make_loss_weights() {
    const GenRecipe& r = o_.gen;
    const auto weights = [&](const std::vector<std::string>& groups, float lambda, bool squared) {
      std::map<std::string, float> by;
      for (const std::string& g : groups) by[g] = 1.0f;
      std::vector<float> w = feature_weights(lay_, by, 0.0f);
      double width = 0;
      for (float v : w) width += v;
      check(width > 0, "train gen: a loss term over no features");
      for (size_t d = 0; d < w.size(); ++d) {
        const float unit = r.raw_units ? (squared ? out_std_[d] * out_std_[d] : out_std_[d]) : 1.0f;
        w[d] *= lambda * float(double(w.size()) / width) * unit;
      }
      return ctx_.from({int64_t(w.size())}, w);
    };
    const GenLossWeights& w = r.weights;
    const bool sq = r.distance == Distance::mse;
    // A term weighed 0 is not computed (its logged value stays 0).
    using TermWeights = std::vector<std::pair<Term, Tensor>>;
    const auto weigh = [](TermWeights& to, Term term, float lambda, const auto& make) {
      if (lambda > 0) to.push_back({term, make(lambda)});
    };
    const auto over = [&](std::vector<std::string> groups, bool squared) {
      return [&, groups, squared](float lambda) { return weights(groups, lambda, squared); };
    };
    weigh(frame_terms_, kRootVel, w.root_vel, over({"root_velocity"}, sq));
    weigh(frame_terms_, kRootVrt, w.root_vrt, over({"root_angular_velocity"}, sq));
    weigh(frame_terms_, kLpos, w.lpos, over({"positions"}, sq));
    weigh(frame_terms_, kLrot, w.lrot, over({"rotations"}, sq));
    weigh(frame_terms_, kLvel, w.lvel, over({"velocities"}, sq));
    weigh(frame_terms_, kLvrt, w.lvrt, over({"angular_velocities"}, sq));
    // Differences over dt are velocities (per s in raw units), second differences over dt²
    // accelerations (per s²).
    const float per_s = r.raw_units ? 1.0f / dt_ : 1.0f;
    weigh(diff_terms_, kLdvl, w.ldvl * per_s, over({"positions"}, false));
    weigh(diff_terms_, kLdvt, w.ldvt * per_s, over({"rotations"}, false));
    weigh(accel_terms_, kAccel, w.accel * per_s * per_s, over(w.accel_groups, false));
    // The character-space terms read fk's [.., 18] rows: weights over each term's part, scaled
    // to a mean over it. They are always in raw units: kinematics of z-scores means nothing.
    const auto part = [&](int64_t first, int64_t width) {
      return [&, first, width](float lambda) {
        std::vector<float> v(size_t(kFkWidth), 0.0f);
        for (int64_t e = first; e < first + width; ++e)
          v[size_t(e)] = lambda * float(kFkWidth) / float(width);
        return ctx_.from({kFkWidth}, v);
      };
    };
    weigh(fk_terms_, kCpos, w.cpos, part(kFkPosition, 3));
    weigh(fk_terms_, kCrot, w.crot, part(kFkRotation, 9));
    weigh(fk_terms_, kCvel, w.cvel, part(kFkVelocity, 3));
    weigh(fk_terms_, kCvrt, w.cvrt, part(kFkAngularVelocity, 3));
    weigh(fk_diff_terms_, kCdvl, w.cdvl / dt_, part(kFkPosition, 3));
    weigh(fk_diff_terms_, kCdvt, w.cdvt / dt_, part(kFkRotation, 9));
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
      gc_.cell_out.push_back(
          tr_.linear(ctx_, "generator.cell.out" + std::to_string(l), gen_.cell_out[size_t(l)]));
    gc_.input = tr_.linear(ctx_, "generator.input", gen_.input, c.input_dims());
    gc_.gru = tr_.gru(ctx_, "generator.gru", gen_.gru, gen_.H + c.input_dims());
    gc_.output = tr_.linear(ctx_, "generator.output", gen_.output);
  }

  // Everything one forward keeps for its backward.
  struct Fwd {
    int64_t B = 0;
    // host-built inputs
    Tensor feats, wavlm, style, pose_prev, seed, target, eps;
    Tensor root_pos,
        root_rot;  // the recorded root relative to the window's first frame (root terms)
    Tensor target_raw,
        target_fk;  // the recording in raw units and its forward kinematics (fk terms)
    // the modules' forwards (model/*) with what their backwards need
    model::AudioLowActivations audio;
    Tensor a3, a_bta, audio_tm, high_p, high;  // a3: the audio embedding; high: the WavLM branch's
    model::GestureEncoderActivations gesture;
    Tensor stats, z;
    model::CellStateActivations cell;
    Tensor hinit;
    // generator: rest = [audio | high | z | 0 pad] of every frame (the input but the pose)
    Tensor zrep, pad, rest, pred, loss;
    bool teacher_forced = false;
    // teacher-forced: the whole window in sequence mode
    Tensor x, eip, g, out;
    GruActivations acts;
    // free-running: per step t, h[t] the state before it (h[0] = hinit)
    std::vector<Tensor> xt, eipt, gt, ht, outt, predt;
    std::vector<GruActivations> actst;
  };

  float norm_in(int64_t d, float v) const { return (v - in_mean_[size_t(d)]) / in_std_[size_t(d)]; }

  // ws: the global batch's windows from `first` on (data parallelism: this rank's part), whose
  // noise is the global batch's from row `first` on, so that it does not depend on the ranks.
  void assemble(Fwd& f, const std::vector<Window>& ws, bool draw_eps, int64_t first = 0) {
    const int64_t B = int64_t(ws.size()), T = T_, Dp = gen_.Dp, Dq = gen_.Dpred, F = a_.F,
                  Dw = a_.high.in;
    const int64_t p = (a_.K - 1) / 2, Tf = T + 2 * p;
    std::vector<float> wavlm(a_.has_high ? size_t(T * B * Dw) : 0);
    std::vector<float> feats(size_t(B * F * Tf)), style(size_t(B * Dp * Ts_)),
        prev(size_t(T * B * Dp)), seed(size_t(B * Dp)), target(size_t(T * B * Dq)),
        eps(size_t(B * g_.S), 0.0f), root_pos(root_terms() ? size_t(T * B * 3) : 0),
        root_rot(root_terms() ? size_t(T * B * 6) : 0),
        target_raw(fk_terms() ? size_t(T * B * Dq) : 0);
    for (int64_t b = 0; b < B; ++b) {
      const CacheClip& c = cache_.clips[size_t(ws[size_t(b)].clip)];
      const int64_t s = ws[size_t(b)].start;
      std::vector<float> rows(size_t(Tf * F));  // the window's front-end rows, edges replicated
      for (int64_t i = 0; i < Tf; ++i) {
        const int64_t fr = std::clamp<int64_t>(s - p + i, 0, c.frames - 1);
        std::copy_n(c.audio.data() + fr * F, F, rows.data() + i * F);
      }
      model::normalize_audio_rows(a_, rows);
      for (int64_t i = 0; i < Tf; ++i)
        for (int64_t k = 0; k < F; ++k)
          feats[size_t((b * F + k) * Tf + i)] = rows[size_t(i * F + k)];
      for (int64_t t = 0; t < T; ++t) {
        const float* pr = c.pred.data() + (s + t) * Dq;
        float* tg = target.data() + (t * B + b) * Dq;
        for (int64_t d = 0; d < Dq; ++d)
          tg[d] = (pr[d] - out_mean_[size_t(d)]) / out_std_[size_t(d)];
        if (fk_terms()) std::copy_n(pr, Dq, target_raw.data() + (t * B + b) * Dq);
        if (a_.has_high)
          std::copy_n(c.wavlm.data() + (s + t) * Dw, Dw, wavlm.data() + (t * B + b) * Dw);
        float* pv = prev.data() + (t * B + b) * Dp;
        if (s + t - 1 >= 0) {
          const float* pp = c.pose.data() + (s + t - 1) * Dp;
          for (int64_t d = 0; d < Dp; ++d) pv[d] = norm_in(d, pp[d]);
        }  // else the mean pose: 0
      }
      std::copy(prev.begin() + b * Dp, prev.begin() + (b + 1) * Dp, seed.begin() + b * Dp);
      if (root_terms()) relative_root(c, s, b, B, root_pos, root_rot);
      for (int64_t t = 0; t < Ts_; ++t) {
        const float* pose = c.pose.data() + style_frame(c, s, t) * Dp;
        for (int64_t d = 0; d < Dp; ++d)
          style[size_t((b * Dp + d) * Ts_ + t)] = norm_in(d, pose[d]);
      }
      c.release();  // the window is copied: its pages leave memory (train/clip_rows.hpp)
    }
    if (draw_eps) {
      std::mt19937_64 rng(o_.seed * 0x2545F4914F6CDD1Dull + uint64_t(iteration_));
      std::normal_distribution<float> n(0.0f, 1.0f);
      for (int64_t i = 0; i < first * g_.S; ++i) n(rng);  // the rows of the ranks before this one
      for (float& v : eps) v = n(rng);
    }
    f.B = B;
    f.feats = ctx_.from({B, F, Tf}, feats);
    if (a_.has_high) f.wavlm = ctx_.from({T, B, Dw}, wavlm);
    f.style = ctx_.from({B, Dp, Ts_}, style);
    f.pose_prev = ctx_.from({T, B, Dp}, prev);
    f.seed = ctx_.from({B, Dp}, seed);
    f.target = ctx_.from({T, B, Dq}, target);
    f.eps = ctx_.from({B, g_.S}, eps);
    if (root_terms()) {
      f.root_pos = ctx_.from({T, B, 3}, root_pos);
      f.root_rot = ctx_.from({T, B, 6}, root_rot);
    }
    if (fk_terms()) {
      f.target_raw = ctx_.from({T, B, Dq}, target_raw);  // kept: the recorded step reads it later
      f.target_fk = ctx_.zeros({T * B, lay_.joints, kFkWidth});
      forward_kinematics(ctx_, fk_, f.target_raw, f.target_fk);
    }
  }

  bool root_terms() const { return o_.gen.weights.root_terms(); }
  bool fk_terms() const { return o_.gen.weights.fk_terms(); }

  // Frame t of the style clip of the window starting at s: Ts frames centred on the window,
  // shifted to stay inside the window's part of the clip (training or validation: no held-out
  // motion reaches the style encoder in training), as ZeroEGGS' dataset shifts it at a take's
  // edges. A part shorter than Ts repeats its last frame.
  int64_t style_frame(const CacheClip& c, int64_t s, int64_t t) const {
    const bool validation = s >= c.val_from;
    const int64_t lo = validation ? c.val_from : 0, hi = validation ? c.frames : c.val_from;
    const int64_t start = std::max(lo, std::min(s + T_ / 2 - Ts_ / 2, hi - Ts_));
    return std::min(start + t, hi - 1);
  }

  // The recorded root of frames s .. s + T − 1 in frame s's root space (where generation's
  // integration starts: origin, identity), into item b of pos [T, B, 3] and rot [T, B, 6].
  void relative_root(const CacheClip& c, int64_t s, int64_t b, int64_t B, std::vector<float>& pos,
                     std::vector<float>& rot) const {
    const auto root = [&](int64_t frame, glm::dvec3& p, glm::dmat3& r) {
      const float* row = c.pred.data() + frame * gen_.Dpred;
      double six[6];
      for (int k = 0; k < 6; ++k) six[k] = row[lay_.root_rotation + k];
      r = motion::two_axis_to_matrix(six);
      p = {row[lay_.root_position], row[lay_.root_position + 1], row[lay_.root_position + 2]};
    };
    glm::dvec3 p0, p;
    glm::dmat3 r0, r;
    root(s, p0, r0);
    const glm::dmat3 inv0 = glm::transpose(r0);
    for (int64_t t = 0; t < T_; ++t) {
      root(s + t, p, r);
      const glm::dvec3 rp = inv0 * (p - p0);
      double six[6];
      motion::matrix_to_two_axis(inv0 * r, six);
      for (int k = 0; k < 3; ++k) pos[size_t((t * B + b) * 3 + k)] = float(rp[k]);
      for (int k = 0; k < 6; ++k) rot[size_t((t * B + b) * 6 + k)] = float(six[k]);
    }
  }

  // A gesture-encoder block's backward: dy [B, T, Cout] -> dx [B, Cin, T] (when wanted) and the
  // block's parameter gradients.
  void conv_norm_backward(const Tensor& dy, const Tensor& x, const Tensor& w, const Tensor& gamma,
                          const model::GestureEncoderActivations::ConvNorm& s, Tensor* dx,
                          Tensor& dw, Tensor& db, Tensor& dgamma, Tensor& dbeta) {
    Tensor dact_tc = ctx_.zeros(s.act_tc.shape()), dact = ctx_.zeros(s.act.shape()),
           dconv = ctx_.zeros(s.conv.shape());
    layernorm_backward(ctx_, dy, s.act_tc, gamma, s.mean, s.rstd, &dact_tc, &dgamma, &dbeta);
    transpose(ctx_, dact_tc, dact);
    activation_backward(ctx_, s.conv, dact, dconv, Activation::relu);
    conv1d_backward(ctx_, dconv, x, w, dx, &dw, &db, model::gesture_conv_args(g_));
  }

  void forward(Fwd& f) {
    const int64_t B = f.B, T = T_, A = a_.A, S = g_.S, H = gen_.H, L = gen_.L, Dp = gen_.Dp,
                  Kp = gen_.Kp, Dq = gen_.Dpred;
    // Audio encoder (the window's features already hold the k31 conv's context).
    f.a3 = ctx_.zeros({B, A, T});
    model::audio_low_forward(ctx_, a_, f.feats, 0, f.a3, &f.audio);
    f.a_bta = ctx_.zeros({B, T, A});
    transpose(ctx_, f.a3, f.a_bta);
    f.audio_tm = ctx_.zeros({T, B, A});
    transpose_blocks(ctx_, f.a_bta, B, T, A, f.audio_tm);
    if (a_.has_high) {
      f.high_p = ctx_.zeros({T * B, a_.A2});
      f.high = ctx_.zeros({T, B, a_.A2});
      linear_forward(ctx_, f.wavlm.reshaped({T * B, a_.high.in}), a_.high, f.high_p);
      activation_forward(ctx_, f.high_p, f.high, Activation::elu);
    }
    // Gesture encoder on the style clip (the window's motion and around it).
    f.stats = ctx_.zeros({B, 2 * S});
    model::gesture_encoder_forward(ctx_, g_, f.style, f.stats, &f.gesture);
    f.z = ctx_.zeros({B, S});
    reparameterize(ctx_, f.stats, f.eps, 1.0f, f.z);
    // Cell-state encoder.
    f.hinit = ctx_.zeros({L, B, H});
    model::cell_state_forward(ctx_, gen_, f.seed, f.z, f.hinit, &f.cell);
    // Generator.
    f.zrep = ctx_.zeros({T, B, S});
    axpby(ctx_, 0.0f, f.zrep, 1.0f, f.z, f.zrep);
    const int64_t din = Dp + A + a_.A2 + S;
    std::vector<Tensor> rest{f.audio_tm};
    if (a_.has_high) rest.push_back(f.high);
    rest.push_back(f.zrep);
    if (Kp > din) {
      f.pad = ctx_.zeros({T, B, Kp - din});
      rest.push_back(f.pad);
    }
    f.rest = ctx_.zeros({T, B, Kp - Dp});
    concat(ctx_, rest, 2, f.rest);
    f.pred = ctx_.zeros({T, B, Dq});
    if (f.teacher_forced)
      generator_teacher_forced(f);
    else
      generator_free_running(f);
    f.loss = ctx_.zeros({kTerms});
  }

  // Frame t's input pose is the recorded pose t − 1: the GRU runs in sequence mode.
  void generator_teacher_forced(Fwd& f) {
    const int64_t B = f.B, T = T_, H = gen_.H, Kp = gen_.Kp, Dq = gen_.Dpred;
    f.x = ctx_.zeros({T, B, Kp});
    concat(ctx_, {f.pose_prev, f.rest}, 2, f.x);
    f.eip = ctx_.zeros({T * B, H});
    Tensor ei = ctx_.zeros({T, B, H});
    linear_forward(ctx_, f.x.reshaped({T * B, Kp}), gen_.input, f.eip);
    activation_forward(ctx_, f.eip, ei, Activation::elu);
    f.g = ctx_.zeros({T, B, H + Kp});
    concat(ctx_, {ei, f.x}, 2, f.g);
    f.out = ctx_.zeros({T, B, H});
    f.acts = gru_activations(ctx_, gen_.gru, T, B);
    gru_forward(ctx_, gen_.gru, f.g, f.hinit, f.out, nullptr, &f.acts);
    Tensor pflat = f.pred.reshaped({T * B, Dq});
    linear_forward(ctx_, f.out.reshaped({T * B, H}), gen_.output, pflat);
  }

  // Frame 0's input pose is the recorded seed; every later frame's is the model's own previous
  // prediction after generation's feedback (feedback_pose), one GRU step at a time.
  void generator_free_running(Fwd& f) {
    const int64_t B = f.B, T = T_, H = gen_.H, L = gen_.L, Dp = gen_.Dp, Kp = gen_.Kp,
                  Dq = gen_.Dpred;
    f.xt.clear(), f.eipt.clear(), f.gt.clear(), f.outt.clear(), f.predt.clear(), f.actst.clear();
    f.ht = {f.hinit};
    Tensor pose = f.seed;
    for (int64_t t = 0; t < T; ++t) {
      Tensor rest_t = ctx_.zeros({1, B, Kp - Dp}), x = ctx_.zeros({B, Kp}),
             eip = ctx_.zeros({B, H}), ei = ctx_.zeros({B, H}), g = ctx_.zeros({1, B, H + Kp}),
             out = ctx_.zeros({1, B, H}), h = ctx_.zeros({L, B, H}), pred = ctx_.zeros({1, B, Dq});
      slice(ctx_, f.rest, 0, t, 1, rest_t);
      concat(ctx_, {pose, rest_t.reshaped({B, Kp - Dp})}, 1, x);
      linear_forward(ctx_, x, gen_.input, eip);
      activation_forward(ctx_, eip, ei, Activation::elu);
      Tensor g2 = g.reshaped({B, H + Kp});
      concat(ctx_, {ei, x}, 1, g2);
      GruActivations acts = gru_activations(ctx_, gen_.gru, 1, B);
      gru_forward(ctx_, gen_.gru, g, f.ht.back(), out, &h, &acts);
      Tensor p2 = pred.reshaped({B, Dq});
      linear_forward(ctx_, out.reshaped({B, H}), gen_.output, p2);
      pose = feedback_pose(p2);
      f.xt.push_back(x), f.eipt.push_back(eip), f.gt.push_back(g), f.outt.push_back(out);
      f.predt.push_back(pred), f.actst.push_back(acts), f.ht.push_back(h);
    }
    concat(ctx_, f.predt, 0, f.pred);
  }

  // Generation's feedback (kernels/ar_feedback) of the pose part: the prediction from its root
  // velocity on is the encoder layout, denormalised with the output statistics and renormalised
  // with the input ones, pose = pred · out_std / in_std + (out_mean − in_mean) / in_std. The root
  // integration there writes only the output motion, never the fed-back pose, so this affine map
  // is the whole of it.
  Tensor feedback_pose(const Tensor& pred) {
    Tensor pose = ctx_.zeros({pred.dim(0), gen_.Dp});
    slice(ctx_, pred, 1, lay_.root_velocity, gen_.Dp, pose);
    mul(ctx_, pose, fb_scale_, pose);
    add(ctx_, pose, fb_shift_, pose);
    return pose;
  }

  // Every term into f.loss[term]; gradients accumulated into dpred and dstats when given.
  void losses(Fwd& f, Tensor* dpred, Tensor* dstats) {
    const GenRecipe& r = o_.gen;
    const auto distance = [&](const Tensor& p, const Tensor& t, Tensor* g, const LossOptions& lo) {
      if (r.distance == Distance::l1)
        l1_loss(ctx_, p, t, f.loss, g, lo);
      else
        mse_loss(ctx_, p, t, f.loss, g, lo);
    };
    for (const auto& [term, w] : frame_terms_)
      distance(f.pred, f.target, dpred, {1.0f, &w, true, term});
    for (const auto& [term, w] : diff_terms_)
      velocity_l1_loss(ctx_, f.pred, f.target, true, f.loss, dpred, {1.0f, &w, true, term});
    for (const auto& [term, w] : accel_terms_)
      accel_l1_loss(ctx_, f.pred, f.target, true, f.loss, dpred, {1.0f, &w, true, term});
    if (root_terms() || fk_terms()) raw_losses(f, dpred, distance);
    kl_loss(ctx_, f.stats, f.loss, dstats, {r.kl.at(iteration_), nullptr, false, kKl});
  }

  // The terms on the denormalised prediction raw = pred σ + μ (the root and forward kinematics);
  // their gradients w.r.t. raw gather in one tensor, σ times which is dpred's share.
  template <class Distance>
  void raw_losses(Fwd& f, Tensor* dpred, const Distance& distance) {
    Tensor raw = ctx_.zeros(f.pred.shape());
    mul(ctx_, f.pred, out_std_t_, raw);
    add(ctx_, raw, out_mean_t_, raw);
    Tensor draw = dpred ? ctx_.zeros(f.pred.shape()) : Tensor();
    if (root_terms()) root_losses(f, raw, dpred ? &draw : nullptr, distance);
    if (fk_terms()) fk_losses(f, raw, dpred ? &draw : nullptr, distance);
    if (!dpred) return;
    mul(ctx_, draw, out_std_t_, draw);
    add(ctx_, *dpred, draw, *dpred);
  }

  // The root as generation makes it: the root velocities integrated from the window's first
  // frame (train/root_integration_backward), against the recorded root relative to that frame
  // (assemble).
  template <class Distance>
  void root_losses(Fwd& f, const Tensor& raw, Tensor* draw, const Distance& distance) {
    const int64_t T = T_, B = f.B;
    const GenLossWeights& w = o_.gen.weights;
    Tensor pos = ctx_.zeros({T, B, 3}), rot6 = ctx_.zeros({T, B, 6});
    root_integrate(ctx_, raw, lay_.root_velocity, lay_.root_angular_velocity, dt_, pos, rot6);
    Tensor dpos, drot6;
    if (draw) dpos = ctx_.zeros(pos.shape()), drot6 = ctx_.zeros(rot6.shape());
    distance(pos, f.root_pos, draw ? &dpos : nullptr, {w.root_pos, nullptr, false, kRootPos});
    distance(rot6, f.root_rot, draw ? &drot6 : nullptr, {w.root_rot, nullptr, false, kRootRot});
    if (draw)
      root_integrate_backward(ctx_, raw, lay_.root_velocity, lay_.root_angular_velocity, dt_, rot6,
                              &dpos, &drot6, *draw);
  }

  // Character-space joints (train/forward_kinematics) against the recording's (assemble).
  template <class Distance>
  void fk_losses(Fwd& f, const Tensor& raw, Tensor* draw, const Distance& distance) {
    const int64_t T = T_, B = f.B, J = lay_.joints;
    Tensor fk = ctx_.zeros({T * B, J, kFkWidth});
    forward_kinematics(ctx_, fk_, raw, fk);
    Tensor dfk = draw ? ctx_.zeros(fk.shape()) : Tensor();
    Tensor* g = draw ? &dfk : nullptr;
    for (const auto& [term, w] : fk_terms_) distance(fk, f.target_fk, g, {1.0f, &w, true, term});
    const Tensor fk_tm = fk.reshaped({T, B * J, kFkWidth}),
                 target_tm = f.target_fk.reshaped({T, B * J, kFkWidth});
    Tensor dfk_tm = draw ? dfk.reshaped(fk_tm.shape()) : Tensor();
    for (const auto& [term, w] : fk_diff_terms_)
      velocity_l1_loss(ctx_, fk_tm, target_tm, true, f.loss, draw ? &dfk_tm : nullptr,
                       {1.0f, &w, true, term});
    if (draw) forward_kinematics_backward(ctx_, fk_, raw, fk, dfk, *draw);
  }

  Terms terms(const std::vector<float>& l) const {
    Terms t{{"loss", 0.0}};
    for (int k = 0; k < kTerms; ++k) {
      t[0].second += double(l[size_t(k)]);
      t.push_back({kTermNames[k], double(l[size_t(k)])});
    }
    return t;
  }

  // dpred [T, B, Dq] -> drest (the non-pose inputs' gradient) and dh0 (hinit's), weight
  // gradients accumulated.
  void generator_teacher_forced_backward(Fwd& f, const Tensor& dpred, Tensor& drest, Tensor& dh0) {
    const int64_t B = f.B, T = T_, H = gen_.H, Dp = gen_.Dp, Kp = gen_.Kp, Dq = gen_.Dpred;
    Tensor dout = ctx_.zeros({T * B, H});
    linear_backward(ctx_, dpred.reshaped({T * B, Dq}), f.out.reshaped({T * B, H}), gen_.output,
                    &dout, &gc_.output.w_t, &gc_.output.b);
    Tensor dg = ctx_.zeros({T, B, H + Kp});
    gru_backward(ctx_, gen_.gru, f.g, f.hinit, f.acts, f.out, dout.reshaped({T, B, H}), nullptr,
                 &dg, &dh0, gc_.gru);
    Tensor dei = ctx_.zeros({T, B, H}), dxg = ctx_.zeros({T, B, Kp});
    concat_backward(ctx_, dg, 2, {&dei, &dxg});
    Tensor deip = ctx_.zeros({T * B, H});
    activation_backward(ctx_, f.eip, dei.reshaped({T * B, H}), deip, Activation::elu);
    Tensor dx = ctx_.zeros({T * B, Kp});
    linear_backward(ctx_, deip, f.x.reshaped({T * B, Kp}), gen_.input, &dx, &gc_.input.w_t,
                    &gc_.input.b);
    add(ctx_, dx, dxg.reshaped({T * B, Kp}), dx);
    Tensor dpose = ctx_.zeros({T, B, Dp});  // the recorded poses': unused
    concat_backward(ctx_, dx.reshaped({T, B, Kp}), 2, {&dpose, &drest});
  }

  // BPTT through the rollout, t = T − 1 … 0: step t's prediction gets its loss gradient plus,
  // through the feedback, the gradient of step t + 1's input pose; the GRU state's gradient
  // carries from step to step.
  void generator_free_running_backward(Fwd& f, const Tensor& dpred, Tensor& drest, Tensor& dh0) {
    const int64_t B = f.B, T = T_, H = gen_.H, L = gen_.L, Dp = gen_.Dp, Kp = gen_.Kp,
                  Dq = gen_.Dpred;
    Tensor dh, dpose;  // from step t + 1: its state's and its input pose's gradients
    for (int64_t t = T - 1; t >= 0; --t) {
      Tensor dp = ctx_.zeros({1, B, Dq});
      slice(ctx_, dpred, 0, t, 1, dp);
      dp = dp.reshaped({B, Dq});
      if (!dpose.empty()) {
        mul(ctx_, dpose, fb_scale_, dpose);
        slice_backward(ctx_, dpose, 1, lay_.root_velocity, dp);
      }
      Tensor dout = ctx_.zeros({B, H}), dg = ctx_.zeros({1, B, H + Kp}),
             dhp = ctx_.zeros({L, B, H});
      linear_backward(ctx_, dp, f.outt[size_t(t)].reshaped({B, H}), gen_.output, &dout,
                      &gc_.output.w_t, &gc_.output.b);
      gru_backward(ctx_, gen_.gru, f.gt[size_t(t)], f.ht[size_t(t)], f.actst[size_t(t)],
                   f.outt[size_t(t)], dout.reshaped({1, B, H}), dh.empty() ? nullptr : &dh, &dg,
                   &dhp, gc_.gru);
      dh = dhp;
      Tensor dei = ctx_.zeros({B, H}), dxg = ctx_.zeros({B, Kp}), deip = ctx_.zeros({B, H}),
             dx = ctx_.zeros({B, Kp});
      concat_backward(ctx_, dg.reshaped({B, H + Kp}), 1, {&dei, &dxg});
      activation_backward(ctx_, f.eipt[size_t(t)], dei, deip, Activation::elu);
      linear_backward(ctx_, deip, f.xt[size_t(t)], gen_.input, &dx, &gc_.input.w_t, &gc_.input.b);
      add(ctx_, dx, dxg, dx);
      Tensor drt = ctx_.zeros({B, Kp - Dp});
      dpose = ctx_.zeros({B, Dp});  // at t = 0 the recorded seed's: unused
      concat_backward(ctx_, dx, 1, {&dpose, &drt});
      slice_backward(ctx_, drt.reshaped({1, B, Kp - Dp}), 0, t, drest);
    }
    axpby(ctx_, 0.0f, dh0, 1.0f, dh, dh0);
  }

  void backward(Fwd& f, Tensor& dpred, Tensor& dstats) {
    const int64_t B = f.B, T = T_, A = a_.A, Sh = g_.Sh, S = g_.S, H = gen_.H, L = gen_.L,
                  Dp = gen_.Dp, Kp = gen_.Kp;
    Tensor drest = ctx_.zeros({T, B, Kp - Dp}), dh0 = ctx_.zeros({L, B, H});
    if (f.teacher_forced)
      generator_teacher_forced_backward(f, dpred, drest, dh0);
    else
      generator_free_running_backward(f, dpred, drest, dh0);
    Tensor daud = ctx_.zeros({T, B, A}), dhigh, dzrep = ctx_.zeros({T, B, S}), dpad;
    std::vector<Tensor*> drs{&daud};
    if (a_.has_high) {
      dhigh = ctx_.zeros(f.high.shape());
      drs.push_back(&dhigh);
    }
    drs.push_back(&dzrep);
    if (!f.pad.empty()) {
      dpad = ctx_.zeros(f.pad.shape());
      drs.push_back(&dpad);
    }
    concat_backward(ctx_, drest, 2, drs);
    Tensor dz = ctx_.zeros({1, B * S});
    mean_time_forward(ctx_, dzrep.reshaped({1, T, B * S}), dz);
    scale(ctx_, dz, float(T), 0.0f, dz);
    dz = dz.reshaped({B, S});
    // Cell-state encoder.
    Tensor de = ctx_.zeros({B, H}), del = ctx_.zeros({B, H});
    for (int64_t l = 0; l < L; ++l) {
      Tensor dhl = ctx_.zeros({1, B, H}), dhp = ctx_.zeros({B, H});
      slice(ctx_, dh0, 0, l, 1, dhl);
      activation_backward(ctx_, f.cell.layer_pre[size_t(l)], dhl.reshaped({B, H}), dhp,
                          Activation::tanh);
      linear_backward(ctx_, dhp, f.cell.e, gen_.cell_out[size_t(l)], &del,
                      &gc_.cell_out[size_t(l)].w_t, &gc_.cell_out[size_t(l)].b);
      add(ctx_, de, del, de);
    }
    Tensor dep = ctx_.zeros({B, H}), dcat = ctx_.zeros({B, Dp + S});
    activation_backward(ctx_, f.cell.pre, de, dep, Activation::elu);
    linear_backward(ctx_, dep, f.cell.cat, gen_.cell_in, &dcat, &gc_.cell_in.w_t, &gc_.cell_in.b);
    Tensor dseed = ctx_.zeros({B, Dp}), dzc = ctx_.zeros({B, S});
    concat_backward(ctx_, dcat, 1, {&dseed, &dzc});
    add(ctx_, dz, dzc, dz);
    // Reparameterisation: d mu = dz, d logvar = ½ dz (z − mu).
    Tensor mu = ctx_.zeros({B, S}), zm = ctx_.zeros({B, S}), dlv = ctx_.zeros({B, S}),
           dst = ctx_.zeros({B, 2 * S});
    slice(ctx_, f.stats, 1, 0, S, mu);
    axpby(ctx_, 1.0f, f.z, -1.0f, mu, zm);
    mul(ctx_, dz, zm, dlv);
    scale(ctx_, dlv, 0.5f, 0.0f, dlv);
    concat(ctx_, {dz, dlv}, 1, dst);
    add(ctx_, dstats, dst, dstats);
    // Gesture encoder.
    const int64_t Ts = f.style.dim(2);
    Tensor dpooled = ctx_.zeros({B, S});
    const model::GestureEncoderActivations& ge = f.gesture;
    linear_backward(ctx_, dstats, ge.pooled, g_.head, &dpooled, &gg_.head.w_t, &gg_.head.b);
    Tensor dh = ctx_.zeros({B, Ts, S});
    mean_time_backward(ctx_, dpooled, dh);
    for (size_t ii = g_.attn.size(); ii-- > 0;) {
      Tensor dres = ctx_.zeros({B, Ts, S}), dhin = ctx_.zeros({B, Ts, S});
      layernorm_backward(ctx_, dh, ge.res[ii], g_.attn_g[ii], ge.mean[ii], ge.rstd[ii], &dres,
                         &gg_.ag[ii], &gg_.ab[ii]);
      attention_block_backward(ctx_, ge.hin[ii], g_.attn[ii], g_.heads, Tensor(), false, dres,
                               &dhin, gg_.attn[ii]);
      add(ctx_, dres, dhin, dhin);
      dh = dhin;
    }
    Tensor dn1c = ctx_.zeros({B, Sh, Ts}), dn1 = ctx_.zeros({B, Ts, Sh});
    conv_norm_backward(dh, ge.n1c, g_.c2w, g_.n2g, ge.b2, &dn1c, gg_.c2w, gg_.c2b, gg_.n2g,
                       gg_.n2b);
    transpose(ctx_, dn1c, dn1);
    conv_norm_backward(dn1, f.style, g_.c1w, g_.n1g, ge.b1, nullptr, gg_.c1w, gg_.c1b, gg_.n1g,
                       gg_.n1b);
    // Audio encoder.
    const int64_t C = a_.C, Tf = f.feats.dim(2);
    Tensor dbta = ctx_.zeros({B, T, A}), da3 = ctx_.zeros({B, A, T}), da3p = ctx_.zeros({B, A, T});
    transpose_blocks(ctx_, daud, T, B, A, dbta);
    transpose(ctx_, dbta, da3);
    activation_backward(ctx_, f.audio.pre3, da3, da3p, Activation::elu);
    Conv1dArgs k1;
    Tensor da2 = ctx_.zeros({B, C, T}), da2p = ctx_.zeros({B, C, T}), da1 = ctx_.zeros({B, C, Tf}),
           da1p = ctx_.zeros({B, C, Tf});
    conv1d_backward(ctx_, da3p, f.audio.post2, a_.lw, &da2, &ga_.lw, &ga_.lb, k1);
    activation_backward(ctx_, f.audio.pre2, da2, da2p, Activation::elu);
    conv1d_backward(ctx_, da2p, f.audio.post1, a_.c2w, &da1, &ga_.c2w, &ga_.c2b, k1);
    activation_backward(ctx_, f.audio.pre1, da1, da1p, Activation::elu);
    conv1d_backward(ctx_, da1p, f.feats, a_.c1w, nullptr, &ga_.c1w, &ga_.c1b, k1);
    if (a_.has_high) {
      Tensor dhp = ctx_.zeros(f.high_p.shape());
      activation_backward(ctx_, f.high_p, dhigh.reshaped(f.high_p.shape()), dhp, Activation::elu);
      linear_backward(ctx_, dhp, f.wavlm.reshaped({T * B, a_.high.in}), a_.high, nullptr,
                      &ga_.high.w_t, &ga_.high.b);
    }
  }

  // One forward + backward (gradients accumulated into the ParamSet's) of the global batch's
  // windows from `first` on (assemble).
  void forward_backward(const std::vector<Window>& ws, int64_t first = 0) {
    Fwd f;
    assemble(f, ws, true, first);
    f.teacher_forced = o_.gen.teacher_forced_at(iteration_);
    forward(f);
    Tensor dpred = ctx_.zeros(f.pred.shape()), dstats = ctx_.zeros(f.stats.shape());
    losses(f, &dpred, &dstats);
    backward(f, dpred, dstats);
    last_loss_ = f.loss;
  }

  Terms probe(bool with_grads) override {
    std::vector<Window> ws(
        train_windows_.begin(),
        train_windows_.begin() + std::min(train_windows_.size(), size_t(o_.batch)));
    if (with_grads) {
      tr_.params().zero_grads(ctx_);
      forward_backward(ws);
      ctx_.run();
      return terms(ctx_.read(last_loss_));
    }
    Fwd f;
    assemble(f, ws, true);
    f.teacher_forced = o_.gen.teacher_forced_at(iteration_);
    forward(f);
    losses(f, nullptr, nullptr);
    return terms(ctx_.read(f.loss));
  }
  Trainable& trainable() override { return tr_; }

  Rollout probe_rollout() override {
    Fwd f;
    assemble(f, {train_windows_.front()}, false);
    forward(f);
    Rollout r{ctx_.read(f.feats), ctx_.read(f.style), ctx_.read(f.seed),
              ctx_.read(f.a3),    ctx_.read(f.z),     ctx_.read(f.pred)};
    for (size_t i = 0; i < r.pred.size(); ++i) {
      const size_t d = i % out_std_.size();
      r.pred[i] = r.pred[i] * out_std_[d] + out_mean_[d];
    }
    return r;
  }

  Terms step() override {
    // This rank's part of the global batch (train/data_parallel.hpp).
    const std::vector<Window> global = sampler_.next(dp_.global_batch(o_.batch));
    const std::vector<Window> ws = dp_.part_of(global);
    tr_.params().zero_grads(ctx_);
    forward_backward(ws, int64_t(dp_.part(global.size()).first));
    std::vector<float> loss;  // several ranks: the mean of theirs
    if (!dp_.single()) {
      loss = dp_.average_gradients(ctx_, tr_.params(), {&last_loss_})[0];
      for (float& v : loss) v /= float(dp_.size());
    }
    Tensor clip = adam_.step(ctx_, tr_.params());
    tr_.refresh(ctx_);
    ++iteration_;
    // The step and the read-back in one submission.
    std::vector<const Tensor*> reads;
    if (dp_.single()) reads.push_back(&last_loss_);
    if (!clip.empty()) reads.push_back(&clip);
    std::vector<std::vector<float>> r = ctx_.read(reads);
    if (!dp_.single()) r.insert(r.begin(), loss);
    Terms t = terms(r[0]);
    if (!clip.empty()) t.push_back({"grad_norm", std::sqrt(double(r[1][1]))});
    return t;
  }

  // With several ranks, each takes its part of the windows and the sums are added up.
  Terms validate() override {
    if (val_windows_.empty()) return {};
    std::vector<double> sum(kTerms + 1, 0.0);  // the terms' sums | windows
    const std::vector<Window> mine = dp_.part_of(val_windows_);
    for (size_t i = 0; i < mine.size(); i += size_t(o_.batch)) {
      std::vector<Window> ws(mine.begin() + i,
                             mine.begin() + std::min(mine.size(), i + size_t(o_.batch)));
      Fwd f;
      assemble(f, ws,
               false);  // z = mu; free-running whatever the training mode, as generation runs
      forward(f);
      losses(f, nullptr, nullptr);
      const std::vector<float> l = ctx_.read(f.loss);
      for (int k = 0; k < kTerms; ++k) sum[size_t(k)] += double(l[size_t(k)]) * double(ws.size());
      sum[kTerms] += double(ws.size());
    }
    dp_.sum(sum, "the validation losses");
    std::vector<float> mean(kTerms);
    for (int k = 0; k < kTerms; ++k) mean[size_t(k)] = float(sum[size_t(k)] / sum[kTerms]);
    return terms(mean);
  }

  Checkpoint save_state() override {
    Checkpoint c;
    tr_.to_host(ctx_, c.tensors);
    for (auto& [k, v] : adam_.state(ctx_, tr_.params()))
      c.tensors["adam." + k] = {{int64_t(v.size())}, v};
    c.state = {{"stage", "gen"},
               {"iteration", iteration_},
               {"epoch", sampler_.epoch()},
               {"cursor", sampler_.cursor()},
               {"seed", o_.seed}};
    return c;
  }

  void load_state(const Checkpoint& c) override {
    check(c.state.value("stage", "") == "gen",
          "train gen: the checkpoint is not a stage-2 (gen) checkpoint");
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
    cp(a_.c1w, a.c1w), cp(a_.c1b, a.c1b), cp(a_.c2w, a.c2w), cp(a_.c2b, a.c2b), cp(a_.lw, a.lw),
        cp(a_.lb, a.lb);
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
    iteration_ = state_position(c, "iteration", "train gen");
    sampler_.seek(state_position(c, "epoch", "train gen"),
                  state_position(c, "cursor", "train gen"));
  }

  void write_back(model::CasgModel& m) override {
    tr_.to_model(ctx_, m.params);
    // Default style: mean mu over the training windows, at most kStyleWindows of them spread
    // evenly (a whole forward per window: all of a large dataset's would take longer than
    // training it briefly, and the mean of thousands moves no further).
    const int64_t S = g_.S;
    const std::vector<Window> windows = spread_windows(train_windows_, kStyleWindows);
    std::vector<double> acc(static_cast<size_t>(S), 0.0);
    int64_t n = 0;
    for (size_t i = 0; i < windows.size(); i += size_t(o_.batch)) {
      std::vector<Window> ws(
          windows.begin() + int64_t(i),
          windows.begin() + int64_t(std::min(windows.size(), i + size_t(o_.batch))));
      Fwd f;
      assemble(f, ws, false);
      f.teacher_forced =
          true;  // the style depends on the gesture encoder only: the cheaper rollout
      forward(f);
      const std::vector<float> st = ctx_.read(f.stats);
      for (size_t b = 0; b < ws.size(); ++b)
        for (int64_t s = 0; s < S; ++s) acc[size_t(s)] += st[b * size_t(2 * S) + size_t(s)];
      n += int64_t(ws.size());
    }
    std::vector<float> style(static_cast<size_t>(S));
    for (int64_t s = 0; s < S; ++s)
      style[size_t(s)] = float(acc[size_t(s)] / double(std::max<int64_t>(n, 1)));
    m.params["style.default"].data = style;
  }

 private:
  static constexpr int64_t kStyleWindows = 4096;
  Context& ctx_;
  model::CasgModel& m_;
  const Cache& cache_;
  TrainOptions o_;
  int64_t T_ = 64, Ts_ = 128;  // window and style-clip frames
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
  // The logged loss terms, in f.loss order (terms() adds their sum as "loss").
  enum Term {
    kRootVel,
    kRootVrt,
    kLpos,
    kLrot,
    kLvel,
    kLvrt,
    kLdvl,
    kLdvt,
    kRootPos,
    kRootRot,
    kCpos,
    kCrot,
    kCvel,
    kCvrt,
    kCdvl,
    kCdvt,
    kAccel,
    kKl,
    kTerms
  };
  static constexpr const char* kTermNames[kTerms] = {
      "root_vel", "root_vrt", "lpos", "lrot", "lvel", "lvrt", "ldvl", "ldvt",  "root_pos",
      "root_rot", "cpos",     "crot", "cvel", "cvrt", "cdvl", "cdvt", "accel", "kl"};
  // The prediction layout; the encoder-layout pose (the fed-back input) is its part from the
  // root velocity on.
  motion::FeatureLayout lay_;
  // Per-feature weights of each term weighed above 0: frame, difference and acceleration terms
  // over the prediction, the character-space ones over forward kinematics' rows.
  std::vector<std::pair<Term, Tensor>> frame_terms_, diff_terms_, accel_terms_, fk_terms_,
      fk_diff_terms_;
  ForwardKinematics fk_;
  Tensor fb_scale_, fb_shift_, out_std_t_, out_mean_t_, last_loss_;
  float dt_ = 1.0f / 30.0f;
};

}  // namespace

std::unique_ptr<Trainer> make_gen_trainer(Context& ctx, model::CasgModel& m, const Cache& cache,
                                          const TrainOptions& o) {
  return std::make_unique<GenTrainer>(ctx, m, cache, o);
}

}  // namespace casg::train
