// casg generate: speech audio in, BVH out (batched, or streamed chunk by chunk).
#include <chrono>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "apps/casg/bvh_stream_out.hpp"
#include "apps/casg/commands.hpp"
#include "apps/casg/generate_words.hpp"
#include "apps/casg/generation_options.hpp"
#include "apps/casg/option_range.hpp"
#include "core/error.hpp"
#include "io/atomic_file.hpp"
#include "io/audio.hpp"
#include "io/audio_stream.hpp"
#include "io/list_file.hpp"
#include "io/progress.hpp"
#include "io/run_files.hpp"
#include "model/audio_encoder.hpp"
#include "model/pipeline.hpp"
#include "model/session.hpp"
#include "motion/bvh.hpp"
#include "motion/smplx.hpp"

namespace casg::cli {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

// One --audio / --out pair (or --list line) and its --words file ("" if none).
struct Job {
  std::string audio, out, words;
};

// The TextGrid of a job's words beside its output, over `samples` of audio at `rate`; the
// checks come before the BVH is committed, so a refused word leaves no output.
std::string job_textgrid(const std::vector<io::Word>& words, const Job& job, size_t samples,
                         int rate, double fps) {
  return words_textgrid(words, double(samples) / rate, 1.0 / fps, job.words);
}

double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

void run_stream(model::Session& session, const Job& job, const std::vector<io::Word>& words,
                const motion::Motion* style, const model::GenerateOptions& opt, int chunk_ms) {
  const std::string &audio = job.audio, &out = job.out;
  const model::CasgModel& cm = session.model();
  const int rate = cm.config.sample_rate;
  io::AudioStream in(audio, rate);
  // The frames generation makes from the declared length (-1: unknown), for a BVH header sent
  // first.
  const int64_t expected = in.declared_samples() >= 0
                               ? model::motion_frame_count(size_t(in.declared_samples()), cm.config)
                               : -1;
  motion::Motion header;
  header.skeleton = cm.skeleton;
  header.frame_time = 1.0 / cm.config.fps;
  BvhStreamOut bvh(out, header, expected);
  model::StreamGenerator gen(session.context(), session.packed(), session.with_wavlm(opt), style);
  io::Progress progress(
      {.label = "stream", .total = std::max<int64_t>(expected, 0), .unit = "frames"});
  const size_t chunk = std::max<size_t>(1, size_t(rate) * chunk_ms / 1000);
  int64_t chunks = 0;
  size_t samples = 0;
  double compute_ms = 0, worst_ms = 0;
  // Real-time factor: compute time over audio time (below 1 keeps up with live speech).
  auto figures = [&] {
    char b[128];
    std::snprintf(b, sizeof b, "RTF %.3f, latency mean %.1f ms, max %.1f ms",
                  samples ? compute_ms / (1000.0 * samples / rate) : 0.0,
                  chunks ? compute_ms / chunks : 0.0, worst_ms);
    return std::string(b);
  };
  auto step = [&](const model::GeneratedMotion& g, Clock::time_point t0) {
    if (g.frames > 0) bvh.write(model::to_bvh(cm, g));
    const double ms = ms_since(t0);
    compute_ms += ms;
    worst_ms = std::max(worst_ms, ms);
  };
  for (;;) {
    std::vector<float> s = in.next(chunk);
    if (s.empty()) break;
    samples += s.size();
    const auto t0 = Clock::now();
    step(gen.push(s.data(), s.size()), t0);
    ++chunks;
    progress.update(bvh.frames(), figures());
  }
  check(samples > 0, in.name() + ": the audio is empty");
  model::check_audio_length(samples, cm.config, in.name());
  step(gen.finish(), Clock::now());
  progress.finish(bvh.frames(), figures());
  const std::string textgrid =
      job.words.empty() ? "" : job_textgrid(words, job, samples, rate, cm.config.fps);
  bvh.finish();
  if (!job.words.empty()) io::write_file_atomic(textgrid_beside(out), textgrid);
  std::fprintf(stderr, "%s: %lld frames (streamed in %lld chunks of %d ms)\n",
               out == "-" ? "stdout" : out.c_str(), (long long)bvh.frames(), (long long)chunks,
               chunk_ms);
}

}  // namespace

