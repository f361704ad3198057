// casg say: text in; speech from espeak-ng, its words' timing and the gestures out. OUT.wav,
// OUT.TextGrid and OUT.bvh (+ OUT.mp4 with --render) are a take: what `data prepare` reads.
#include <unistd.h>

#include <cstdio>
#include <iostream>
#include <limits>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "apps/casg/bvh_stream_out.hpp"
#include "apps/casg/commands.hpp"
#include "apps/casg/frame_lines_out.hpp"
#include "apps/casg/generation_options.hpp"
#include "apps/casg/option_range.hpp"
#include "core/error.hpp"
#include "io/atomic_file.hpp"
#include "io/list_file.hpp"
#include "io/progress.hpp"
#include "io/run_files.hpp"
#include "io/stream_resampler.hpp"
#include "io/transcript.hpp"
#include "io/wav_writer.hpp"
#include "model/pipeline.hpp"
#include "model/session.hpp"
#include "motion/bvh.hpp"
#include "motion/render.hpp"
#include "tts/espeak.hpp"

namespace casg::cli {
namespace {

namespace fs = std::filesystem;

struct Utterance {
  std::string text, name, out;  // name: the text's source, for errors; out: the outputs' stem
};

struct SayArgs {
  std::string text, text_file, list, out;
  tts::Voice voice;
  GenerationArgs gen;
  bool text_given = false;  // the argument, even an empty one
  bool stream = false, render = false, audio_stdout = false, frames_stdout = false;
  int chunk_ms = 500;
};

// "out.bvh" and "out" name the same outputs.
std::string stem_of(const std::string& out) {
  for (const char* ext : {".bvh", ".wav", ".TextGrid", ".mp4"})
    if (fs::path(out).extension() == ext) return fs::path(out).replace_extension().string();
  return out;
}

// One utterance per non-blank line of a file or stdin; OUT itself for one, OUT-1, OUT-2, ...
// for several.
std::vector<Utterance> lines_of(std::istream& in, const std::string& source,
                                const std::string& out) {
  std::vector<Utterance> u;
  std::string line;
  for (int n = 1; std::getline(in, line); ++n)
    if (line.find_first_not_of(" \t\r") != std::string::npos)
      u.push_back({line, source + ":" + std::to_string(n), ""});
  check(!u.empty(), source + ": no text to speak (every line is blank)");
  for (size_t i = 0; i < u.size(); ++i)
    u[i].out = u.size() == 1 ? out : out + "-" + std::to_string(i + 1);
  return u;
}

std::vector<Utterance> utterances(const SayArgs& a) {
  const int sources = a.text_given + !a.text_file.empty() + !a.list.empty();
  check(sources <= 1, "say: give the text once: as an argument, --text-file or --list");
  if (!a.list.empty()) {
    check(a.out.empty(), "say: --list names each take's outputs; -o does not apply");
    std::vector<Utterance> u;
    // No bound on a line's fields here: the one limit on a line's text is tts::kMaxWords.
    for (const io::ListLine& l :
         io::read_list_file(a.list, 2, std::numeric_limits<size_t>::max(), "'<out> <text...>'")) {
      std::string text = l.fields[1];
      for (size_t i = 2; i < l.fields.size(); ++i) text += " " + l.fields[i];
      u.push_back({text, l.where, stem_of(l.fields[0])});
    }
    return u;
  }
  check(!a.out.empty(), "say: -o OUT is required (the outputs' stem: OUT.wav, OUT.bvh, ...)");
  if (a.text_given) return {{a.text, "the text", stem_of(a.out)}};
  if (!a.text_file.empty() && a.text_file != "-") {
    std::istringstream in(io::read_file(a.text_file));
    return lines_of(in, a.text_file, stem_of(a.out));
  }
  check(!a.text_file.empty() || !isatty(STDIN_FILENO),
        "say: no text (give it as an argument, --text-file FILE, or on stdin)");
  return lines_of(std::cin, "stdin", stem_of(a.out));
}

std::vector<float> to_float(const int16_t* s, size_t n) {
  std::vector<float> f(n);
  for (size_t i = 0; i < n; ++i) f[i] = float(s[i]) / 32768.0f;  // as libsndfile reads a WAV
  return f;
}

void write_take(const Utterance& u, const tts::Speech& speech, const SayArgs& a) {
  if (!a.audio_stdout) io::write_wav(u.out + ".wav", speech.samples, speech.sample_rate);
  io::write_textgrid(u.out + ".TextGrid", speech.words, speech.seconds());
}

void say_batch(const std::vector<Utterance>& us, const SayArgs& a, const tts::Espeak& voice,
               model::Session& session, const motion::Motion* style) {
  const model::ModelConfig& config = session.config();
  std::vector<tts::Speech> speech;
  std::vector<model::GenerateInput> inputs;
  for (const Utterance& u : us) {
    speech.push_back(voice.speak(u.text, u.name));
    const tts::Speech& s = speech.back();
    io::Audio audio{s.sample_rate, to_float(s.samples.data(), s.samples.size())};
    inputs.push_back(
        {model::prepare_model_audio(std::move(audio), config, u.name).samples, style, u.name});
  }
  const std::vector<model::GeneratedMotion> res = session.generate(inputs, a.gen.options());
  for (size_t i = 0; i < us.size(); ++i) {
    const motion::Motion m = model::to_bvh(session.model(), res[i]);
    write_take(us[i], speech[i], a);
    motion::write_bvh(us[i].out + ".bvh", m, 6);
    if (a.render) {
      motion::RenderOptions ro;
      ro.audio = us[i].out + ".wav";
      motion::render(m, us[i].out + ".mp4", ro);
    }
    std::fprintf(stderr, "%s: %zu words, %.2f s of speech, %lld frames\n", us[i].out.c_str(),
                 speech[i].words.size(), speech[i].seconds(), (long long)res[i].frames);
  }
}

// The gestures as espeak-ng speaks: each block of its samples is resampled to the model's rate
// and pushed in chunks of --chunk-ms, as `generate --stream` pushes a file's.
void say_stream(const Utterance& u, const SayArgs& a, const tts::Espeak& voice,
                model::Session& session, const motion::Motion* style) {
  const model::CasgModel& cm = session.model();
  const int rate = cm.config.sample_rate;
  motion::Motion header;
  header.skeleton = cm.skeleton;
  header.frame_time = 1.0 / cm.config.fps;
  BvhStreamOut bvh(u.out + ".bvh", header, -1);
  std::unique_ptr<io::WavStreamOut> wav_out;
  if (a.audio_stdout)
    wav_out = std::make_unique<io::WavStreamOut>(stdout, "stdout", voice.sample_rate());
  std::unique_ptr<FrameLinesOut> frames_out;
  if (a.frames_stdout) frames_out = std::make_unique<FrameLinesOut>(stdout, "stdout");
  auto emit = [&](const model::GeneratedMotion& g) {
    if (g.frames == 0) return;
    const motion::Motion m = model::to_bvh(cm, g);
    bvh.write(m);
    if (frames_out) frames_out->write(m);
  };
  model::StreamGenerator gen(session.context(), session.packed(),
                             session.with_wavlm(a.gen.options()), style);
  io::StreamResampler resampler(voice.sample_rate(), rate, u.name);
  const size_t chunk = std::max<size_t>(1, size_t(rate) * size_t(a.chunk_ms) / 1000);
  std::vector<float> pending;
  size_t pushed = 0;  // samples at the model's rate
  auto push_chunks = [&](bool all) {
    size_t at = 0;
    for (; pending.size() - at >= chunk || (all && at < pending.size());) {
      const size_t n = std::min(chunk, pending.size() - at);
      emit(gen.push(pending.data() + at, n));
      at += n;
      pushed += n;
    }
    pending.erase(pending.begin(), pending.begin() + long(at));
  };
  const tts::Speech speech = voice.speak(u.text, u.name, [&](const int16_t* s, size_t n) {
    if (wav_out) wav_out->write(s, n);
    const std::vector<float> block = to_float(s, n);
    const std::vector<float> out = resampler.push(block.data(), block.size());
    pending.insert(pending.end(), out.begin(), out.end());
    push_chunks(false);
  });
  const std::vector<float> tail = resampler.finish();
  pending.insert(pending.end(), tail.begin(), tail.end());
  push_chunks(true);
  model::check_audio_length(pushed, cm.config, u.name);
  emit(gen.finish());
  bvh.finish();
  write_take(u, speech, a);
  std::fprintf(stderr, "%s: %zu words, %.2f s of speech, %lld frames (streamed)\n", u.out.c_str(),
               speech.words.size(), speech.seconds(), (long long)bvh.frames());
}

void run_say(SayArgs& a) {
  const std::vector<Utterance> us = utterances(a);
  check(!a.stream || us.size() == 1, "say: --stream speaks one utterance (one line of text)");
  check(!a.audio_stdout || a.stream, "say: --audio-stdout is for --stream (else: OUT.wav)");
  check(!a.frames_stdout || a.stream, "say: --frames-stdout is for --stream");
  check(!(a.audio_stdout && a.frames_stdout),
        "say: --audio-stdout and --frames-stdout both want stdout: choose one");
  check(!(a.render && a.stream),
        "say: --render draws a whole take; without --stream, or afterwards: casg render --bvh "
        "OUT.bvh -f OUT.wav -o OUT.mp4");
  std::vector<fs::path> ins = generation_inputs(a.gen), outs;
  ins.insert(ins.end(), {a.text_file == "-" ? "" : a.text_file, a.list});
  for (const Utterance& u : us) {
    outs.push_back(u.out + ".bvh");
    if (!a.audio_stdout) outs.push_back(u.out + ".wav");
    outs.push_back(u.out + ".TextGrid");
    if (a.render) outs.push_back(u.out + ".mp4");
  }
  io::check_run_files(ins, outs);
  const tts::Espeak voice(a.voice);  // an unknown voice is refused before the model loads
  model::CasgModel cm = load_generation_model(a.gen);
  const std::unique_ptr<motion::Motion> style = load_style(a.gen, cm);
  model::Session session(std::move(cm), model::make_context(a.gen.device), a.gen.wavlm_dir);
  if (a.stream)
    say_stream(us[0], a, voice, session, style.get());
  else
    say_batch(us, a, voice, session, style.get());
}

}  // namespace

void add_say_command(CLI::App& app) {
  auto a = std::make_shared<SayArgs>();
  auto* cmd = app.add_subcommand(
      "say", "Speak text with espeak-ng and gesture to it: OUT.wav, OUT.TextGrid, OUT.bvh");
  add_threads_option(*cmd);
  auto* text =
      cmd->add_option("text", a->text, "The text (one utterance); or --text-file, --list, stdin");
  cmd->add_option(
      "--text-file", a->text_file,
      "UTF-8 text, one utterance per line ('-': stdin); several lines: OUT-1, OUT-2...");
  cmd->add_option("--list", a->list, "File of '<out> <text...>' lines, spoken as one batch");
  cmd->add_option("-o,--out", a->out,
                  "The outputs' stem: OUT.wav, OUT.TextGrid, OUT.bvh (OUT-1... for several lines)");
  cmd->add_option("--voice", a->voice.name,
                  "espeak-ng voice, as espeak-ng -v names it (en-us, "
                  "en+f3, de, ...; espeak-ng --voices lists them)");
  cmd->add_option("--rate", a->voice.rate, "Speaking rate, words per minute (espeak-ng -s)")
      ->check(in_range(tts::kMinRate, tts::kMaxRate));
  cmd->add_option("--pitch", a->voice.pitch, "Pitch (espeak-ng -p; 50 normal)")
      ->check(in_range(0, tts::kMaxPitch));
  add_generation_options(*cmd, a->gen);  // as casg generate has them
  cmd->add_flag("--render", a->render, "Also OUT.mp4: the stick figure with the speech");
  cmd->add_flag("--stream", a->stream,
                "Gesture as the speech is synthesised, chunk by chunk (equals the offline result)");
  cmd->add_flag("--frames-stdout", a->frames_stdout,
                "With --stream: each frame on stdout as it is made, a JSON line {\"frame\": i, "
                "\"values\": [BVH channel values]} (OUT.bvh is written too)");
  add_chunk_option(*cmd, a->chunk_ms);
  cmd->add_flag("--audio-stdout", a->audio_stdout,
                "With --stream: the speech on stdout, a WAV as it is made (| aplay), not OUT.wav");
  cmd->callback([a, text] {
    a->text_given = text->count() > 0;
    run_say(*a);
  });
}

}  // namespace casg::cli
