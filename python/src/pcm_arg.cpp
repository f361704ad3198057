#include "python/src/pcm_arg.hpp"

#include "io/audio.hpp"
#include "python/src/arrays.hpp"

namespace casg::python {

PcmArg pcm_arg(py::handle pcm, int sample_rate, const std::string& what) {
  PcmArg a;
  a.array = contiguous<float>(pcm, what, 1);
  a.data = a.array.data();
  a.size = size_t(a.array.size());
  a.sample_rate = sample_rate;
  if (a.size == 0) throw py::value_error(what + ": the audio is empty");
  io::check_sample_rate(sample_rate, what);
  io::check_finite_samples(a.data, a.size, sample_rate, what);
  return a;
}

}  // namespace casg::python
