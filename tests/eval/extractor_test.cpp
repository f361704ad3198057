// FGD's motion feature extractor (eval/extractor.hpp): the network's backward against finite
// differences, Vulkan against the CPU, training on the synthetic 4-joint cache, the directory
// round trip, embedding and its refusals, `casg eval train-extractor` through the binary, and
// the network against BEAT's own PyTorch module.
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <random>
#include <set>
#include <sstream>

#include "core/error.hpp"
#include "eval/extractor.hpp"
#include "eval/extractor_model.hpp"
#include "io/npy.hpp"
#include "io/safetensors_writer.hpp"
#include "io/weights.hpp"
#include "motion/bvh.hpp"
#include "tests/cli_run.hpp"
#include "tests/error_of.hpp"
#include "tests/leftovers.hpp"
#include "tests/train/synthetic_data.hpp"
#include "train/prepare.hpp"

namespace fs = std::filesystem;
using namespace casg;
using namespace casg::eval;
using casg::test::error_of;

namespace {

// 16-frame windows every 4 frames, tiny widths: D = 6 + 6 * 4 = 30 input features.
ExtractorConfig tiny_config() {
  ExtractorConfig c;
  c.window = 16;
  c.stride = 4;
  c.channels = 8;
  c.latent = 4;
  c.decoder_channels = 4;
  c.joints = 4;
  return c;
}

ExtractorTrainOptions tiny_options() {
  ExtractorTrainOptions o;
  o.config = tiny_config();
  o.config.channels = 16;
  o.config.latent = 8;
  o.config.decoder_channels = 8;
  o.batch = 10;
  o.lr = 3e-3f;
  o.seed = 3;
  o.val_every = 20;
  o.verbose = false;
  return o;
}

// The synthetic dataset (2 takes of 90 and 75 frames, 0.8 s validation each, mirrored), its
// cache, and an extractor trained on it once per process.
struct Fixture {
  fs::path dir;
  train::Cache cache;
  ExtractorTrainReport report;
  ~Fixture() {
    std::error_code ec;
    fs::remove_all(dir, ec);
  }
};

Fixture& fixture() {
  static std::unique_ptr<Fixture> f;
  if (f) return *f;
  f = std::make_unique<Fixture>();
  f->dir = fs::temp_directory_path() / ("casg_extractor_test_" + std::to_string(::getpid()));
  fs::remove_all(f->dir);
  train_fixture::write_synthetic_dataset(f->dir / "data");
  train::PrepareOptions o;
  o.data = f->dir / "data";
  o.out = f->dir / "cache";
  o.val_seconds = 0.8;
  o.verbose = false;
  train::prepare_cache(o, train_fixture::tiny_config());
  f->cache = train::load_cache(f->dir / "cache");
  ExtractorTrainOptions to = tiny_options();
  to.iterations = 200;
  f->report = train_extractor(f->dir / "cache", f->dir / "extractor", to);
  return *f;
}

std::vector<float> uniform(size_t n, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  std::vector<float> v(n);
  for (float& x : v) x = u(rng);
  return v;
}

// max |a - b| / max |b|: the error relative to the reference's scale.
double scaled_error(const std::vector<float>& a, const std::vector<float>& b) {
  double diff = 0, scale = 1e-12;
  for (size_t i = 0; i < b.size(); ++i) {
    diff = std::max(diff, double(std::abs(a[i] - b[i])));
    scale = std::max(scale, double(std::abs(b[i])));
  }
  return diff / scale;
}

motion::Motion synthetic_motion(int frames) {
  const fs::path p =
      fs::temp_directory_path() / ("casg_extractor_motion_" + std::to_string(::getpid()) + ".bvh");
  train_fixture::write_synthetic_bvh(p, frames, 0.3);
  motion::Motion m = motion::read_bvh(p);
  fs::remove(p);
  return m;
}

}  // namespace