void add_generate_command(CLI::App& app) {
  auto* cmd = app.add_subcommand("generate", "Generate gesture motion (BVH) from speech audio");
  add_threads_option(*cmd);
  static GenerationArgs g;
  static std::string list, betas_from;
  static std::vector<std::string> audios, outs, word_files;
  static bool stream = false;
  static int chunk_ms = 500;
  add_generation_options(*cmd, g);
  cmd->add_option("-f,--audio", audios,
                  "Speech audio (repeat for a batch; '-' = stdin with --stream)");
  cmd->add_option(
      "-o,--out", outs,
      "Output BVH, one per --audio ('-' = stdout: the BVH alone, every message on stderr); X.npz: "
      "BEAT2's SMPL-X form (a model on the SMPL-X skeleton, with --betas-from)");
  cmd->add_option("--betas-from", betas_from,
                  "For .npz outputs: the BEAT2 take whose body shape (betas) they carry");
  cmd->add_option("--words", word_files,
                  "Word timings of each --audio, in order (a TTS engine's word events, whisper's "
                  "JSON, a TextGrid: docs/CLI.md), written beside each output as OUT.TextGrid. "
                  "The words do not change the motion");
  cmd->add_option("--list", list,
                  "File of '<audio> <out.bvh> [<words>]' lines, generated as one batch");
  cmd->add_flag("--stream", stream,
                "Read the audio in chunks (any rate; from stdin WAV or OGG), write frames as each "
                "chunk is done");
  add_chunk_option(*cmd, chunk_ms);
  cmd->callback([] {
    std::vector<Job> jobs;
    check(audios.size() == outs.size(), "generate: " + std::to_string(audios.size()) +
                                            " --audio but " + std::to_string(outs.size()) +
                                            " --out (one output per input)");
    check(word_files.empty() || word_files.size() == audios.size(),
          "generate: " + std::to_string(audios.size()) + " --audio but " +
              std::to_string(word_files.size()) + " --words (one words file per input)");
    for (size_t i = 0; i < audios.size(); ++i)
      jobs.push_back({audios[i], outs[i], word_files.empty() ? "" : word_files[i]});
    if (!list.empty())
      for (const io::ListLine& l :
           io::read_list_file(list, 2, 3, "'<audio> <out.bvh>' or '<audio> <out.bvh> <words>'"))
        jobs.push_back({l.input(0), l.fields[1], l.fields.size() > 2 ? l.input(2) : ""});
    check(!jobs.empty(), "generate: no input (give --audio A.wav --out Y.bvh, or --list FILE)");
    for (size_t i = 0; i < jobs.size(); ++i)
      for (size_t k = 0; k < i; ++k)
        check(jobs[i].out != jobs[k].out,
              "generate: output " + jobs[i].out + " given twice" +
                  (jobs[i].out == "-" ? " (stdout holds one BVH)" : ""));
    for (const Job& job : jobs)
      check(job.words.empty() || job.out != "-",
            "generate: --words " + job.words +
                " writes a TextGrid beside the output; with -o - (stdout) there is none");
    const auto is_npz = [](const std::string& out) {
      return std::filesystem::path(out).extension() == ".npz";
    };
    bool any_npz = false;
    for (const auto& job : jobs) any_npz = any_npz || is_npz(job.out);
    check(!any_npz || !betas_from.empty(),
          "generate: an .npz output needs --betas-from TAKE.npz (a BEAT2 take of the speaker: its "
          "body shape)");
    check(!any_npz || !stream,
          "generate: --stream writes a BVH as it goes; an .npz output cannot stream");
    // The model's folder and the WavLM's are inputs too: no output may replace their files.
    std::vector<std::filesystem::path> ins = generation_inputs(g), outputs;
    ins.insert(ins.end(), {list, betas_from});
    for (const Job& job : jobs) {
      check(!job.out.empty(), "generate: --out is empty (give a file name, or - for stdout)");
      ins.push_back(job.audio);
      outputs.push_back(job.out);
      if (job.words.empty()) continue;
      ins.push_back(job.words);
      outputs.push_back(textgrid_beside(job.out));
    }
    io::check_run_files(ins, outputs);
    for (const auto& job : jobs) io::check_output_extension(job.out, {".bvh", ".npz"}, "generate");
    std::vector<std::vector<io::Word>> words;  // per job; read now, before the model loads
    for (const Job& job : jobs)
      words.push_back(job.words.empty() ? std::vector<io::Word>{} : load_timed_words(job.words));

    model::CasgModel cm = load_generation_model(g);
    std::vector<float> betas;
    if (any_npz) {  // refused now, not after the generation
      motion::smplx_joints_in(cm.skeleton, g.model_dir + "/skeleton.bvh");
      betas = motion::read_betas(betas_from);
    }
    const std::unique_ptr<motion::Motion> style = load_style(g, cm);
    const model::GenerateOptions opt = g.options();
    // The weights packed on the device and, for a model with the high-level branch, its WavLM
    // (--wavlm over the config's wavlm.path).
    model::Session session(std::move(cm), model::make_context(g.device), g.wavlm_dir);
    if (stream) {
      check(jobs.size() == 1, "generate: --stream takes one --audio / --out pair");
      run_stream(session, jobs[0], words[0], style.get(), opt, chunk_ms);
      return;
    }
    const model::ModelConfig& config = session.config();
    std::vector<model::GenerateInput> inputs;
    std::vector<std::string> textgrids;  // per job, checked before the generation
    for (size_t i = 0; i < jobs.size(); ++i) {
      check(jobs[i].audio != "-", "generate: stdin audio ('-') needs --stream");
      io::Audio audio = model::load_model_audio(jobs[i].audio, config);
      textgrids.push_back(jobs[i].words.empty()
                              ? ""
                              : job_textgrid(words[i], jobs[i], audio.samples.size(),
                                             config.sample_rate, config.fps));
      inputs.push_back({std::move(audio.samples), style.get(), jobs[i].audio});
    }
    // One batch, one submission on Vulkan: the reporter's line comes when it is done.
    int64_t total = 0;
    double audio_s = 0;
    for (const model::GenerateInput& in : inputs) {
      total += model::motion_frame_count(in.samples.size(), config);
      audio_s += double(in.samples.size()) / config.sample_rate;
    }
    io::Progress progress({.label = "generate", .total = total, .unit = "frames"});
    const auto t0 = Clock::now();
    const std::vector<model::GeneratedMotion> res = session.generate(inputs, opt);
    const double ms = ms_since(t0);
    char figures[96];
    std::snprintf(figures, sizeof figures, "%zu item(s) on %s, RTF %.3f", jobs.size(),
                  g.device.c_str(), ms / 1000.0 / audio_s);
    int64_t made = 0;
    for (const model::GeneratedMotion& g : res) made += g.frames;
    progress.finish(made, figures);
    for (size_t i = 0; i < jobs.size(); ++i) {
      const motion::Motion m = model::to_bvh(session.model(), res[i]);
      if (jobs[i].out == "-") {
        const std::string text = motion::format_bvh(m, 6);
        check(std::fwrite(text.data(), 1, text.size(), stdout) == text.size() &&
                  std::fflush(stdout) == 0,
              "stdout: cannot write the BVH (closed pipe or full disk)");
      } else if (is_npz(jobs[i].out)) {
        motion::write_beat2_npz(jobs[i].out, m, betas);
      } else {
        motion::write_bvh(jobs[i].out, m, 6);
      }
      if (!jobs[i].words.empty()) io::write_file_atomic(textgrid_beside(jobs[i].out), textgrids[i]);
      std::fprintf(stderr, "%s: %lld frames (%.2f s)\n",
                   jobs[i].out == "-" ? "stdout" : jobs[i].out.c_str(), (long long)res[i].frames,
                   res[i].frames / config.fps);
    }
  });
}

}  // namespace casg::cli
