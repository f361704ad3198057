#include "train/checkpoint.hpp"

#include <cmath>

#include "core/error.hpp"
#include "io/json_value.hpp"
#include "io/safetensors_writer.hpp"
#include "io/weights.hpp"

namespace casg::train {

namespace {
constexpr const char* kStateName = "train.state_json";
}

void save_checkpoint(const std::filesystem::path& path, const Checkpoint& c) {
  io::SafetensorsWriter w;
  w.metadata("format", "casg-checkpoint");
  const std::string s = c.state.dump();
  std::vector<float> bytes(s.size());
  for (size_t i = 0; i < s.size(); ++i) bytes[i] = float(static_cast<unsigned char>(s[i]));
  w.add(kStateName, {int64_t(bytes.size())}, bytes);
  for (const auto& [name, t] : c.tensors) w.add(name, t.shape, t.data);
  w.write(path);  // AtomicFile: temp + rename
}

Checkpoint load_checkpoint(const std::filesystem::path& path) {
  check(std::filesystem::exists(path), path.string() + ": no checkpoint there");
  io::WeightFile f(path);
  check(f.has(kStateName),
        path.string() + ": not a casg training checkpoint (no " + kStateName + ")");
  Checkpoint c;
  const std::vector<float> bytes = f.get_f32(kStateName);
  std::string s(bytes.size(), '\0');
  for (size_t i = 0; i < bytes.size(); ++i) {
    // One byte per float, as save_checkpoint writes them: anything else is damage (and would
    // be undefined behaviour to convert).
    check(bytes[i] >= 0.0f && bytes[i] <= 255.0f && bytes[i] == std::floor(bytes[i]),
          path.string() + ": damaged training state: byte " + std::to_string(i) + " is not 0-255");
    s[i] = char(static_cast<unsigned char>(bytes[i]));
  }
  try {
    c.state = nlohmann::json::parse(s);
  } catch (const nlohmann::json::exception& e) {
    fail(path.string() + ": damaged training state: " + e.what());
  }
  check(c.state.is_object(), path.string() + ": damaged training state: not a JSON object");
  for (const std::string& n : f.names()) {
    if (n == kStateName) continue;
    // get_f32 refuses a NaN weight or Adam moment, which would train on into a model of NaN.
    c.tensors[n] = model::HostParam{f.get(n).shape, f.get_f32(n)};
  }
  return c;
}

int64_t state_position(const Checkpoint& c, const char* key, const std::string& who) {
  return io::json_as<int64_t>(c.state.at(key), who + ": the checkpoint's " + key);
}

}  // namespace casg::train