// BEAT's sizes: 34 frames run through 32, 30, 14, 12 in the encoder; the decoder gives 34 back.
TEST(Extractor, LayerTableFollowsBeat) {
  ExtractorConfig c;
  c.joints = 75;
  c.channels = 300;
  c.latent = 300;
  c.decoder_channels = 37;
  const LayerTable t = extractor_layers(c);
  EXPECT_EQ(c.input_dims(), 6 + 6 * 75);
  EXPECT_EQ(t.enc_fc[0].in, 300 * 12);  // BEAT: flatten 3600
  EXPECT_EQ(t.enc_fc[0].out, 1200);
  EXPECT_EQ(t.enc_fc[1].out, 600);
  EXPECT_EQ(t.dec_fc[1].out, 37 * 34);  // BEAT: 1258
  EXPECT_EQ(t.dec_conv.back().out, c.input_dims());
  c.features = ExtractorFeatures::encoder;
  EXPECT_EQ(c.input_dims(), 6 + 15 * 75);
  // Shapes through the tiny network on the CPU.
  Context ctx = Context::cpu();
  const ExtractorConfig k = tiny_config();
  const ExtractorNet n = pack_extractor(ctx, k, init_extractor_params(k, 1));
  Trace tr;
  encode_forward(ctx, n, ctx.from({2, 30, 16}, uniform(2 * 30 * 16, 1)), tr);
  decode_forward(ctx, n, tr);
  EXPECT_EQ(tr.enc_conv.back().y.shape(), (Shape{2, 8, 3}));  // 16 -> 14 -> 12 -> 5 -> 3
  EXPECT_EQ(tr.z.shape(), (Shape{2, 4}));
  EXPECT_EQ(tr.recon.shape(), (Shape{2, 30, 16}));
  ExtractorConfig s = tiny_config();
  s.window = 11;
  EXPECT_NE(error_of([&] { s.validate(); }).find("at least 12 frames"), std::string::npos);
}

// The network is piecewise linear in each weight (LeakyReLU between linear maps), so for a
// linear function of its output a difference quotient is exact unless a LeakyReLU input crosses
// zero inside the step. An entry matches when the central or one of the one-sided quotients
// agrees (a kink on one side only); kinks on both sides are rare and isolated, while a wrong
// gradient breaks every entry of its tensor: each tensor must match on 2 of its 3 entries, and
// at most 2 entries in all may miss. (conv1d_backward and linear_backward themselves are
// checked in tests/kernels; this checks the network's chain.)
TEST(Extractor, BackwardMatchesFiniteDifferences) {
  Context ctx = Context::cpu();
  const ExtractorConfig c = tiny_config();
  ExtractorNet n = pack_extractor(ctx, c, init_extractor_params(c, 11));
  train::Trainable tr;
  ExtractorGrads g = register_extractor(ctx, n, tr);
  const int64_t B = 3, D = c.input_dims(), W = c.window;
  const Tensor x = ctx.from({B, D, W}, uniform(size_t(B * D * W), 2));
  const std::vector<float> r = uniform(size_t(B * D * W), 3);
  auto objective = [&] {
    Trace t;
    encode_forward(ctx, n, x, t);
    decode_forward(ctx, n, t);
    const std::vector<float> rec = ctx.read(t.recon);
    double s = 0;
    for (size_t i = 0; i < rec.size(); ++i) s += double(rec[i]) * r[i];
    return s;
  };
  tr.params().zero_grads(ctx);
  Trace t;
  encode_forward(ctx, n, x, t);
  decode_forward(ctx, n, t);
  autoencoder_backward(ctx, n, t, ctx.from({B, D, W}, r), g);
  const double base = objective();
  int checked = 0, missed = 0;
  for (train::Param& p : tr.params().params()) {
    const std::vector<float> grad = ctx.read(p.grad);
    float* w = p.param.data();
    int tensor_missed = 0;
    for (int k = 0; k < 3; ++k) {
      const int64_t i = (k * 7919 + 5) % p.param.numel();
      const float keep = w[i], h = 1e-3f;
      w[i] = keep + h;
      tr.refresh(ctx);
      const double up = objective();
      w[i] = keep - h;
      tr.refresh(ctx);
      const double down = objective();
      w[i] = keep;
      tr.refresh(ctx);
      const double an = grad[size_t(i)];
      const double err =
          std::min({std::abs(an - (up - down) / (2.0 * h)), std::abs(an - (up - base) / h),
                    std::abs(an - (base - down) / h)});
      ++checked;
      if (err > 0.05 * std::abs(an) + 3e-4) {
        ++missed;
        ++tensor_missed;
        std::printf("kink? %s[%lld]: analytic %g, differences %g %g %g\n", p.name.c_str(),
                    (long long)i, an, (up - down) / (2.0 * h), (up - base) / h, (base - down) / h);
      }
    }
    EXPECT_LE(tensor_missed, 1) << p.name;
  }
  EXPECT_EQ(checked, 3 * 28);  // 14 layers, weight and bias each
  EXPECT_LE(missed, 2);
}

