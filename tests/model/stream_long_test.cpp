// A stream long enough that StreamGenerator drops what it has used (samples, mel and feature
// rows) and its session's buffers drop the frames written out, several times over (the buffers
// start at 256 frames): its frames still equal the offline generation's, for every head (the
// mdn and token heads key their draws by the frame number, which must stay the stream's own).
#include <gtest/gtest.h>

#include "model/config.hpp"
#include "model/pipeline.hpp"
#include "tests/model/casg_helpers.hpp"

using namespace casg;
using namespace casg::model;

namespace {

// `chunk` samples at a time, then the end.
std::vector<float> streamed(Context& ctx, const PackedModel& pm, const GenerateOptions& opt,
                            const std::vector<float>& audio, size_t chunk) {
  StreamGenerator sg(ctx, pm, opt, nullptr);
  std::vector<float> rows;
  for (size_t at = 0; at < audio.size(); at += chunk) {
    const auto g = sg.push(audio.data() + at, std::min(chunk, audio.size() - at));
    rows.insert(rows.end(), g.rows.begin(), g.rows.end());
  }
  const auto g = sg.finish();
  rows.insert(rows.end(), g.rows.begin(), g.rows.end());
  return rows;
}

}  // namespace

TEST(StreamLong, FramesEqualOfflineAfterTheBuffersDropUsedFrames) {
  // 13.7 s: 411 frames, past the buffers' first size of 256 so they drop frames at least once;
  // odd chunk sizes (a prime, and one of about 2 s) so chunks and SEM windows do not line up.
  // Every head on the CPU backend; on Vulkan (slower: its kernels index the same rows) the
  // regression head with SEM.
  const auto audio = test::sine_audio(13.7, 16000, 9);
  for (const std::string& head : {"regression", "mdn", "tokens"}) {
    const CasgModel m = test::tiny_head_model(head, 1.0f);
    std::vector<Context> contexts{Context::cpu()};
    if (head == "regression") contexts.push_back(Context::vulkan());
    for (Context& ctx : contexts) {
      const PackedModel pm = pack_model(ctx, m);
      // Without SEM every frame made is final at once: the buffers keep just the last one.
      for (bool sem : {true, false}) {
        GenerateOptions opt;
        opt.seed = 7;
        opt.temperature = head == "regression" ? 0.0f : 1.0f;
        opt.sem = sem;
        const auto offline = generate(ctx, pm, {{audio, nullptr, "a"}}, opt)[0];
        for (size_t chunk : {size_t(1237), size_t(33001)}) {
          if (!ctx.is_cpu() && (chunk != 1237 || !sem)) continue;
          const std::vector<float> rows = streamed(ctx, pm, opt, audio, chunk);
          const std::string what = head + ", chunk " + std::to_string(chunk) +
                                   (sem ? ", sem" : "") + (ctx.is_cpu() ? ", cpu" : ", vulkan");
          ASSERT_EQ(rows.size(), offline.rows.size()) << what;
          EXPECT_LT(test::relative_error(rows, offline.rows), 1e-5) << what;
        }
      }
    }
  }
}
