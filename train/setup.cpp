#include "train/setup.hpp"

#include "core/error.hpp"
#include "model/quantize.hpp"
#include "model/statistics.hpp"
#include "motion/bvh.hpp"

namespace casg::train {

model::CasgModel init_model_for_cache(const Cache& cache, model::ModelConfig c, bool with_wavlm,
                                      uint64_t seed) {
  c.fps = cache.fps;
  if (with_wavlm) attach_cache_wavlm(cache, c);
  const motion::Motion sk = motion::read_bvh(cache.dir / "skeleton.bvh");
  model::CasgModel m = model::init_model(c, sk, seed);
  // Statistics from the whole training split.
  model::ModelStatistics st;
  st.in_mean = cache.in_stats.mean;
  st.in_std = cache.in_stats.std;
  st.out_mean = cache.out_stats.mean;
  st.out_std = cache.out_stats.std;
  if (m.config.normalize_audio) {
    const motion::NormStats audio = audio_statistics(cache);
    st.audio_mean = audio.mean;
    st.audio_std = audio.std;
  }
  model::write_statistics(m.params, m.config, st);
  return m;
}

model::CasgModel load_model_to_train(const std::filesystem::path& dir) {
  model::CasgModel m = model::load_model(dir);
  const WeightFormat format = model::params_format(m.params);
  check(format == WeightFormat::f32, dir.string() + ": its weights are " +
                                         weight_format_name(format) +
                                         " (casg quantize); train the f32 model it came from");
  return m;
}

}  // namespace casg::train