// BEAT's loss: mean |recon - x| + w mean (Δrecon - Δx)²; d recon against central differences
// (exact for this piecewise quadratic away from recon = x).
TEST(Extractor, LossGradientMatchesFiniteDifferences) {
  Context ctx = Context::cpu();
  const Shape s{2, 3, 12};
  const size_t N = size_t(shape_numel(s));
  std::vector<float> rec = uniform(N, 4);
  const std::vector<float> xv = uniform(N, 5);
  const Tensor x = ctx.from(s, xv);
  auto loss = [&](const std::vector<float>& rv, Tensor* grad) {
    Tensor value = ctx.zeros({2});
    reconstruction_loss(ctx, ctx.from(s, rv), x, 0.7f, value, grad);
    const std::vector<float> v = ctx.read(value);
    return double(v[0]) + double(v[1]);
  };
  Tensor grad = ctx.zeros(s);
  const double base = loss(rec, &grad);
  // The value by hand.
  double l1 = 0, d2 = 0;
  for (size_t i = 0; i < N; ++i) l1 += std::abs(rec[i] - xv[i]);
  for (size_t i = 0; i < N; ++i)
    if (i % 12 != 11) {
      const double d = (rec[i + 1] - rec[i]) - (xv[i + 1] - xv[i]);
      d2 += d * d;
    }
  EXPECT_NEAR(base, l1 / double(N) + 0.7 * d2 / double(N / 12 * 11), 1e-5);
  const std::vector<float> an = ctx.read(grad);
  const float h = 1e-2f;
  int checked = 0;
  for (size_t i = 0; i < N; i += 5) {
    if (std::abs(rec[i] - xv[i]) < 2 * h) continue;
    const float keep = rec[i];
    rec[i] = keep + h;
    const double up = loss(rec, nullptr);
    rec[i] = keep - h;
    const double down = loss(rec, nullptr);
    rec[i] = keep;
    EXPECT_NEAR(an[i], (up - down) / (2.0 * h), 1e-4) << i;
    ++checked;
  }
  EXPECT_GT(checked, 8);
}

// One training probe (the first 10 windows) on both backends: losses and every gradient.
TEST(Extractor, VulkanMatchesCpu) {
  Fixture& f = fixture();
  const ExtractorTrainOptions o = tiny_options();
  const Extractor e = initial_extractor(f.cache, o);
  Context cpu = Context::cpu(), vk = Context::vulkan();
  ExtractorTrainer tc(cpu, f.cache, e, o), tv(vk, f.cache, e, o);
  const train::Terms lc = tc.probe(true), lv = tv.probe(true);
  ASSERT_EQ(lc.size(), 3u);
  for (size_t i = 0; i < lc.size(); ++i)
    EXPECT_NEAR(lv[i].second, lc[i].second, 1e-4 * lc[i].second) << lc[i].first;
  auto& pc = tc.trainable().params().params();
  auto& pv = tv.trainable().params().params();
  ASSERT_EQ(pc.size(), pv.size());
  for (size_t i = 0; i < pc.size(); ++i)
    EXPECT_LT(scaled_error(vk.read(pv[i].grad), cpu.read(pc[i].grad)), 1e-3) << pc[i].name;
  // Embedding: 7 windows (the few-row GEMV path of the Linears).
  Extractor loaded = load_extractor(f.dir / "extractor");
  const motion::Motion m = synthetic_motion(40);
  const Eigen::MatrixXd zc = embed_motion(loaded, m, 0, 40, cpu),
                        zv = embed_motion(loaded, m, 0, 40, vk);
  ASSERT_EQ(zc.rows(), 7);
  EXPECT_LT((zv - zc).cwiseAbs().maxCoeff(), 1e-4 * std::max(1.0, zc.cwiseAbs().maxCoeff()));
}

