#include "io/safetensors.hpp"

#include <algorithm>
#include <cstring>
#include <nlohmann/json.hpp>

#include "core/error.hpp"
#include "io/json_value.hpp"

namespace casg::io {

static DType parse_dtype(const std::string& s, const std::string& where) {
  static const std::pair<const char*, DType> table[] = {
      {"F64", DType::F64},   {"F32", DType::F32},        {"F16", DType::F16},
      {"BF16", DType::BF16}, {"I64", DType::I64},        {"I32", DType::I32},
      {"I16", DType::I16},   {"I8", DType::I8},          {"U64", DType::U64},
      {"U32", DType::U32},   {"U16", DType::U16},        {"U8", DType::U8},
      {"BOOL", DType::Bool}, {"F8_E4M3", DType::F8E4M3}, {"F8_E5M2", DType::F8E5M2}};
  for (const auto& [name, t] : table)
    if (s == name) return t;
  fail(where + ": unknown dtype '" + s + "'");
}

TensorMap parse_safetensors(const MappedFile& file) {
  const std::string& fn = file.name();
  check(file.size() >= 8, fn + ": truncated safetensors file (" + std::to_string(file.size()) +
                              " bytes, no header length)");
  uint64_t header_len;
  std::memcpy(&header_len, file.data(), 8);
  check(header_len <= file.size() - 8, fn + ": bad safetensors header: length " +
                                           std::to_string(header_len) + " exceeds the file (" +
                                           std::to_string(file.size()) +
                                           " bytes; truncated or not safetensors)");
  nlohmann::json header;
  try {
    header = nlohmann::json::parse(file.data() + 8, file.data() + 8 + header_len);
  } catch (const nlohmann::json::exception& e) {
    fail(fn + ": bad safetensors header JSON: " + e.what());
  }
  check(header.is_object(), fn + ": bad safetensors header: not a JSON object");
  const uint8_t* base = file.data() + 8 + header_len;
  const uint64_t data_size = file.size() - 8 - header_len;
  TensorMap out;
  std::vector<std::pair<uint64_t, uint64_t>> ranges;  // each tensor's [begin, end) in the data
  for (const auto& [name, info] : header.items()) {
    if (name == "__metadata__") continue;
    const std::string where = fn + ": tensor '" + name + "'";
    try {
      TensorView t;
      t.dtype = parse_dtype(info.at("dtype").get<std::string>(), where);
      const nlohmann::json& shape = info.at("shape");
      check(shape.is_array(), where + ": shape is not a list");
      for (const auto& d : shape) t.shape.push_back(json_as<int64_t>(d, where + ": a dimension"));
      // Sizes checked against the data as they multiply: no shape can overflow nbytes().
      uint64_t elements = 1;
      for (int64_t d : t.shape) {
        check(d >= 0, where + ": negative dimension");
        check(d == 0 || elements <= data_size / uint64_t(d),
              where + ": shape " + shape_string(t.shape) + " is larger than the file's data");
        elements *= uint64_t(d);
      }
      const nlohmann::json& offsets = info.at("data_offsets");
      check(offsets.is_array() && offsets.size() == 2, where + ": bad data_offsets");
      const uint64_t off[2] = {json_as<uint64_t>(offsets[0], where + ": data_offsets"),
                               json_as<uint64_t>(offsets[1], where + ": data_offsets")};
      check(off[0] <= off[1], where + ": bad data_offsets");
      check(off[1] <= data_size, where + ": data_offsets [" + std::to_string(off[0]) + ", " +
                                     std::to_string(off[1]) + "] out of range (data is " +
                                     std::to_string(data_size) + " bytes; file truncated?)");
      t.strides = contiguous_strides(t.shape);
      check(off[1] - off[0] == t.nbytes(), where + ": " + std::to_string(off[1] - off[0]) +
                                               " bytes for shape " + shape_string(t.shape) + " " +
                                               dtype_name(t.dtype) + " (needs " +
                                               std::to_string(t.nbytes()) + ")");
      t.data = base + off[0];
      out.emplace(name, std::move(t));
      if (off[1] > off[0]) ranges.emplace_back(off[0], off[1]);
    } catch (const nlohmann::json::exception& e) {
      fail(where + ": bad header entry: " + e.what());
    }
  }
  // The format's rule (huggingface/safetensors validates it too): tensors do not overlap, so no
  // two names alias the same bytes.
  std::sort(ranges.begin(), ranges.end());
  for (size_t i = 1; i < ranges.size(); ++i)
    check(ranges[i].first >= ranges[i - 1].second,
          fn + ": bad safetensors header: two tensors overlap at byte " +
              std::to_string(ranges[i].first));
  return out;
}

}  // namespace casg::io
