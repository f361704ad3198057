#include "io/safetensors_writer.hpp"

#include <cstring>
#include <nlohmann/json.hpp>
#include <set>

#include "core/error.hpp"
#include "io/atomic_file.hpp"

namespace casg::io {

void SafetensorsWriter::add(const std::string& name, const std::vector<int64_t>& shape,
                            const std::vector<float>& data) {
  int64_t n = 1;
  for (int64_t d : shape) n *= d;
  check(n == static_cast<int64_t>(data.size()),
        "safetensors writer: tensor '" + name + "' has " + std::to_string(data.size()) +
            " values for a shape of " + std::to_string(n));
  add(name, shape, data.data());
}

void SafetensorsWriter::add(const std::string& name, const std::vector<int64_t>& shape,
                            const float* data) {
  check(!name.empty() && name != "__metadata__", "safetensors writer: invalid tensor name '" + name + "'");
  for (const auto& t : tensors_)
    check(t.name != name, "safetensors writer: tensor '" + name + "' added twice");
  int64_t n = 1;
  for (int64_t d : shape) {
    check(d >= 0, "safetensors writer: tensor '" + name + "' has a negative dimension");
    n *= d;
  }
  tensors_.push_back({name, shape, std::vector<float>(data, data + n)});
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
    const uint64_t bytes = t.data.size() * sizeof(float);
    header[t.name] = {{"dtype", "F32"}, {"shape", t.shape}, {"data_offsets", {offset, offset + bytes}}};
    offset += bytes;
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
    out.write(reinterpret_cast<const char*>(t.data.data()),
              static_cast<std::streamsize>(t.data.size() * sizeof(float)));
  file.commit();
}

}  // namespace casg::io
