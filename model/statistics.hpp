#pragma once
// What a model learns from data rather than by gradient: the normalisation statistics of its
// input poses (encoder layout) and of its predictions (prediction layout), of the audio front
// end's rows (only where the config normalises audio), and the default style (the mean z over
// the training windows, train/gen_trainer). One list names them (statistics.cpp).
#include <string>
#include <vector>

#include "model/config.hpp"
#include "model/params.hpp"
#include "model/weights_init.hpp"

namespace casg::model {

struct ModelStatistics {
  std::vector<float> in_mean, in_std;        // [Dp]
  std::vector<float> out_mean, out_std;      // [Dpred]
  std::vector<float> audio_mean, audio_std;  // [mel_features], or empty
  std::vector<float> default_style;          // [style_dim]
  // in_mean | in_std | out_mean | out_std: the generator's feedback constants (kernels/ar_feedback)
  std::vector<float> feedback_constants() const;
};

void visit_statistics(ParamVisitor& v, const ModelConfig& c, ModelStatistics& s);
ModelStatistics read_statistics(const HostParams& p, const ModelConfig& c);
// Every standard deviation positive and finite, or an error naming `what` and the tensor.
void check_statistics(const HostParams& p, const ModelConfig& c, const std::string& what);
// Every non-empty field into p (a size that is not the config's is an error naming the tensor).
void write_statistics(HostParams& p, const ModelConfig& c, const ModelStatistics& s);

}  // namespace casg::model