// 200 iterations on the synthetic cache: the loss over every training window falls by half, the
// validation loss falls, the log and the directory are whole, no temporary directory is left.
TEST(Extractor, TrainingLowersTheLoss) {
  Fixture& f = fixture();
  const ExtractorTrainReport& r = f.report;
  EXPECT_EQ(r.iterations, 200);
  Context ctx = Context::cpu();
  const ExtractorTrainOptions o = tiny_options();
  ExtractorTrainer fresh(ctx, f.cache, initial_extractor(f.cache, o), o);
  EXPECT_LT(r.train_loss, 0.5 * fresh.evaluate(fresh.train_windows()).front().second);
  EXPECT_TRUE(std::isfinite(r.train_loss) && std::isfinite(r.val_loss));
  EXPECT_GT(r.seconds, 0);
  const fs::path d = f.dir / "extractor";
  EXPECT_TRUE(fs::exists(d / "config.json") && fs::exists(d / "model.safetensors"));
  EXPECT_FALSE(casg::test::has_leftovers(f.dir / "extractor"));
  std::ifstream log(d / "train-extractor.jsonl");
  std::vector<double> val;
  int train_lines = 0;
  for (std::string line; std::getline(log, line);) {
    const nlohmann::json j = nlohmann::json::parse(line);
    EXPECT_EQ(j["stage"], "extractor");
    if (j["split"] == "val")
      val.push_back(j["loss"]);
    else
      ++train_lines;
  }
  EXPECT_EQ(train_lines, 200);
  ASSERT_EQ(val.size(), 11u);  // iterations 0, 20, .., 200
  EXPECT_LT(val.back(), 0.9 * val.front());
  EXPECT_DOUBLE_EQ(val.back(), r.val_loss);
  const nlohmann::json cfg = nlohmann::json::parse(std::ifstream(d / "config.json"));
  EXPECT_EQ(cfg["format"], "casg-extractor");
  EXPECT_EQ(cfg["features"], "root+rotations");
  EXPECT_EQ(cfg["joints"], (std::vector<std::string>{"Hips", "Spine2", "LeftArm", "RightArm"}));
  EXPECT_EQ(cfg["normalisation"]["std"].size(), 30u);
  EXPECT_EQ(cfg["training"]["iterations"], 200);
}

// Load -> save -> load gives bitwise the same features; windows start every stride frames
// from `first`, as BEAT's test takes them.
TEST(Extractor, SaveLoadEmbedRoundTrip) {
  Fixture& f = fixture();
  Context ctx = Context::cpu();
  const Extractor a = load_extractor(f.dir / "extractor");
  EXPECT_EQ(a.config.fps, 30.0);
  EXPECT_EQ(a.config.joints, 4);
  save_extractor(a, f.dir / "copy");
  const Extractor b = load_extractor(f.dir / "copy");
  const motion::Motion m = synthetic_motion(90);
  const Eigen::MatrixXd za = embed_motion(a, m, 0, 90, ctx), zb = embed_motion(b, m, 0, 90, ctx);
  ASSERT_EQ(za.rows(), (90 - 16) / 4 + 1);
  ASSERT_EQ(za.cols(), 8);
  EXPECT_EQ(za, zb);
  EXPECT_GT((za.row(0) - za.row(10)).norm(), 1e-6);  // different windows, different features
  // From frame 8 up to 60: the windows at 8, 12, .., 44 of the whole motion's.
  const Eigen::MatrixXd part = embed_motion(a, m, 8, 60, ctx);
  ASSERT_EQ(part.rows(), (60 - 8 - 16) / 4 + 1);
  EXPECT_LT((part - za.middleRows(2, part.rows())).cwiseAbs().maxCoeff(), 1e-5);
}

