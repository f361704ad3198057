#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "core/error.hpp"
#include "io/safetensors_writer.hpp"
#include "train/checkpoint.hpp"

namespace fs = std::filesystem;
using namespace casg;

TEST(Checkpoint, RoundTripIgnoresStaleTempAndRejectsTornFile) {
  const fs::path d = fs::temp_directory_path() / ("casg_ckpt_test_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  train::Checkpoint c;
  c.tensors["a.weight"] = {{2, 3}, {1, 2, 3, 4, 5, 6.5f}};
  c.tensors["adam.a.weight.m"] = {{6}, {0, 1e-9f, -3, 4, 5, 6}};
  c.state = {{"iteration", 42}, {"rng", "123 456 789"}, {"unused", {1, 2, 3}}};
  const fs::path p = d / "train.ckpt";
  train::save_checkpoint(p, c);
  // A temp file left by a writer killed mid-write (kill -9) does not disturb loading.
  std::ofstream(p.string() + ".tmp.99999") << "half a checkpoint";
  const train::Checkpoint r = train::load_checkpoint(p);
  EXPECT_EQ(r.state, c.state);
  ASSERT_EQ(r.tensors.size(), 2u);
  EXPECT_EQ(r.tensors.at("a.weight").data, c.tensors.at("a.weight").data);
  EXPECT_EQ(r.tensors.at("a.weight").shape, (std::vector<int64_t>{2, 3}));
  EXPECT_EQ(r.tensors.at("adam.a.weight.m").data, c.tensors.at("adam.a.weight.m").data);
  // Overwriting keeps the file whole; a torn file is an error naming it.
  c.state["iteration"] = 43;
  train::save_checkpoint(p, c);
  EXPECT_EQ(train::load_checkpoint(p).state["iteration"], 43);
  {
    std::ifstream in(p, std::ios::binary);
    std::string s((std::istreambuf_iterator<char>(in)), {});
    std::ofstream(d / "torn.ckpt", std::ios::binary) << s.substr(0, s.size() / 2);
  }
  try {
    train::load_checkpoint(d / "torn.ckpt");
    FAIL() << "torn checkpoint loaded";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("torn.ckpt"), std::string::npos) << e.what();
  }
  EXPECT_THROW(train::load_checkpoint(d / "missing.ckpt"), Error);
  fs::remove_all(d);
}

// Found by fuzz_checkpoint: a state byte stored as -114 (or 3.5) was converted to char with
// undefined behaviour; a state that is JSON but not an object failed later as a bare
// nlohmann exception. Both are damage, named with the file.
TEST(Checkpoint, DamagedStateBytesAreRefused) {
  const fs::path d = fs::temp_directory_path() / ("casg_ckpt_state_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  auto error_of = [&](const std::vector<float>& state) {
    io::SafetensorsWriter w;
    w.add("train.state_json", {int64_t(state.size())}, state);
    w.write(d / "bad.ckpt");
    try {
      train::load_checkpoint(d / "bad.ckpt");
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  const std::string where = (d / "bad.ckpt").string() + ": damaged training state: ";
  EXPECT_NE(error_of({'{', -114, '}'}).find(where + "byte 1 is not 0-255"), std::string::npos);
  EXPECT_NE(error_of({'{', 3.5f, '}'}).find(where + "byte 1 is not 0-255"), std::string::npos);
  EXPECT_NE(error_of({'2'}).find(where + "not a JSON object"), std::string::npos);
  fs::remove_all(d);
}
