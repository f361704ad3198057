// The metrics of `casg eval` (eval/): the whole report of a clip, the Fréchet distance, motion
// statistics and the GAHR score BeatAlign is made of.
#include <pybind11/stl.h>

#include <optional>

#include "eval/beat_align.hpp"
#include "eval/evaluate.hpp"
#include "eval/frechet.hpp"
#include "eval/joints.hpp"
#include "eval/motion_stats.hpp"
#include "io/audio.hpp"
#include "python/src/arrays.hpp"
#include "python/src/bindings.hpp"
#include "python/src/errors.hpp"
#include "python/src/motion_arg.hpp"
#include "python/src/pcm_arg.hpp"

namespace casg::python {

namespace {

bool is_path(py::handle obj) {
  return py::isinstance<py::str>(obj) || py::hasattr(obj, "__fspath__");
}
std::string path_of(py::handle obj) {
  return py::str(py::module_::import("os").attr("fspath")(obj));
}

Eigen::MatrixXd features_arg(py::handle obj, const std::string& what) {
  auto a = contiguous<double>(obj, what, 2);
  using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  return Eigen::Map<const RowMajor>(a.data(), a.shape(0), a.shape(1));
}

// The clip evaluate() scores: audio (a path, or PCM with its rate) at 16 kHz, the motion and the
// reference (paths or casg.Motion), checked as `casg eval` checks them.
eval::ClipInput clip_arg(py::handle audio, std::optional<int> sample_rate, py::handle motion,
                         py::handle reference, const std::string& segment) {
  eval::ClipInput clip;
  io::Audio a;
  if (is_path(audio)) {
    if (sample_rate) throw py::value_error("sample_rate: give it with PCM, not with an audio path");
    clip.audio_path = path_of(audio);
    require_exists(clip.audio_path);
    py::gil_scoped_release unlocked;
    a = io::load_audio(clip.audio_path);
  } else {
    if (!sample_rate) throw py::value_error("sample_rate: needed with PCM audio");
    const PcmArg pcm = pcm_arg(audio, *sample_rate, "audio");
    clip.audio_path = "audio";
    a = io::Audio{pcm.sample_rate, std::vector<float>(pcm.data, pcm.data + pcm.size)};
  }
  if (a.sample_rate != eval::kBeatAudioRate) a = io::resample(a, eval::kBeatAudioRate);
  clip.audio = std::move(a.samples);
  motion::Motion storage;
  clip.motion_path = is_path(motion) ? path_of(motion) : "motion";
  clip.motion = motion_arg(motion, storage, "motion");
  if (!reference.is_none()) {
    clip.reference_path = is_path(reference) ? path_of(reference) : "reference";
    clip.reference = motion_arg(reference, storage, "reference");
  }
  eval::check_clip(clip, segment);
  return clip;
}

py::object json_to_python(const nlohmann::json& j) {
  return py::module_::import("json").attr("loads")(j.dump());
}

}  // namespace

void bind_eval(py::module_& m) {
  m.def(
      "evaluate",
      [](py::handle audio, py::handle motion, py::handle reference, std::optional<int> sample_rate,
         const std::string& segment, const std::vector<std::string>& joints, double to_cm,
         int boundaries) {
        const eval::ClipInput clip = clip_arg(audio, sample_rate, motion, reference, segment);
        eval::EvalOptions o;
        o.joints = joints;
        o.to_cm = to_cm;
        o.boundary_period = boundaries;
        nlohmann::json report;
        {
          py::gil_scoped_release unlocked;
          report = eval::evaluate_clip(clip, o).report;
        }
        return json_to_python(report);
      },
      py::arg("audio"), py::arg("motion"), py::arg("reference") = py::none(), py::kw_only(),
      py::arg("sample_rate") = py::none(), py::arg("segment") = "",
      py::arg("joints") = std::vector<std::string>{}, py::arg("to_cm") = 1.0,
      py::arg("boundaries") = 0,
      "Every metric of `casg eval` for one clip, as the dict its --json writes: BeatAlign (EMAGE, "
      "BEAT) with its "
      "controls and margin, FID_k / Div_k and motion statistics beside the reference. audio: a "
      "path, or PCM with "
      "sample_rate; motion, reference: BVH paths or casg.Motion; segment 'START:END' seconds; "
      "to_cm: the BVH unit in "
      "cm");

  m.def(
      "frechet_distance",
      [](py::handle a, py::handle b) {
        const Eigen::MatrixXd x = features_arg(a, "a"), y = features_arg(b, "b");
        if (x.cols() != y.cols())
          throw py::value_error("b: " + std::to_string(y.cols()) + " features where a has " +
                                std::to_string(x.cols()));
        py::gil_scoped_release unlocked;
        return eval::frechet_distance(eval::fit_gaussian(x, "a"), eval::fit_gaussian(y, "b"));
      },
      py::arg("a"), py::arg("b"),
      "Fréchet distance between the Gaussian fits of two [samples, features] sets (FID / FGD's "
      "formula)");

  m.def(
      "motion_stats",
      [](py::handle motion, const std::vector<std::string>& joints, double to_cm) {
        motion::Motion storage;
        const motion::Motion& mo = motion_arg(motion, storage, "motion");
        const std::string name = is_path(motion) ? path_of(motion) : "motion";
        eval::MotionStats s;
        {
          py::gil_scoped_release unlocked;
          const std::vector<int> idx = eval::find_joints(mo.skeleton, joints, name);
          s = eval::motion_stats(eval::track_of(mo), idx, to_cm);
        }
        py::dict d;
        d["speed"] = s.speed;
        d["jerk"] = s.jerk;
        d["root_drift"] = s.root_drift;
        d["frozen"] = s.frozen;
        d["frozen_longest"] = s.frozen_longest;
        d["l1div"] = s.l1div;
        return d;
      },
      py::arg("motion"), py::arg("joints") = std::vector<std::string>{}, py::arg("to_cm") = 1.0,
      "Speed (cm/s), jerk (cm/s^3), root drift (m), frozen fraction, longest frozen run (s) and L1 "
      "diversity of "
      "the joints (default: the upper body), as `casg eval` reports them");

  m.def(
      "gahr",
      [](const std::vector<double>& motion_beats, const std::vector<double>& onsets, double sigma) {
        return eval::gahr(motion_beats, onsets, sigma);
      },
      py::arg("motion_beats"), py::arg("onsets"), py::arg("sigma") = eval::kBeatSigma,
      "BeatAlign's core (PantoMatrix GAHR): mean over the onsets of exp(-d^2 / 2 sigma^2), d the "
      "distance (s) to "
      "the nearest motion beat");
}

}  // namespace casg::python
