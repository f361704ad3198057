#pragma once
// The C API's inputs made C++: options checked and converted, a style clip read, PCM checked.
#include <memory>
#include <string>
#include <vector>

#include "capi/handles.hpp"
#include "model/pipeline.hpp"
#include "motion/bvh.hpp"

namespace casg::capi {

// casg_options (NULL: the defaults) as GenerateOptions; bad values are CASG_ERROR_INVALID_ARGUMENT
// naming fn and the field.
model::GenerateOptions generate_options(const casg_options* o, const char* fn);

// The clip at path on the model's skeleton (NULL path: none); CASG_ERROR_NOT_FOUND or
// CASG_ERROR_BAD_STYLE naming the file.
std::unique_ptr<motion::Motion> load_style(const model::Session& s, const char* path);

// n items of item_bytes each fit the input limit (io::max_input_bytes, CASG_MAX_INPUT_BYTES):
// an absurd size is refused before any of it is read; `unit` names the items in the message.
void check_input_size(size_t n, size_t item_bytes, const std::string& what, const char* unit);

// n samples of finite PCM (samples may be NULL only when n is 0), named `what` in messages; for
// a whole clip (`whole`), long enough for a generation (CASG_ERROR_BAD_AUDIO).
void check_pcm(const model::Session& s, const float* samples, size_t n, const std::string& what,
               bool whole);

// A clip of caller PCM as generation takes it: loudness-normalised when the model's config says
// so, by the rule the CLI applies to every decoded file (model::prepare_model_audio).
std::vector<float> model_pcm(const model::Session& s, const float* samples, size_t n);

}  // namespace casg::capi
