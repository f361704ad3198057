// casg.Model: a model directory loaded onto a device, generating motion from PCM.
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <memory>
#include <mutex>
#include <optional>

#include "core/error.hpp"
#include "model/pipeline.hpp"
#include "model/session.hpp"
#include "python/src/arrays.hpp"
#include "python/src/bindings.hpp"
#include "python/src/errors.hpp"
#include "python/src/motion_arg.hpp"
#include "python/src/pcm_arg.hpp"

namespace casg::python {

namespace {

// Vulkan models share one device and its queue: their generations take turns.
std::mutex& vulkan_queue() {
  static std::mutex m;
  return m;
}

class Model {
 public:
  // The caller has checked that the paths exist (load() below). `wavlm`: the WavLM directory of
  // a model with that branch ("": its config's wavlm.path), as casg generate --wavlm.
  Model(const std::filesystem::path& dir, const std::string& device, const std::string& wavlm)
      : device_(device), backend_(model::backend_named(device, "device")) {
    py::gil_scoped_release unlocked;
    model::CasgModel cm = model::load_model(dir);
    check(wavlm.empty() || cm.config.has_wavlm(),
          "wavlm: " + dir.string() + " has no WavLM branch (config wavlm.path is empty)");
    std::lock_guard lock(queue());
    // On Vulkan, CASG_DEVICE picks the device, as in the CLI.
    session_ =
        std::make_unique<model::Session>(std::move(cm), model::make_context(backend_), wavlm);
  }

  const model::ModelConfig& config() const { return session_->config(); }
  const std::string& device() const { return device_; }
  const std::filesystem::path& dir() const { return session_->model().dir; }

  py::array_t<float> generate(py::handle pcm, int sample_rate, py::handle style, uint64_t seed,
                              float temperature, bool sem, std::optional<float> sem_weight) {
    const PcmArg a = pcm_arg(pcm, sample_rate, "pcm");
    if (!(temperature >= 0 && temperature <= model::kMaxTemperature))
      throw py::value_error("temperature: must be 0-10");
    if (sem_weight && !(*sem_weight >= 0 && *sem_weight <= 1))
      throw py::value_error("sem_weight: must be in [0, 1]");
    motion::Motion style_storage;
    const motion::Motion* style_motion =
        style.is_none() ? nullptr : &motion_arg(style, style_storage, "style");
    model::GenerateOptions opt;
    opt.sem = sem;
    opt.sem_weight = sem_weight.value_or(-1.0f);
    opt.temperature = temperature;
    opt.seed = seed;
    std::vector<model::GeneratedMotion> out;
    {
      py::gil_scoped_release unlocked;
      // The one copy: the pipeline owns its samples (and resamples them to the model's rate).
      io::Audio audio{a.sample_rate, std::vector<float>(a.data, a.data + a.size)};
      audio = model::prepare_model_audio(std::move(audio), config(), "pcm");
      std::lock_guard lock(queue());
      out = session_->generate({{std::move(audio.samples), style_motion, "pcm"}}, opt);
    }
    const py::ssize_t frames = out[0].frames, dims = config().prediction_dims();
    return owning_array(std::move(out[0].rows), {frames, dims});
  }

  py::array_t<float> audio_features(py::handle pcm, int sample_rate) const {
    const PcmArg a = pcm_arg(pcm, sample_rate, "pcm");
    std::vector<float> rows;
    {
      py::gil_scoped_release unlocked;
      io::Audio audio{a.sample_rate, std::vector<float>(a.data, a.data + a.size)};
      audio = model::prepare_model_audio(std::move(audio), config(), "pcm");
      rows = model::audio_features(audio.samples, config());
    }
    const py::ssize_t F = config().mel_features(), T = py::ssize_t(rows.size()) / F;
    return owning_array(std::move(rows), {T, F});
  }

  motion::Motion to_bvh(py::handle frames) const {
    auto f = contiguous<float>(frames, "frames", 2);
    const int dims = config().prediction_dims();
    if (f.shape(1) != dims)
      throw py::value_error("frames: " + std::to_string(f.shape(1)) +
                            " values a frame, the model's prediction layout has " +
                            std::to_string(dims));
    if (f.shape(0) == 0) throw py::value_error("frames: no frames (a BVH needs a frame)");
    check_finite(f.data(), size_t(f.size()), size_t(dims), "frames");
    model::GeneratedMotion g;
    g.frames = f.shape(0);
    g.rows.assign(f.data(), f.data() + f.size());
    py::gil_scoped_release unlocked;
    return model::to_bvh(session_->model(), g);
  }

