#include "train/gen_losses.hpp"

#include <map>
#include <string>

#include "core/error.hpp"
#include "kernels/concat.hpp"
#include "kernels/elementwise.hpp"
#include "kernels/mdn.hpp"
#include "train/losses.hpp"
#include "train/root_integration_backward.hpp"

namespace casg::train {
namespace {

constexpr const char* kTermNames[GenLosses::kTerms] = {
    "root_vel", "root_vrt", "lpos", "lrot", "lvel", "lvrt", "ldvl",  "ldvt", "root_pos", "root_rot",
    "cpos",     "crot",     "cvel", "cvrt", "cdvl", "cdvt", "accel", "kl",   "nll",      "token"};

}  // namespace

GenLosses::GenLosses(Context& ctx, const GenRecipe& r, const motion::FeatureLayout& lay,
                     const model::ModelStatistics& stats, float dt, const ForwardKinematics& fk,
                     int64_t mixtures)
    : ctx_(ctx), r_(r), lay_(lay), out_std_(stats.out_std), dt_(dt), fk_(fk), mixtures_(mixtures) {
  const int64_t Dq = int64_t(stats.out_std.size());
  out_std_t_ = ctx.from({Dq}, stats.out_std);
  out_mean_t_ = ctx.from({Dq}, stats.out_mean);
  make_weights();
}

GenBatchParts GenLosses::batch_parts() const {
  if (mixtures_ > 0) return {false, false};
  return {r_.weights.root_terms(), r_.weights.fk_terms()};
}

// Per-feature weights of a term over the prediction: λ over the term's groups scaled by Dq /
// (the groups' width), so a term is λ × the mean over its own features (as ZeroEGGS'
// torch.mean per term), and in raw units the output std (L1) or its square (MSE):
// |p·σ + μ − (t·σ + μ)| = σ |p − t|, so the normalised prediction's loss with these weights is
// exactly the loss of the denormalised one.
Tensor GenLosses::group_weights(const std::vector<std::string>& groups, float lambda,
                                bool squared) const {
  std::map<std::string, float> by;
  for (const std::string& g : groups) by[g] = 1.0f;
  std::vector<float> w = feature_weights(lay_, by, 0.0f);
  double width = 0;
  for (float v : w) width += v;
  check(width > 0, "train gen: a loss term over no features");
  for (size_t d = 0; d < w.size(); ++d) {
    const float unit = r_.raw_units ? (squared ? out_std_[d] * out_std_[d] : out_std_[d]) : 1.0f;
    w[d] *= lambda * float(double(w.size()) / width) * unit;
  }
  return ctx_.from({int64_t(w.size())}, w);
}

void GenLosses::make_weights() {
  const GenLossWeights& w = r_.weights;
  const bool sq = r_.distance == Distance::mse;
  // A term weighed 0 is not computed (its logged value stays 0).
  const auto weigh = [](TermWeights& to, Term term, float lambda, const auto& make) {
    if (lambda > 0) to.push_back({term, make(lambda)});
  };
  const auto over = [&](std::vector<std::string> groups, bool squared) {
    return [&, groups, squared](float lambda) { return group_weights(groups, lambda, squared); };
  };
  weigh(frame_terms_, kRootVel, w.root_vel, over({"root_velocity"}, sq));
  weigh(frame_terms_, kRootVrt, w.root_vrt, over({"root_angular_velocity"}, sq));
  weigh(frame_terms_, kLpos, w.lpos, over({"positions"}, sq));
  weigh(frame_terms_, kLrot, w.lrot, over({"rotations"}, sq));
  weigh(frame_terms_, kLvel, w.lvel, over({"velocities"}, sq));
  weigh(frame_terms_, kLvrt, w.lvrt, over({"angular_velocities"}, sq));
  // Differences over dt are velocities (per s in raw units), second differences over dt²
  // accelerations (per s²).
  const float per_s = r_.raw_units ? 1.0f / dt_ : 1.0f;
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

void GenLosses::distance(const Tensor& p, const Tensor& t, Tensor& loss, Tensor* g,
                         const LossOptions& lo) const {
  if (r_.distance == Distance::l1)
    l1_loss(ctx_, p, t, loss, g, lo);
  else
    mse_loss(ctx_, p, t, loss, g, lo);
}

void GenLosses::compute(const GenBatch& b, const Tensor& pred, const Tensor& stats,
                        int64_t iteration, Tensor& loss, Tensor* dpred, Tensor* dstats) const {
  kl_loss(ctx_, stats, loss, dstats, {r_.kl.at(iteration), nullptr, false, kKl});
  if (mixtures_ > 0) {
    const int64_t T = pred.dim(0), B = pred.dim(1), D = b.target.dim(2);
    Tensor nll = ctx_.zeros({1}), dhead = dpred ? dpred->reshaped({T * B, pred.dim(2)}) : Tensor();
    mdn_nll(ctx_, pred.reshaped({T * B, pred.dim(2)}), b.target.reshaped({T * B, D}), mixtures_,
            MdnLimits{}, 1.0f, nll, dpred ? &dhead : nullptr);
    slice_backward(ctx_, nll, 0, kNll, loss);
    return;
  }
  for (const auto& [term, w] : frame_terms_)
    distance(pred, b.target, loss, dpred, {1.0f, &w, true, term});
  for (const auto& [term, w] : diff_terms_)
    velocity_l1_loss(ctx_, pred, b.target, true, loss, dpred, {1.0f, &w, true, term});
  for (const auto& [term, w] : accel_terms_)
    accel_l1_loss(ctx_, pred, b.target, true, loss, dpred, {1.0f, &w, true, term});
  const GenBatchParts parts = batch_parts();
  if (parts.root || parts.fk) raw_losses(b, pred, loss, dpred);
}

// The terms on the denormalised prediction raw = pred σ + μ (the root and forward kinematics);
// their gradients w.r.t. raw gather in one tensor, σ times which is dpred's share.
void GenLosses::raw_losses(const GenBatch& b, const Tensor& pred, Tensor& loss,
                           Tensor* dpred) const {
  Tensor raw = ctx_.zeros(pred.shape());
  mul(ctx_, pred, out_std_t_, raw);
  add(ctx_, raw, out_mean_t_, raw);
  Tensor draw = dpred ? ctx_.zeros(pred.shape()) : Tensor();
  const GenBatchParts parts = batch_parts();
  if (parts.root) root_losses(b, raw, loss, dpred ? &draw : nullptr);
  if (parts.fk) fk_losses(b, raw, loss, dpred ? &draw : nullptr);
  if (!dpred) return;
  mul(ctx_, draw, out_std_t_, draw);
  add(ctx_, *dpred, draw, *dpred);
}

// The root as generation makes it: the root velocities integrated from the window's first
// frame (train/root_integration_backward), against the recorded root relative to that frame
// (train/gen_batch).
void GenLosses::root_losses(const GenBatch& b, const Tensor& raw, Tensor& loss,
                            Tensor* draw) const {
  const int64_t T = raw.dim(0), B = raw.dim(1);
  const GenLossWeights& w = r_.weights;
  Tensor pos = ctx_.zeros({T, B, 3}), rot6 = ctx_.zeros({T, B, 6});
  root_integrate(ctx_, raw, lay_.root_velocity, lay_.root_angular_velocity, dt_, pos, rot6);
  Tensor dpos, drot6;
  if (draw) dpos = ctx_.zeros(pos.shape()), drot6 = ctx_.zeros(rot6.shape());
  distance(pos, b.root_pos, loss, draw ? &dpos : nullptr, {w.root_pos, nullptr, false, kRootPos});
  distance(rot6, b.root_rot, loss, draw ? &drot6 : nullptr, {w.root_rot, nullptr, false, kRootRot});
  if (draw)
    root_integrate_backward(ctx_, raw, lay_.root_velocity, lay_.root_angular_velocity, dt_, rot6,
                            &dpos, &drot6, *draw);
}

// Character-space joints (train/forward_kinematics) against the recording's (train/gen_batch).
void GenLosses::fk_losses(const GenBatch& b, const Tensor& raw, Tensor& loss, Tensor* draw) const {
  const int64_t T = raw.dim(0), B = raw.dim(1), J = lay_.joints;
  Tensor fk = ctx_.zeros({T * B, J, kFkWidth});
  forward_kinematics(ctx_, fk_, raw, fk);
  Tensor dfk = draw ? ctx_.zeros(fk.shape()) : Tensor();
  Tensor* g = draw ? &dfk : nullptr;
  for (const auto& [term, w] : fk_terms_)
    distance(fk, b.target_fk, loss, g, {1.0f, &w, true, term});
  const Tensor fk_tm = fk.reshaped({T, B * J, kFkWidth}),
               target_tm = b.target_fk.reshaped({T, B * J, kFkWidth});
  Tensor dfk_tm = draw ? dfk.reshaped(fk_tm.shape()) : Tensor();
  for (const auto& [term, w] : fk_diff_terms_)
    velocity_l1_loss(ctx_, fk_tm, target_tm, true, loss, draw ? &dfk_tm : nullptr,
                     {1.0f, &w, true, term});
  if (draw) forward_kinematics_backward(ctx_, fk_, raw, fk, dfk, *draw);
}

Terms GenLosses::terms(const std::vector<float>& l) const {
  Terms t{{"loss", 0.0}};
  for (int k = 0; k < kTerms; ++k) {
    t[0].second += double(l[size_t(k)]);
    t.push_back({kTermNames[k], double(l[size_t(k)])});
  }
  return t;
}

}  // namespace casg::train
