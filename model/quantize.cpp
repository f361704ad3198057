#include "model/quantize.hpp"

#include <cmath>
#include <limits>
#include <memory>

#include "core/error.hpp"

namespace casg::model {

namespace {

bool ends_with(const std::string& s, const std::string& tail) {
  return s.size() >= tail.size() && s.compare(s.size() - tail.size(), tail.size(), tail) == 0;
}

std::string scale_name(const std::string& weight) { return weight + ".scale"; }

HostParam quantized_param(const QuantizedMatrix& q) {
  auto shared = std::make_shared<QuantizedMatrix>(q);
  return HostParam{{q.rows, q.cols}, dequantize(q), std::move(shared)};
}

}  // namespace

bool quantizable(const std::string& name, const HostParam& p) {
  // Attention's projections (in_proj_weight, out_proj.weight) run at many rows, never as GEMVs.
  const bool linear = ends_with(name, ".weight") && name.find("proj") == std::string::npos;
  const bool gru = name.find(".weight_ih_l") != std::string::npos ||
                   name.find(".weight_hh_l") != std::string::npos;
  return (linear || gru) && p.shape.size() == 2 && p.shape[1] >= 1;
}

int quantize_params(HostParams& params, WeightFormat format) {
  if (format == WeightFormat::f32) return 0;
  int count = 0;
  for (auto& [name, p] : params) {
    if (!quantizable(name, p)) continue;
    p = quantized_param(quantize(p.data.data(), p.shape[0], p.shape[1], format));
    ++count;
  }
  return count;
}

WeightFormat params_format(const HostParams& params) {
  for (const auto& [name, p] : params)
    if (p.quantized) return p.quantized->format;
  return WeightFormat::f32;
}

void convert_params(HostParams& params, WeightFormat format, const std::string& what) {
  const WeightFormat now = params_format(params);
  if (now == format) return;
  check(now == WeightFormat::f32, what + ": its weights are " + weight_format_name(now) + "; " +
                                      weight_format_name(format) +
                                      " weights come from the f32 model");
  quantize_params(params, format);
}

HostParam read_param(const io::WeightFile& file, const ParamSpec& spec) {
  const io::TensorView& t = file.get(spec.name);
  const HostParam shape_only{spec.shape, {}, nullptr};
  const bool packed =
      t.dtype == io::DType::I8 || (t.dtype == io::DType::F16 && quantizable(spec.name, shape_only));
  if (!packed) return HostParam{spec.shape, file.get_f32(spec.name, spec.shape), nullptr};
  const std::string what = file.path() + ": tensor '" + spec.name + "'";
  check(quantizable(spec.name, shape_only),
        what +
            " is I8, but only the weights the GEMV path streams "
            "are stored quantised (docs/MODEL.md)");
  check(t.shape == spec.shape, what + " has shape " + io::shape_string(t.shape) + ", expected " +
                                   io::shape_string(spec.shape));
  const int64_t rows = spec.shape[0], cols = spec.shape[1];
  const std::vector<uint8_t> values = file.get_bytes(spec.name);
  if (t.dtype == io::DType::F16)
    return quantized_param(
        from_stored(WeightFormat::f16, rows, cols, values.data(), nullptr, what));
  const std::string sname = scale_name(spec.name);
  check(file.has(sname), what + " is I8 (q8) but its scales, '" + sname + "', are missing");
  const std::vector<int64_t> sshape{rows, padded_cols(cols) / kQ8Block};
  const io::TensorView& s = file.get(sname);
  check(s.dtype == io::DType::F32 && s.shape == sshape,
        file.path() + ": tensor '" + sname + "' is " + io::dtype_name(s.dtype) + " " +
            io::shape_string(s.shape) + ", expected F32 " + io::shape_string(sshape));
  const std::vector<float> scales = file.get_f32(sname, sshape);
  return quantized_param(
      from_stored(WeightFormat::q8, rows, cols, values.data(), scales.data(), what));
}

double relative_error(const float* approx, const float* exact, size_t n) {
  double diff = 0, norm = 0;
  for (size_t i = 0; i < n; ++i) {
    diff += (double(approx[i]) - exact[i]) * (double(approx[i]) - exact[i]);
    norm += double(exact[i]) * exact[i];
  }
  if (norm == 0) return diff == 0 ? 0.0 : std::numeric_limits<double>::infinity();
  return std::sqrt(diff / norm);
}

int64_t stored_bytes(const QuantizedMatrix& q) {
  return q.rows * q.cols * (q.format == WeightFormat::f16 ? 2 : 1) + int64_t(q.scales.size()) * 4;
}

void write_param(io::SafetensorsWriter& w, const std::string& name, const HostParam& p) {
  if (!p.quantized) return w.add(name, p.shape, p.data);
  const QuantizedMatrix& q = *p.quantized;
  const bool f16 = q.format == WeightFormat::f16;
  w.add_bytes(name, f16 ? io::DType::F16 : io::DType::I8, p.shape, stored_values(q));
  if (!f16) w.add(scale_name(name), {q.rows, padded_cols(q.cols) / kQ8Block}, q.scales);
}

}  // namespace casg::model
