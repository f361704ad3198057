#pragma once
// A PCM argument: mono float32 samples at a rate, read in place when the array is C-contiguous
// float32 (docs/PYTHON.md "No copies"), checked as load_audio checks a file's samples.
#include <pybind11/numpy.h>

#include <string>

namespace casg::python {

struct PcmArg {
  pybind11::array_t<float, pybind11::array::c_style> array;  // keeps the samples alive
  const float* data = nullptr;
  size_t size = 0;
  int sample_rate = 0;
};

// Errors name `what`: not 1-D, empty, a rate outside the audio range, a sample not finite.
PcmArg pcm_arg(pybind11::handle pcm, int sample_rate, const std::string& what);

}  // namespace casg::python
