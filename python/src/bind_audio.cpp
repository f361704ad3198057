// casg.load_audio and casg.mel: the audio front ends (io/audio.hpp, audio/mel.hpp).
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <optional>

#include "audio/mel.hpp"
#include "io/audio.hpp"
#include "python/src/arrays.hpp"
#include "python/src/bindings.hpp"
#include "python/src/errors.hpp"
#include "python/src/pcm_arg.hpp"

namespace casg::python {

namespace {

audio::PadMode pad_mode(const std::string& s) {
  if (s == "constant") return audio::PadMode::Constant;
  if (s == "reflect") return audio::PadMode::Reflect;
  if (s == "edge") return audio::PadMode::Edge;
  throw py::value_error("pad_mode '" + s + "': expected constant, reflect or edge");
}

audio::MelNorm mel_norm(const std::string& s) {
  if (s == "slaney") return audio::MelNorm::Slaney;
  if (s == "none") return audio::MelNorm::None;
  throw py::value_error("norm '" + s + "': expected slaney or none");
}

}  // namespace

void bind_audio(py::module_& m) {
  m.def(
      "load_audio",
      [](const std::filesystem::path& path, std::optional<int> sample_rate) {
        require_exists(path.string());
        io::Audio a;
        {
          py::gil_scoped_release unlocked;
          a = io::load_audio(path);
          if (sample_rate && *sample_rate != a.sample_rate) {
            io::check_sample_rate(*sample_rate, "sample_rate");
            a = io::resample(a, *sample_rate);
          }
        }
        const py::ssize_t n = py::ssize_t(a.samples.size());
        return py::make_tuple(owning_array(std::move(a.samples), {n}), a.sample_rate);
      },
      py::arg("path"), py::arg("sample_rate") = py::none(),
      "Decode audio (libsndfile) to mono float32, resampled (libsoxr HQ) when sample_rate is "
      "given: "
      "(samples, rate)");

  const audio::MelParams d;  // librosa's defaults, the CLI's `features mel` defaults
  m.def(
      "mel",
      [](py::handle pcm, int sample_rate, int n_fft, int hop, int win, int n_mels, double fmin,
         std::optional<double> fmax, bool htk, const std::string& norm, double power, bool center,
         const std::string& pad, bool db, double top_db) {
        const PcmArg a = pcm_arg(pcm, sample_rate, "pcm");
        audio::MelParams p;
        p.sr = sample_rate;
        p.n_fft = n_fft;
        p.hop = hop;
        p.win = win;
        p.n_mels = n_mels;
        p.fmin = fmin;
        p.fmax = fmax.value_or(-1);
        p.scale = htk ? audio::MelScale::Htk : audio::MelScale::Slaney;
        p.norm = mel_norm(norm);
        p.power = power;
        p.center = center;
        p.pad_mode = pad_mode(pad);
        audio::RowMatrix out;
        {
          py::gil_scoped_release unlocked;
          out = audio::mel_spectrogram_cpu(a.data, a.size, audio::MelPlan(p));
          if (db) audio::power_to_db(out, 1.0, 1e-10, top_db);
        }
        return owning_array(std::move(out));
      },
      py::arg("pcm"), py::arg("sample_rate"), py::kw_only(), py::arg("n_fft") = d.n_fft,
      py::arg("hop") = d.hop, py::arg("win") = d.win, py::arg("n_mels") = d.n_mels,
      py::arg("fmin") = d.fmin, py::arg("fmax") = py::none(), py::arg("htk") = false,
      py::arg("norm") = "slaney", py::arg("power") = d.power, py::arg("center") = d.center,
      py::arg("pad_mode") = "constant", py::arg("db") = false, py::arg("top_db") = 80.0,
      "Mel spectrogram as librosa computes it (CPU reference), float32 [frames, n_mels]; db: "
      "power_to_db "
      "(ref 1, amin 1e-10, floor at max - top_db)");

  // The model's front end: casg.mel(pcm, 16000, **casg.CASG_MEL).
  const audio::MelParams c = audio::casg_mel_params();
  py::dict casg_mel;
  casg_mel["n_fft"] = c.n_fft;
  casg_mel["hop"] = c.hop;
  casg_mel["n_mels"] = c.n_mels;
  casg_mel["fmin"] = c.fmin;
  casg_mel["fmax"] = c.fmax_hz();
  m.attr("CASG_MEL") = casg_mel;
}

}  // namespace casg::python
