#include "io/safetensors_writer.hpp"

#include <cstring>
#include <nlohmann/json.hpp>

#include "core/error.hpp"
#include "io/atomic_file.hpp"

namespace casg::io {

void SafetensorsWriter::add(const std::string& name, const std::vector<int64_t>& shape,
                            const std::vector<float>& data) {
  int64_t n = 1;
  for (int64_t d : shape) n *= d;
  check(n == static_cast<int64_t>(data.size()), "safetensors writer: tensor '" + name + "' has " +
                                                    std::to_string(data.size()) +
                                                    " values for a shape of " + std::to_string(n));
  add(name, shape, data.data());
}

void SafetensorsWriter::add(const std::string& name, const std::vector<int64_t>& shape,
                            const float* data) {
  int64_t n = 1;
  for (int64_t d : shape) n *= std::max<int64_t>(d, 0);
  std::vector<uint8_t> bytes(static_cast<size_t>(n) * sizeof(float));
  if (n) std::memcpy(bytes.data(), data, bytes.size());
  add_bytes(name, DType::F32, shape, std::move(bytes));
}

void SafetensorsWriter::add_bytes(const std::string& name, DType dtype,
                                  const std::vector<int64_t>& shape, std::vector<uint8_t> bytes) {
  check(!name.empty() && name != "__metadata__",
        "safetensors writer: invalid tensor name '" + name + "'");
  for (const auto& t : tensors_)
    check(t.name != name, "safetensors writer: tensor '" + name + "' added twice");
  int64_t n = 1;
  for (int64_t d : shape) {
    check(d >= 0, "safetensors writer: tensor '" + name + "' has a negative dimension");
    n *= d;
  }
  check(bytes.size() == static_cast<size_t>(n) * dtype_size(dtype),
        "safetensors writer: tensor '" + name + "' has " + std::to_string(bytes.size()) +
            " bytes for " + std::to_string(n) + " " + dtype_name(dtype) + " values");
  tensors_.push_back({name, dtype, shape, std::move(bytes)});
}

void SafetensorsWriter::write(const std::filesystem::path& path) const {
  nlohmann::ordered_json header = nlohmann::ordered_json::object();
  if (!meta_.empty()) {
    nlohmann::ordered_json m = nlohmann::ordered_json::object();
    for (const auto& [k, v] : meta_) m[k] = v;
    header["__metadata__"] = m;
  }
  uint64_t offset = 0;
  for (const auto& t : tensors_) {
    header[t.name] = {{"dtype", dtype_name(t.dtype)},
                      {"shape", t.shape},
                      {"data_offsets", {offset, offset + t.bytes.size()}}};
    offset += t.bytes.size();
  }
  std::string h = header.dump();
  h.append((8 - h.size() % 8) % 8, ' ');
  const uint64_t n = h.size();
  char len[8];
  for (int i = 0; i < 8; ++i) len[i] = static_cast<char>((n >> (8 * i)) & 0xff);  // little-endian
  AtomicFile file(path);
  auto& out = file.stream();
  out.write(len, 8);
  out.write(h.data(), static_cast<std::streamsize>(h.size()));
  for (const auto& t : tensors_)
    out.write(reinterpret_cast<const char*>(t.bytes.data()),
              static_cast<std::streamsize>(t.bytes.size()));
  file.commit();
}

}  // namespace casg::io