TEST(Extractor, RefusesOtherSkeletonsAndShortMotions) {
  Fixture& f = fixture();
  Context ctx = Context::cpu();
  const Extractor e = load_extractor(f.dir / "extractor");
  const std::string cfg = (f.dir / "extractor" / "config.json").string();
  auto refusal = [&](const motion::Motion& m, int first, int end) {
    return error_of([&] { embed_motion(e, m, first, end, ctx, "g.bvh"); });
  };
  motion::Motion m = synthetic_motion(40);
  m.skeleton.joints[2].name = "LeftShoulder";
  std::string msg = refusal(m, 0, 40);
  EXPECT_NE(msg.find("g.bvh: joint 2 is 'LeftShoulder'"), std::string::npos) << msg;
  EXPECT_NE(msg.find(cfg), std::string::npos) << msg;
  EXPECT_NE(msg.find("'LeftArm'"), std::string::npos) << msg;
  std::ostringstream two;
  two << "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition "
         "Zrotation Yrotation "
         "Xrotation\n JOINT Spine2\n {\n  OFFSET 0 10 0\n  CHANNELS 3 Zrotation Yrotation "
         "Xrotation\n  End Site\n"
         "  {\n   OFFSET 0 5 0\n  }\n }\n}\nMOTION\nFrames: 40\nFrame Time: 0.0333333333\n";
  for (int i = 0; i < 40; ++i) two << "0 90 0 0 0 0 0 0 0\n";
  msg = refusal(motion::parse_bvh(two.str(), "two.bvh"), 0, 40);
  EXPECT_NE(msg.find("g.bvh: the skeleton has 2 joints"), std::string::npos) << msg;
  EXPECT_NE(msg.find("trained on 4"), std::string::npos) << msg;
  msg = refusal(synthetic_motion(12), 0, 12);
  EXPECT_NE(msg.find("g.bvh: 12 frames, fewer than one window of 16"), std::string::npos) << msg;
  msg = refusal(synthetic_motion(40), 30, 40);
  EXPECT_NE(msg.find("fewer than one window"), std::string::npos) << msg;
  msg = refusal(synthetic_motion(40), 0, 41);
  EXPECT_NE(msg.find("outside the motion's 40"), std::string::npos) << msg;
  motion::Motion fast = synthetic_motion(40);
  fast.frame_time = 1.0 / 60;
  msg = refusal(fast, 0, 40);
  EXPECT_NE(msg.find("g.bvh: the motion is at 60"), std::string::npos) << msg;
}

TEST(Extractor, LoadErrorsNameTheFile) {
  Fixture& f = fixture();
  const fs::path d = f.dir / "broken";
  fs::remove_all(d);
  std::string msg = error_of([&] { load_extractor(d); });
  EXPECT_NE(msg.find(d.string() + ": not an extractor directory"), std::string::npos) << msg;
  fs::create_directories(d);
  fs::copy_file(f.dir / "extractor/config.json", d / "config.json");
  msg = error_of([&] { load_extractor(d); });
  EXPECT_NE(msg.find((d / "model.safetensors").string() + ": missing"), std::string::npos) << msg;
  // A weight file without the decoder's last layer: the missing tensors are named.
  const Extractor e = load_extractor(f.dir / "extractor");
  io::SafetensorsWriter w;
  for (const auto& [name, p] : e.params)
    if (name.rfind("decoder.conv2", 0) != 0) w.add(name, p.shape, p.data);
  w.write(d / "model.safetensors");
  msg = error_of([&] { load_extractor(d); });
  EXPECT_NE(msg.find("model.safetensors"), std::string::npos) << msg;
  EXPECT_NE(msg.find("decoder.conv2.weight"), std::string::npos) << msg;
  // A config that is not an extractor's.
  std::ofstream(d / "config.json") << R"({"format": "casg-model", "version": 1})";
  msg = error_of([&] { load_extractor(d); });
  EXPECT_NE(msg.find((d / "config.json").string() + ": not an extractor config"), std::string::npos)
      << msg;
  // A normalisation of the wrong width.
  nlohmann::json j = nlohmann::json::parse(std::ifstream(f.dir / "extractor/config.json"));
  j["normalisation"]["std"].erase(0);
  std::ofstream(d / "config.json") << j.dump();
  msg = error_of([&] { load_extractor(d); });
  EXPECT_NE(msg.find((d / "config.json").string() + ": the normalisation has 30 means and 29 stds"),
            std::string::npos)
      << msg;
}

