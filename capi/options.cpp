#include "capi/options.hpp"

#include <cmath>
#include <filesystem>

#include "capi/status.hpp"
#include "io/atomic_file.hpp"
#include "io/audio.hpp"
#include "model/audio_encoder.hpp"
#include "model/pipeline.hpp"

namespace casg::capi {

model::GenerateOptions generate_options(const casg_options* o, const char* fn) {
  const casg_options d = o ? *o : casg_default_options();
  const std::string at = std::string(fn) + ": options->";
  require(d.temperature >= 0 && d.temperature <= model::kMaxTemperature,
          CASG_ERROR_INVALID_ARGUMENT,
          at + "temperature is " + std::to_string(d.temperature) + " (must be 0-10)");
  require(d.sem == 0 || d.sem == 1, CASG_ERROR_INVALID_ARGUMENT,
          at + "sem is " + std::to_string(d.sem) + " (0 or 1)");
  require(!std::isnan(d.sem_weight) && d.sem_weight <= 1, CASG_ERROR_INVALID_ARGUMENT,
          at + "sem_weight is " + std::to_string(d.sem_weight) +
              " (0-1, or < 0 for the model's sem.weight)");
  model::GenerateOptions g;
  g.seed = d.seed;
  g.temperature = d.temperature;
  g.sem = d.sem == 1;
  g.sem_weight = d.sem_weight;
  return g;
}

std::unique_ptr<motion::Motion> load_style(const model::Session& s, const char* path) {
  if (!path) return nullptr;
  require(std::filesystem::exists(path), CASG_ERROR_NOT_FOUND,
          std::string(path) + ": no such style BVH");
  return as_status(CASG_ERROR_BAD_STYLE, [&] {
    auto m = std::make_unique<motion::Motion>(motion::read_bvh(path));
    model::check_same_skeleton(s.model(), m->skeleton, path);
    return m;
  });
}

void check_input_size(size_t n, size_t item_bytes, const std::string& what, const char* unit) {
  // Compared as a count, so that a size whose bytes overflow size_t is refused too.
  const uint64_t limit = io::max_input_bytes();
  require(n <= limit / item_bytes, CASG_ERROR_INVALID_ARGUMENT,
          what + ": " + std::to_string(n) + " " + unit + " is more than the input limit of " +
              std::to_string(limit) + " bytes (CASG_MAX_INPUT_BYTES raises it)");
}

void check_pcm(const model::Session& s, const float* samples, size_t n, const std::string& what,
               bool whole) {
  require(samples || n == 0, CASG_ERROR_INVALID_ARGUMENT,
          what + " is NULL with " + std::to_string(n) + " samples");
  check_input_size(n, sizeof(float), what, "samples");
  // io::load_audio's rule for a sample (finite, within +-1000); the message is built only for
  // the sample at fault.
  for (size_t i = 0; i < n; ++i)
    if (!io::usable_sample(samples[i]))
      fail_with(CASG_ERROR_INVALID_ARGUMENT,
                what + "[" + std::to_string(i) + "] " + io::unusable_sample(samples[i]));
  if (whole)
    as_status(CASG_ERROR_BAD_AUDIO, [&] { model::check_audio_length(n, s.config(), what); });
}

std::vector<float> model_pcm(const model::Session& s, const float* samples, size_t n) {
  io::Audio a{s.config().sample_rate, std::vector<float>(samples, samples + n)};
  return as_status(CASG_ERROR_BAD_AUDIO, [&] {
    return model::prepare_model_audio(std::move(a), s.config(), "samples").samples;
  });
}

}  // namespace casg::capi

extern "C" casg_options casg_default_options(void) {
  casg_options o;
  o.seed = 0;
  o.temperature = 0;
  o.sem = 1;
  o.sem_weight = -1;
  o.style_bvh = nullptr;
  return o;
}
