// casg generate: speech audio in, BVH out (batched, or streamed chunk by chunk).
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "apps/casg/commands.hpp"
#include "core/error.hpp"
#include "io/atomic_file.hpp"
#include "io/audio.hpp"
#include "io/run_files.hpp"
#include "io/wav_stream.hpp"
#include "model/pipeline.hpp"
#include "model/wavlm_branch.hpp"
#include "motion/bvh.hpp"

namespace casg::cli {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

// The BVH text of frames only (format_bvh's rows, 6 decimals).
std::string frame_rows(const motion::Motion& m) {
  const std::string s = motion::format_bvh(m, 6);
  const size_t at = s.find("Frame Time:");
  return s.substr(s.find('\n', at) + 1);
}

void run_stream(const model::CasgModel& cm, model::PackedModel& pm, Context& ctx, const std::string& audio,
                const std::string& out, const motion::Motion* style, const model::GenerateOptions& opt,
                int chunk_ms) {
  io::WavStream in(audio);
  check(in.rate() == cm.config.sample_rate,
        in.name() + ": --stream needs audio at the model's rate (" + std::to_string(cm.config.sample_rate) +
            " Hz), this is " + std::to_string(in.rate()) + " Hz");
  model::StreamGenerator gen(ctx, pm, opt, style);
  io::AtomicFile file(out);
  auto& os = file.stream();
  motion::Motion header;
  header.skeleton = cm.skeleton;
  header.frame_time = 1.0 / cm.config.fps;
  std::string h = motion::format_bvh(header, 6);
  const std::string key = "Frames: 0\n";
  const size_t at = h.find(key);
  const std::string head = h.substr(0, at) + "Frames: ";
  os << head;
  const std::streampos count_at = os.tellp();
  os << std::string(12, ' ') << "\n" << h.substr(at + key.size());
  const size_t chunk = std::max<size_t>(1, size_t(cm.config.sample_rate) * chunk_ms / 1000);
  int64_t frames = 0, chunks = 0;
  size_t samples = 0;
  auto emit = [&](const model::GeneratedMotion& g) {
    if (g.frames == 0) return;
    os << frame_rows(model::to_bvh(cm, g));
    os.flush();
    frames += g.frames;
  };
  for (;;) {
    std::vector<float> s = in.next(chunk);
    if (s.empty()) break;
    samples += s.size();
    const auto t0 = Clock::now();
    const model::GeneratedMotion g = gen.push(s.data(), s.size());
    emit(g);
    std::fprintf(stderr, "stream: chunk %lld: %.0f ms audio in, %lld frames out (total %lld), latency %.1f ms\n",
                 (long long)chunks++, 1000.0 * s.size() / cm.config.sample_rate, (long long)g.frames,
                 (long long)frames, ms_since(t0));
  }
  check(samples > 0, in.name() + ": the audio is empty");
  const auto t0 = Clock::now();
  const model::GeneratedMotion g = gen.finish();
  emit(g);
  std::fprintf(stderr, "stream: end: %lld frames out (total %lld), latency %.1f ms\n", (long long)g.frames,
               (long long)frames, ms_since(t0));
  os.seekp(count_at);
  os << frames;
  os.seekp(0, std::ios::end);
  file.commit();
  std::printf("%s: %lld frames (streamed)\n", out.c_str(), (long long)frames);
}

std::vector<std::pair<std::string, std::string>> read_list(const std::string& path) {
  std::istringstream in(io::read_file(path));
  std::vector<std::pair<std::string, std::string>> pairs;
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (line.empty() || line[0] == '#') continue;
    const size_t tab = line.find_first_of("\t ");
    check(tab != std::string::npos, path + ":" + std::to_string(n) + ": expected '<audio> <out.bvh>'");
    const size_t second = line.find_first_not_of("\t ", tab);
    check(second != std::string::npos, path + ":" + std::to_string(n) + ": expected '<audio> <out.bvh>'");
    pairs.emplace_back(line.substr(0, tab), line.substr(second));
  }
  return pairs;
}

}  // namespace

