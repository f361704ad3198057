// The generator's fused feedback (kernels/ar_feedback.hpp): ar_assemble and ar_blend on both
// backends against the layouts written out by hand. ar_step, which integrates the root, is held
// to motion::integrate_root in tests/model/casg_modules_test.cpp (CasgArFeedback), and the
// crossfade's weights there too (CasgPipeline.SemCrossfade*).
#include "kernels/ar_feedback.hpp"

#include <algorithm>
#include <string>

#include "tests/kernels/harness.hpp"

namespace casg {
namespace {

constexpr float kUntouched = -7.77e7f;

struct Sizes {
  int64_t B, Dp, Dpred, A, S, H, Ta, T, audio_base;
};
// One item of small sizes, and a batch at the model's pose width with ragged sizes everywhere.
const Sizes kSizes[] = {{1, 7, 15, 1, 1, 4, 3, 4, 0}, {3, 36, 45, 5, 3, 7, 6, 9, 2}};

ArDims dims_of(const Sizes& s) {
  ArDims d;
  d.B = s.B, d.Dp = s.Dp, d.Dpred = s.Dpred, d.A = s.A, d.S = s.S, d.H = s.H, d.Ta = s.Ta;
  d.T = s.T, d.audio_base = s.audio_base;
  d.Kp = (s.Dp + s.A + s.S + 3) / 4 * 4 + 4;  // a pad of zeros past x
  return d;
}

// The host side of every buffer, with `len` frames per item.
struct Host {
  std::vector<float> consts, audio, z, motion, poses, x_in, gru_in;
  Host(const ArDims& d, const std::vector<float>& len, uint32_t seed) {
    consts = test::random_vector(size_t(2 * d.Dp + 2 * d.Dpred), seed, 0.5f, 1.5f);
    consts.insert(consts.end(), len.begin(), len.end());
    audio = test::random_vector(size_t(d.B * d.A * d.Ta), seed + 1);
    z = test::random_vector(size_t(d.B * d.S), seed + 2);
    motion = test::random_vector(size_t(d.T * d.B * d.Dm()), seed + 3);
    poses = test::random_vector(size_t(d.T * d.B * d.Dp), seed + 4);
    x_in.assign(size_t(d.B * d.Kp), kUntouched);
    gru_in.assign(size_t(d.B * (d.H + d.Kp)), kUntouched);
  }
  ArBuffers on(Context& ctx, const ArDims& d) const {
    return {ctx.from({int64_t(consts.size())}, consts),
            ctx.from({d.B, d.A, d.Ta}, audio),
            ctx.from({d.B, d.S}, z),
            ctx.from({d.T, d.B, d.Dm()}, motion),
            ctx.from({d.T, d.B, d.Dp}, poses),
            ctx.from({d.B, d.Kp}, x_in),
            ctx.from({d.B, d.H + d.Kp}, gru_in)};
  }
};

// x = [pose | audio(frame t) | z | 0 pad], in x_in and in gru_in's columns H .. H + Kp; the
// columns 0 .. H of gru_in (the Linear's) keep what they held.
void expect_input(const ArDims& d, const Host& h, const std::vector<float>& pose, int64_t t,
                  const std::vector<float>& x_in, const std::vector<float>& gru_in,
                  const std::string& what) {
  const int64_t frame = std::min(t - d.audio_base, d.Ta - 1);
  for (int64_t b = 0; b < d.B; ++b)
    for (int64_t i = 0; i < d.Kp; ++i) {
      float want = 0.0f;
      if (i < d.Dp)
        want = pose[size_t(b * d.Dp + i)];
      else if (i < d.Dp + d.A)
        want = h.audio[size_t((b * d.A + i - d.Dp) * d.Ta + frame)];
      else if (i < d.Dp + d.A + d.S)
        want = h.z[size_t(b * d.S + i - d.Dp - d.A)];
      ASSERT_EQ(x_in[size_t(b * d.Kp + i)], want) << what << " item " << b << " column " << i;
      ASSERT_EQ(gru_in[size_t(b * (d.H + d.Kp) + d.H + i)], want) << what << " gru_in " << i;
    }
  for (int64_t b = 0; b < d.B; ++b)
    for (int64_t i = 0; i < d.H; ++i)
      ASSERT_EQ(gru_in[size_t(b * (d.H + d.Kp) + i)], kUntouched) << what << " Linear column";
}

TEST(ArFeedback, AssembleFromTheSeedOrThePreviousPose) {
  uint32_t seed = 1;
  for (const Sizes& s : kSizes) {
    const ArDims d = dims_of(s);
    const Host h(d, std::vector<float>(size_t(d.B), float(d.T)), seed += 10);
    const auto seed_pose = test::random_vector(size_t(d.B * d.Dp), seed + 5);
    for (Context ctx : {Context::cpu(), Context::vulkan()}) {
      const std::string what =
          std::to_string(d.B) + "x" + std::to_string(d.Dp) + (ctx.is_cpu() ? " cpu" : " vulkan");
      for (int64_t t : {d.audio_base, d.T - 1}) {
        ArBuffers b = h.on(ctx, d);
        const Tensor st = ctx.from({d.B, d.Dp}, seed_pose);
        ar_assemble(ctx, d, b, &st, t);
        expect_input(d, h, seed_pose, t, ctx.read(b.x_in), ctx.read(b.gru_in),
                     what + " seeded t=" + std::to_string(t));
      }
      ArBuffers b = h.on(ctx, d);
      const int64_t t = d.T - 1;  // past the audio's last frame: it is held
      ar_assemble(ctx, d, b, nullptr, t);
      const std::vector<float> previous(h.poses.begin() + (t - 1) * d.B * d.Dp,
                                        h.poses.begin() + t * d.B * d.Dp);
      expect_input(d, h, previous, t, ctx.read(b.x_in), ctx.read(b.gru_in), what + " unseeded");
      EXPECT_EQ(ctx.read(b.motion), h.motion) << what;
      EXPECT_EQ(ctx.read(b.poses), h.poses) << what;
    }
  }
}

// motion[f, b, 9 + i] += alpha · crossfade(f − t0) · (decoded − pose) · in_std[i] for the joint
// columns i >= 6 of the items that cover the window; everything else stays.
TEST(ArFeedback, BlendMovesTheJointColumnsOfCoveredItems) {
  uint32_t seed = 100;
  for (const Sizes& s : kSizes) {
    const ArDims d = dims_of(s);
    std::vector<float> len(size_t(d.B), float(d.T));
    if (d.B > 1) len[1] = float(d.T - 2);  // too short for the window below
    const Host h(d, len, seed += 10);
    const int64_t t0 = 1, W = d.T - 1, hop = (W + 1) / 2;
    const float alpha = 0.6f;
    const auto decoded = test::random_vector(size_t(W * d.B * d.Dp), seed + 7);
    std::vector<float> want = h.motion;
    for (int64_t w = 0; w < W; ++w)
      for (int64_t b = 0; b < d.B; ++b)
        for (int64_t i = 6; i < d.Dp; ++i) {
          if (len[size_t(b)] < float(t0 + W)) continue;
          const int64_t f = t0 + w;
          const float pose = h.poses[size_t((f * d.B + b) * d.Dp + i)];
          want[size_t((f * d.B + b) * d.Dm() + 9 + i)] +=
              alpha * sem_crossfade(w, W, hop) *
              (decoded[size_t((w * d.B + b) * d.Dp + i)] - pose) * h.consts[size_t(d.Dp + i)];
        }
    for (Context ctx : {Context::cpu(), Context::vulkan()}) {
      const std::string what =
          std::to_string(d.B) + "x" + std::to_string(d.Dp) + (ctx.is_cpu() ? " cpu" : " vulkan");
      ArBuffers b = h.on(ctx, d);
      ar_blend(ctx, d, b, ctx.from({W, d.B, d.Dp}, decoded), t0, W, hop, alpha);
      const auto got = ctx.read(b.motion);
      test::expect_close(got, want, 1e-6, what);
      for (size_t i = 0; i < got.size(); ++i)  // the columns it must not touch, bit for bit
        if (want[i] == h.motion[i]) ASSERT_EQ(got[i], h.motion[i]) << what << " element " << i;
      EXPECT_EQ(ctx.read(b.poses), h.poses) << what;
    }
  }
}

TEST(ArFeedback, RejectsFramesAndWindowsOutOfRange) {
  const ArDims d = dims_of(kSizes[0]);
  const Host h(d, std::vector<float>(1, float(d.T)), 7);
  for (Context ctx : {Context::cpu(), Context::vulkan()}) {
    ArBuffers b = h.on(ctx, d);
    const Tensor decoded = ctx.zeros({2, d.B, d.Dp});
    EXPECT_THROW(ar_assemble(ctx, d, b, nullptr, 0), Error);  // frame 0 needs a seed
    EXPECT_THROW(ar_assemble(ctx, d, b, nullptr, d.T), Error);
    EXPECT_THROW(ar_blend(ctx, d, b, decoded, d.T - 1, 2, 1, 0.5f), Error);  // past the end
    EXPECT_THROW(ar_blend(ctx, d, b, decoded, 0, 2, 3, 0.5f), Error);        // hop > W
    EXPECT_THROW(ar_blend(ctx, d, b, ctx.zeros({3, d.B, d.Dp}), 0, 2, 1, 0.5f), Error);
    ArDims narrow = d;
    narrow.Kp = d.Dp;  // buffers of that width, with no room for the audio and z
    ArBuffers nb = Host(narrow, std::vector<float>(1, float(d.T)), 8).on(ctx, narrow);
    EXPECT_THROW(ar_assemble(ctx, narrow, nb, nullptr, 1), Error);
  }
}

}  // namespace
}  // namespace casg