  motion::Motion skeleton() const {
    motion::Motion m;
    const model::CasgModel& cm = session_->model();
    m.skeleton = cm.skeleton;
    m.frame_time = cm.bvh_frame_time;
    m.frames = 1;
    m.values = cm.rest_pose;
    return m;
  }

 private:
  // CPU models run on the caller's thread; only one generation per model at a time (its
  // workspaces are the model's).
  std::mutex& queue() { return backend_ == Backend::cpu ? own_ : vulkan_queue(); }

  std::string device_;
  Backend backend_;
  std::unique_ptr<model::Session> session_;
  std::mutex own_;
};

// A missing path is a FileNotFoundError before any device starts; an untrained model warns, as
// `casg generate` does.
std::unique_ptr<Model> load(const std::filesystem::path& dir, const std::string& device,
                            const std::optional<std::filesystem::path>& wavlm) {
  require_exists(dir.string());
  if (wavlm) require_exists(wavlm->string());
  auto m = std::make_unique<Model>(dir, device, wavlm ? wavlm->string() : "");
  const std::string untrained =
      dir.string() + " is untrained (seeded random weights from casg init): the motion is noise";
  // -W error turns the warning into an exception.
  if (!m->config().trained && PyErr_WarnEx(PyExc_UserWarning, untrained.c_str(), 1) < 0)
    throw py::error_already_set();
  return m;
}

}  // namespace

void bind_model(py::module_& m) {
  py::class_<Model>(m, "Model", "A casg model directory loaded onto a device (vulkan or cpu).")
      .def(py::init(&load), py::arg("path"), py::arg("device") = "vulkan", py::kw_only(),
           py::arg("wavlm") = py::none(),
           "Load a model directory (config.json, model.safetensors, skeleton.bvh); device 'vulkan' "
           "(CASG_DEVICE "
           "picks which) or 'cpu'; wavlm: the WavLM directory of a model with that branch "
           "(default: its config's "
           "wavlm.path)")
      .def_property_readonly("path", &Model::dir)
      .def_property_readonly("device", &Model::device)
      .def_property_readonly("sample_rate", [](const Model& x) { return x.config().sample_rate; })
      .def_property_readonly("fps", [](const Model& x) { return x.config().fps; })
      .def_property_readonly(
          "dims", [](const Model& x) { return x.config().prediction_dims(); },
          "Floats a generated frame (the prediction layout, docs/MOTION.md)")
      .def_property_readonly("joints", [](const Model& x) { return x.config().joints; })
      .def_property_readonly("trained", [](const Model& x) { return x.config().trained; })
      .def_property_readonly(
          "config",
          [](const Model& x) {
            return py::module_::import("json").attr("loads")(model::config_json(x.config()));
          })
      .def_property_readonly("skeleton", &Model::skeleton,
                             "The output skeleton, one frame: the rest pose")
      .def("generate", &Model::generate, py::arg("pcm"), py::arg("sample_rate"),
           py::arg("style") = py::none(), py::arg("seed") = 0, py::kw_only(),
           py::arg("temperature") = 0.0f, py::arg("sem") = true, py::arg("sem_weight") = py::none(),
           "Motion frames for mono PCM: float32 [frames, dims] in the prediction layout (raw "
           "units, integrated "
           "root). Resampled to the model's rate when sample_rate differs; style: a BVH path or "
           "casg.Motion on the "
           "model's skeleton (None: the model's default style); seed: the sampling noise's seed; "
           "temperature (0-10): of the style (with a style clip), a token head's codes and an mdn "
           "head's frames (0: "
           "the most likely). "
           "pcm: any 1-D array of an integer or float dtype (converted to C-contiguous float32 "
           "once; float32 C-contiguous is read in place), finite; complex, bool, object and "
           "string arrays are refused (TypeError), as are arrays beyond CASG_MAX_INPUT_BYTES. "
           "Releases the GIL.")
      .def("audio_features", &Model::audio_features, py::arg("pcm"), py::arg("sample_rate"),
           "The generator's audio front end: float32 [frames, n_mels + 1], log-mel and log energy "
           "at the motion rate "
           "(before the model's standardisation), from PCM prepared as generate() prepares it")
      .def("to_bvh", &Model::to_bvh, py::arg("frames"),
           "A casg.Motion on the model's skeleton at the model's frame rate from generated frames "
           "(a 2-D array [frames, dims] of real numbers, converted to float32 as generate()'s pcm "
           "is; at least one frame; every value finite)")
      .def("__repr__", [](const Model& x) {
        return "<casg.Model " + x.dir().string() + " on " + x.device() + ", " +
               std::to_string(x.config().joints) + " joints>";
      });
}

}  // namespace casg::python