TEST(ExtractorCli, TrainsThroughTheBinary) {
  Fixture& f = fixture();
  const std::string out = (f.dir / "cli").string(), cache = (f.dir / "cache").string();
  test::CliRun r = test::run_casg("eval train-extractor --cache " + cache + " --out " + out +
                                  " --iterations 3 --batch 4 --window 16 --stride 4 --channels 8 "
                                  "--latent 4 --decoder-channels 4 --quiet");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("3 iterations"), std::string::npos) << r.output;
  const Extractor e = load_extractor(out);
  EXPECT_EQ(e.config.window, 16);
  EXPECT_EQ(e.config.latent, 4);
  EXPECT_EQ(e.config.decoder_channels, 4);
  EXPECT_EQ(e.training["batch"], 4);
  // One line naming what is wrong.
  r = test::run_casg("eval train-extractor --cache " + (f.dir / "nowhere").string() + " --out " +
                     out + " --overwrite --quiet");
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.output.find("nowhere/index.json: missing"), std::string::npos) << r.output;
  r = test::run_casg("eval train-extractor --cache " + cache + " --out " + out +
                     " --iterations 3 --quiet");
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.output.find(out + ": holds a casg extractor already: pass --overwrite"),
            std::string::npos)
      << r.output;
  r = test::run_casg("eval train-extractor --cache " + cache + " --out " + out +
                     " --window 8 --overwrite --quiet");
  EXPECT_NE(r.status, 0);  // the option's range: the encoder's convolutions need 12 frames
  EXPECT_NE(r.output.find("--window: must be in [12, 1024], got '8'"), std::string::npos)
      << r.output;
  // Never over what is not an extractor, the cache included.
  r = test::run_casg("eval train-extractor --cache " + cache + " --out " + cache +
                     " --overwrite --quiet");
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.output.find("an input of this run"), std::string::npos) << r.output;
  EXPECT_TRUE(fs::exists(fs::path(cache) / "index.json"));
  EXPECT_TRUE(fs::exists(fs::path(out) / "config.json"));  // the old directory is kept
  EXPECT_FALSE(casg::test::has_leftovers(out));
}

// `casg eval --extractor` on the extractor's own skeleton: FGD of the motion's windows against
// the reference's (and their codes' diversity), 0 for a motion scored against itself; a motion on
// another skeleton (the ZEGGS take) is one line naming its file.
TEST(ExtractorCli, EvalAddsFgd) {
  Fixture& f = fixture();
  const fs::path wav = f.dir / "fgd.wav", a = f.dir / "fgd_a.bvh", b = f.dir / "fgd_b.bvh",
                 j = f.dir / "fgd.json";
  train_fixture::write_synthetic_wav(wav, 200 / 30.0, 220);
  train_fixture::write_synthetic_bvh(a, 200, 0.0);
  train_fixture::write_synthetic_bvh(b, 200, 1.7);
  const std::string common = "eval --audio " + wav.string() +
                             " --joints Spine2,LeftArm,RightArm --device cpu --extractor " +
                             (f.dir / "extractor").string() + " --json " + j.string();
  auto fgd = [&](const fs::path& motion, const fs::path& reference) {
    const test::CliRun r = test::run_casg(common + " --motion " + motion.string() +
                                          " --reference " + reference.string());
    EXPECT_EQ(r.status, 0) << r.output;
    const nlohmann::json out = nlohmann::json::parse(std::ifstream(j));
    EXPECT_EQ(out["fgd"]["windows"], nlohmann::json({(200 - 16) / 4 + 1, (200 - 16) / 4 + 1}));
    EXPECT_GT(out["fgd"]["div_reference"].get<double>(), 0);  // the codes' diversity beside it
    return out["fgd"]["value"].get<double>();
  };
  EXPECT_NEAR(fgd(a, a), 0.0, 1e-6);
  EXPECT_GT(fgd(b, a), 1e-4);
  const std::string zeggs =
      std::string(CASG_TEST_DATA) + "/../../data/zeggs/067_Speech_2_x_1_0.bvh";
  const test::CliRun r = test::run_casg(
      "eval --audio " + std::string(CASG_TEST_DATA) +
      "/../../data/zeggs/067_Speech_2_x_1_0.wav --motion " + zeggs + " --reference " + zeggs +
      " --device cpu --extractor " + (f.dir / "extractor").string());
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.output.find(zeggs + ": the skeleton has 75 joints"), std::string::npos) << r.output;
}