void add_generate_command(CLI::App& app) {
  auto* cmd = app.add_subcommand("generate", "Generate gesture motion (BVH) from speech audio");
  static std::string model_dir, style_path, device = "vulkan", list, wavlm_dir;
  static std::vector<std::string> audios, outs;
  static uint64_t seed = 0;
  static float temperature = 0, sem_weight = -1;
  static bool no_sem = false, stream = false;
  static int chunk_ms = 500;
  cmd->add_option("--model", model_dir, "Model directory (config.json, model.safetensors, skeleton.bvh)")
      ->required();
  cmd->add_option("--audio", audios, "Speech audio (repeat for a batch; '-' = stdin with --stream)");
  cmd->add_option("--out", outs, "Output BVH, one per --audio");
  cmd->add_option("--list", list, "File of '<audio> <out.bvh>' lines, generated as one batch");
  cmd->add_option("--style", style_path, "Reference motion (BVH on the model's skeleton) for the style");
  cmd->add_option("--seed", seed, "Seed of the style sampling noise");
  cmd->add_option("--temperature", temperature, "Sample z = mu + T sigma eps (0: z = mu)")->check(CLI::NonNegativeNumber);
  cmd->add_flag("--no-sem", no_sem, "Skip the SEM refinement");
  cmd->add_option("--sem-weight", sem_weight, "The SEM refinement's blend weight, 0-1 (default: the model's sem.weight)")
      ->check(CLI::Range(0.0f, 1.0f));
  cmd->add_option("--device", device, "vulkan | cpu")->check(CLI::IsMember({"vulkan", "cpu"}));
  cmd->add_option("--wavlm", wavlm_dir, "WavLM directory (overrides the model config's wavlm.path)");
  cmd->add_flag("--stream", stream, "Read the audio in chunks, write frames as each chunk is done");
  cmd->add_option("--chunk-ms", chunk_ms, "Streaming chunk length (1-60000 ms)")->check(CLI::Range(1, 60000));
  cmd->callback([] {
    std::vector<std::pair<std::string, std::string>> jobs;
    check(audios.size() == outs.size(), "generate: " + std::to_string(audios.size()) + " --audio but " +
                                            std::to_string(outs.size()) + " --out (one output per input)");
    for (size_t i = 0; i < audios.size(); ++i) jobs.emplace_back(audios[i], outs[i]);
    if (!list.empty())
      for (auto& p : read_list(list)) jobs.push_back(p);
    check(!jobs.empty(), "generate: no input (give --audio A.wav --out Y.bvh, or --list FILE)");
    for (size_t i = 0; i < jobs.size(); ++i)
      for (size_t k = 0; k < i; ++k)
        check(jobs[i].second != jobs[k].second, "generate: output " + jobs[i].second + " given twice");
    std::vector<std::filesystem::path> ins{style_path, list}, outputs;
    for (const auto& [audio, out] : jobs) {
      ins.push_back(audio);
      outputs.push_back(out);
    }
    io::check_run_files(ins, outputs);

    const model::CasgModel cm = model::load_model(model_dir);
    if (!cm.config.trained)
      std::fprintf(stderr, "casg: warning: %s is untrained (seeded random weights from casg init): the motion is noise\n",
                   model_dir.c_str());
    std::unique_ptr<motion::Motion> style;
    if (!style_path.empty()) {
      style = std::make_unique<motion::Motion>(motion::read_bvh(style_path));
      model::check_same_skeleton(cm, style->skeleton, style_path);
    }
    model::GenerateOptions opt;
    opt.sem = !no_sem;
    opt.sem_weight = sem_weight;
    opt.temperature = temperature;
    opt.seed = seed;
    Context ctx = device == "cpu" ? Context::cpu() : Context::vulkan();
    model::PackedModel pm = model::pack_model(ctx, cm);
    // The high-level branch: WavLM hidden states of the configured layer.
    const model::WavlmBranch wavlm = model::load_wavlm_branch(ctx, cm, wavlm_dir);
    opt.wavlm = wavlm.fn();
    if (stream) {
      check(jobs.size() == 1, "generate: --stream takes one --audio / --out pair");
      run_stream(cm, pm, ctx, jobs[0].first, jobs[0].second, style.get(), opt, chunk_ms);
      return;
    }
    std::vector<model::GenerateInput> inputs;
    for (const auto& [a, o] : jobs) {
      check(a != "-", "generate: stdin audio ('-') needs --stream");
      io::Audio audio = model::load_model_audio(a, cm.config);
      inputs.push_back({std::move(audio.samples), style.get(), a});
    }
    const auto t0 = Clock::now();
    const std::vector<model::GeneratedMotion> res = model::generate(ctx, pm, inputs, opt);
    const double ms = ms_since(t0);
    int64_t total = 0;
    for (size_t i = 0; i < jobs.size(); ++i) {
      motion::write_bvh(jobs[i].second, model::to_bvh(cm, res[i]), 6);
      total += res[i].frames;
      std::printf("%s: %lld frames (%.2f s)\n", jobs[i].second.c_str(), (long long)res[i].frames,
                  res[i].frames / cm.config.fps);
    }
    std::fprintf(stderr, "generate: %zu item(s), %lld frames in %.0f ms on %s (%.0f frames/s)\n", jobs.size(),
                 (long long)total, ms, device.c_str(), total / (ms / 1000.0));
  });
}

}  // namespace casg::cli
