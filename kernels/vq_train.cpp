#include "kernels/vq_train.hpp"

#include <algorithm>
#include <cmath>

#include "core/error.hpp"
#include "core/narrow.hpp"
#include "kernels/reduce.hpp"
#include "runtime/kernel.hpp"

namespace casg {
namespace {

enum Mode : uint32_t {
  kStats = 0,
  kGrad = 1,
  kSt = 2,
  kEmaN = 3,
  kEmaE = 4,
  kRefresh = 5,
  kReseed = 6
};
constexpr int64_t kRowChunk = 16384;

struct VqTrainPush {
  uint32_t N, K, D, mode, row0, rows, accumulate, ndead;
  float coef, decay, eps;
};

// The 13 bindings of vq_train.comp; unset entries bind the dummy (read-only).
struct Binds {
  const Tensor *z = nullptr, *idx = nullptr, *dzq = nullptr;
  Tensor *codes = nullptr, *codes_t = nullptr, *norms = nullptr, *counts = nullptr, *sums = nullptr,
         *cs = nullptr, *ea = nullptr, *out = nullptr, *term = nullptr;
  const Tensor* aux = nullptr;
};

// One pass's push constants: the sizes every pass reads and its mode; the caller adds the
// operands its mode reads.
VqTrainPush pass_push(int64_t N, int64_t K, int64_t D, Mode mode) {
  return {.N = to_u32(N, "vq_train: N"),
          .K = to_u32(K, "vq_train: K"),
          .D = to_u32(D, "vq_train: D"),
          .mode = uint32_t(mode)};
}

void dispatch(Context& ctx, const VqTrainPush& push, const Binds& b, vk::Groups groups,
              bool codes_written = false) {
  const vk::Buffer& dummy = ctx.dummy();
  auto rd = [&](const Tensor* t) { return t ? vk::in(t->buffer()) : vk::unused(dummy); };
  auto rw = [&](const Tensor* t) { return t ? vk::inout(t->buffer()) : vk::unused(dummy); };
  // A binding other modes write, read by this one.
  auto mr = [&](const Tensor* t) { return t ? vk::mode_read(t->buffer()) : vk::unused(dummy); };
  const Mode m = static_cast<Mode>(push.mode);
  ctx.sequence().dispatch(ctx.device().kernel("vq_train"),
                          {rd(b.z), rd(b.idx), rd(b.dzq), codes_written ? rw(b.codes) : mr(b.codes),
                           rw(b.codes_t), rw(b.norms), m == kStats ? rw(b.counts) : mr(b.counts),
                           m == kStats ? rw(b.sums) : mr(b.sums), rw(b.cs), rw(b.ea), rw(b.out),
                           b.term ? vk::out(b.term->buffer()) : vk::unused(dummy), rd(b.aux)},
                          push, groups, {double(push.N) * push.D, 4.0 * push.N * push.D});
}

vk::Groups lanes(int64_t n) {
  const int64_t groups = std::max<int64_t>(1, (n + 63) / 64);
  const uint32_t gx = to_u32(std::min<int64_t>(groups, 65535), "vq_train: workgroups");
  return {gx, to_u32((groups + gx - 1) / gx, "vq_train: workgroup rows"), 1};
}

void refresh_cpu(VqCodebook& cb) {
  for (int64_t k = 0; k < cb.K; ++k) {
    float s = 0;
    for (int64_t d = 0; d < cb.D; ++d) {
      const float c = cb.codes.data()[k * cb.D + d];
      cb.codes_t.data()[d * cb.K + k] = c;
      s += c * c;
    }
    cb.norms.data()[k] = s;
  }
}

}  // namespace

VqTrainState vq_train_state(Context& ctx, const VqCodebook& cb, const VqTrainConfig& cfg) {
  VqTrainState s;
  s.counts = ctx.zeros({cb.K});
  s.sums = ctx.zeros({cb.K, cb.D});
  if (cfg.ema) {
    s.cluster_size = ctx.from({cb.K}, std::vector<float>(size_t(cb.K), 1.0f));
    s.embed_avg = ctx.from({cb.K, cb.D}, ctx.read(cb.codes));
  }
  s.unused_steps.assign(size_t(cb.K), 0);
  s.rng.seed(cfg.seed);
  return s;
}

void vq_refresh_codebook(Context& ctx, VqCodebook& cb) {
  if (ctx.is_cpu()) return refresh_cpu(cb);
  const VqTrainPush push = pass_push(0, cb.K, cb.D, kRefresh);
  Binds b;
  b.codes = &cb.codes;
  b.codes_t = &cb.codes_t;
  b.norms = &cb.norms;
  dispatch(ctx, push, b, lanes(cb.K));
}

void vq_backward(Context& ctx, const VqTrainConfig& cfg, const Tensor& z_e, VqCodebook& cb,
                 const Tensor& indices, const Tensor& dzq, Tensor& dz_e, Tensor* dcodes,
                 Tensor* losses, VqTrainState& st) {
  const int64_t K = cb.K, D = cb.D;
  check(z_e.rank() >= 1 && z_e.dim(-1) == D, "vq_backward: z_e has shape " +
                                                 shape_str(z_e.shape()) + ", expected [..., " +
                                                 std::to_string(D) + "]");
  const int64_t N = z_e.numel() / D;
  check(indices.numel() == N, "vq_backward: indices has " + std::to_string(indices.numel()) +
                                  " entries for " + std::to_string(N) + " rows");
  expect_shape("vq_backward", "dzq", dzq, z_e.shape());
  expect_shape("vq_backward", "dz_e", dz_e, z_e.shape());
  if (dcodes) expect_shape("vq_backward", "dcodes", *dcodes, {K, D});
  if (losses) check(losses->numel() >= 2, "vq_backward: losses needs 2 entries");
  check(!(cfg.ema && dcodes),
        "vq_backward: an EMA codebook takes no gradient (dcodes must be null)");
  check(!cfg.ema || (!st.cluster_size.empty() && !st.embed_avg.empty()),
        "vq_backward: EMA state missing (vq_train_state with cfg.ema)");
  if (N == 0) return;
  const float nd = float(N) * float(D);
  const float commit = cfg.beta * 2.0f / nd, cb_coef = cfg.codebook_weight * 2.0f / nd;
  Tensor term = ctx.zeros({N, D});
  if (ctx.is_cpu()) {
    const float* z = z_e.data();
    const float* idx = indices.data();
    const float* c = cb.codes.data();
    float* cnt = st.counts.data();
    float* sum = st.sums.data();
    std::fill(cnt, cnt + K, 0.0f);
    std::fill(sum, sum + K * D, 0.0f);
    for (int64_t i = 0; i < N; ++i) {
      const int64_t k = static_cast<int64_t>(idx[i]);
      check(k >= 0 && k < K, "vq_backward: index out of range");
      cnt[k] += 1.0f;
      for (int64_t d = 0; d < D; ++d) {
        sum[k * D + d] += z[i * D + d];
        const float diff = z[i * D + d] - c[k * D + d];
        dz_e.data()[i * D + d] = dzq.data()[i * D + d] + commit * diff;
        term.data()[i * D + d] = diff * diff;
      }
    }
    if (dcodes)
      for (int64_t e = 0; e < K * D; ++e)
        dcodes->data()[e] += cb_coef * (cnt[e / D] * c[e] - sum[e]);
  } else {
    VqTrainPush push = pass_push(N, K, D, kSt);
    push.coef = commit;
    Binds b;
    b.z = &z_e;
    b.idx = &indices;
    b.dzq = &dzq;
    b.codes = &cb.codes;
    b.out = &dz_e;
    b.term = &term;
    dispatch(ctx, push, b, lanes(N * D));
    for (int64_t r0 = 0; r0 < N; r0 += kRowChunk) {
      VqTrainPush sp = pass_push(N, K, D, kStats);
      sp.row0 = to_u32(r0, "vq_train: r0");
      sp.rows = to_u32(std::min(kRowChunk, N - r0), "vq_train: row chunk");
      sp.accumulate = r0 > 0 ? 1u : 0u;
      Binds s;
      s.z = &z_e;
      s.idx = &indices;
      s.counts = &st.counts;
      s.sums = &st.sums;
      check(K <= 65535, "vq_backward: K must be <= 65535 on Vulkan");
      dispatch(ctx, sp, s,
               {to_u32((D + 63) / 64, "vq_train: D blocks"), to_u32(K, "vq_train: K"), 1});
    }
    if (dcodes) {
      VqTrainPush gp = pass_push(N, K, D, kGrad);
      gp.coef = cb_coef;
      Binds g;
      g.codes = &cb.codes;
      g.counts = &st.counts;
      g.sums = &st.sums;
      g.out = dcodes;
      dispatch(ctx, gp, g, lanes(K * D));
    }
  }
  if (losses) {
    reduce_sum(ctx, term, *losses, 0, cfg.codebook_weight / nd);
    reduce_sum(ctx, term, *losses, 1, cfg.beta / nd);
  }
  if (!cfg.ema) return;
  Tensor n = ctx.zeros({1});
  if (ctx.is_cpu()) {
    float* cs = st.cluster_size.data();
    for (int64_t k = 0; k < K; ++k)
      cs[k] = cfg.decay * cs[k] + (1.0f - cfg.decay) * st.counts.data()[k];
    reduce_sum(ctx, st.cluster_size, n);
    const float nn = n.data()[0];
    for (int64_t e = 0; e < K * D; ++e) {
      float& a = st.embed_avg.data()[e];
      a = cfg.decay * a + (1.0f - cfg.decay) * st.sums.data()[e];
      cb.codes.data()[e] = a / ((cs[e / D] + cfg.eps) / (nn + float(K) * cfg.eps) * nn);
    }
    refresh_cpu(cb);
    return;
  }
  VqTrainPush ep = pass_push(N, K, D, kEmaN);
  ep.decay = cfg.decay;
  ep.eps = cfg.eps;
  Binds b;
  b.counts = &st.counts;
  b.sums = &st.sums;
  b.cs = &st.cluster_size;
  b.ea = &st.embed_avg;
  b.codes = &cb.codes;
  b.aux = &n;
  dispatch(ctx, ep, b, lanes(K));
  reduce_sum(ctx, st.cluster_size, n);
  ep.mode = kEmaE;
  dispatch(ctx, ep, b, lanes(K * D), true);
  vq_refresh_codebook(ctx, cb);
}

std::vector<VqReseed> vq_pick_dead(const VqTrainConfig& cfg, VqTrainState& st,
                                   const std::vector<float>& counts, int64_t rows) {
  std::vector<VqReseed> picks;
  if (cfg.dead_after <= 0) return picks;
  std::uniform_int_distribution<int64_t> pick(0, std::max<int64_t>(rows - 1, 0));
  for (size_t k = 0; k < counts.size(); ++k) {
    st.unused_steps[k] = counts[k] > 0 ? 0 : st.unused_steps[k] + 1;
    if (st.unused_steps[k] >= cfg.dead_after && rows > 0) {
      picks.push_back({int64_t(k), pick(st.rng)});
      st.unused_steps[k] = 0;
    }
  }
  return picks;
}

void vq_reseed(Context& ctx, VqTrainState& st, VqCodebook& cb, const std::vector<VqReseed>& picks,
               const Tensor& z) {
  const int64_t ndead = int64_t(picks.size());
  if (ndead == 0) return;
  const int64_t K = cb.K, D = cb.D, N = z.numel() / D;
  const bool ema = !st.cluster_size.empty();
  if (ctx.is_cpu()) {
    for (const VqReseed& p : picks) {
      for (int64_t d = 0; d < D; ++d) {
        cb.codes.data()[p.code * D + d] = z.data()[p.row * D + d];
        if (ema) st.embed_avg.data()[p.code * D + d] = z.data()[p.row * D + d];
      }
      if (ema) st.cluster_size.data()[p.code] = 1.0f;
    }
    refresh_cpu(cb);
    return;
  }
  std::vector<float> pairs;
  for (const VqReseed& p : picks) pairs.insert(pairs.end(), {float(p.code), float(p.row)});
  Tensor aux = ctx.from({2 * ndead}, pairs);
  Tensor scratch_cs, scratch_ea;
  if (!ema) {  // the kernel writes them too; give it scratch
    scratch_cs = ctx.zeros({K});
    scratch_ea = ctx.zeros({K, D});
  }
  VqTrainPush push = pass_push(N, K, D, kReseed);
  push.ndead = to_u32(ndead, "vq_train: ndead");
  Binds b;
  b.z = &z;
  b.codes = &cb.codes;
  b.cs = ema ? &st.cluster_size : &scratch_cs;
  b.ea = ema ? &st.embed_avg : &scratch_ea;
  b.aux = &aux;
  dispatch(ctx, push, b, lanes(ndead * D), true);
  vq_refresh_codebook(ctx, cb);
}

int64_t vq_reseed_dead(Context& ctx, const VqTrainConfig& cfg, VqTrainState& st, VqCodebook& cb,
                       const Tensor& z_e) {
  if (cfg.dead_after <= 0) return 0;
  const std::vector<VqReseed> picks =
      vq_pick_dead(cfg, st, ctx.read(st.counts), z_e.numel() / cb.D);
  vq_reseed(ctx, st, cb, picks, z_e);
  return int64_t(picks.size());
}

VqUsage vq_usage(Context& ctx, const VqTrainState& st) {
  const std::vector<float> counts = ctx.read(st.counts);
  double total = 0;
  for (float c : counts) total += c;
  VqUsage u;
  double h = 0;
  for (float c : counts) {
    if (c <= 0) continue;
    ++u.used;
    const double p = c / total;
    h -= p * std::log(p);
  }
  u.perplexity = total > 0 ? std::exp(h) : 0.0;
  u.dead = int64_t(counts.size()) - u.used;
  return u;
}

}  // namespace casg