// BEAT's own PoseEncoderConv / PoseDecoderConv run by PyTorch (tools/extractor_reference.py,
// its BatchNorms set to the identity): the same weights and windows give the same embedding,
// reconstruction, loss terms and gradient of every weight.
TEST(Extractor, MatchesBeatsPyTorchModule) {
  const std::string dir = std::string(CASG_TEST_DATA) + "/eval/extractor/";
  const nlohmann::json ref = nlohmann::json::parse(std::ifstream(dir + "reference.json"));
  ExtractorConfig c;
  c.window = ref["window"];
  c.channels = ref["channels"];
  c.latent = ref["latent"];
  c.decoder_channels = ref["decoder_channels"];
  c.joints = 1;
  ASSERT_EQ(c.input_dims(), ref["input_dims"].get<int>());
  io::WeightFile weights(dir + "model.safetensors"), grads(dir + "grads.safetensors");
  model::HostParams p;
  for (const model::ParamSpec& s : extractor_param_specs(c))
    p[s.name] = {s.shape, weights.get_f32(s.name, s.shape)};
  const io::NpyArray x = io::read_npy(dir + "input.npy"), mu = io::read_npy(dir + "mu.npy"),
                     recon = io::read_npy(dir + "recon.npy");

  Context ctx = Context::cpu();
  ExtractorNet n = pack_extractor(ctx, c, p);
  train::Trainable tr;
  ExtractorGrads g = register_extractor(ctx, n, tr);
  tr.params().zero_grads(ctx);
  Trace t;
  const Tensor xt = ctx.from(x.shape, x.data);
  encode_forward(ctx, n, xt, t);
  decode_forward(ctx, n, t);
  EXPECT_LT(scaled_error(ctx.read(t.z), mu.data), 1e-5);
  EXPECT_LT(scaled_error(ctx.read(t.recon), recon.data), 1e-5);
  Tensor value = ctx.zeros({2}), drecon = ctx.zeros(t.recon.shape());
  reconstruction_loss(ctx, t.recon, xt, ref["delta_weight"].get<float>(), value, &drecon);
  const std::vector<float> loss = ctx.read(value);
  EXPECT_NEAR(loss[0], ref["l1"].get<double>(), 1e-5 * ref["l1"].get<double>());
  EXPECT_NEAR(loss[1], ref["delta"].get<double>(), 1e-5 * ref["delta"].get<double>());
  autoencoder_backward(ctx, n, t, drecon, g);

  // The Linears train their [in, out] transpose; PyTorch's gradient is [out, in].
  std::set<std::string> linears;
  const LayerTable layers = extractor_layers(c);
  for (const auto* fc : {&layers.enc_fc, &layers.dec_fc})
    for (const LinearSpec& l : *fc) linears.insert(l.name + ".weight");
  const std::vector<model::ParamSpec> specs = extractor_param_specs(c);
  int compared = 0;
  for (const train::Param& q : tr.params().params()) {
    const model::ParamSpec* s = nullptr;
    for (const model::ParamSpec& k : specs)
      if (k.name == q.name) s = &k;
    ASSERT_NE(s, nullptr) << q.name;
    std::vector<float> expected = grads.get_f32(q.name, s->shape), got = ctx.read(q.grad);
    if (linears.count(q.name)) {
      const int64_t out = s->shape[0], in = s->shape[1];
      std::vector<float> t_got(got.size());
      for (int64_t i = 0; i < in; ++i)
        for (int64_t o = 0; o < out; ++o) t_got[size_t(o * in + i)] = got[size_t(i * out + o)];
      got = t_got;
    }
    EXPECT_LT(scaled_error(got, expected), 1e-4) << q.name;
    ++compared;
  }
  EXPECT_EQ(compared, 28);
}
