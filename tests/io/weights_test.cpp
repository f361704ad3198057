// safetensors and PyTorch zip checkpoints written by tools/make_weight_fixtures.py (torch.save
// from Debian's python3-torch) must load to the same tensors; damaged files must fail clearly.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstring>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <utility>

#include "core/error.hpp"
#include "io/atomic_file.hpp"
#include "io/safetensors.hpp"
#include "io/safetensors_writer.hpp"
#include "io/weights.hpp"
#include "tests/error_of.hpp"

using namespace casg::io;
using casg::test::error_of;

namespace {

const std::string kDir = std::string(CASG_TEST_DATA) + "/weights/";

std::string temp(const std::string& name) {
  return (std::filesystem::temp_directory_path() /
          ("casg_w_" + std::to_string(::getpid()) + "_" + name))
      .string();
}

std::string safetensors_bytes(const std::string& header, const std::string& data) {
  std::string b(8, '\0');
  const uint64_t n = header.size();
  std::memcpy(b.data(), &n, 8);
  return b + header + data;
}

void check_fixture(const WeightFile& w, const std::string& prefix) {
  const auto expected = nlohmann::json::parse(read_file(kDir + "expected.json"));
  for (const auto& [name, e] : expected.items()) {
    SCOPED_TRACE(w.path() + " " + name);
    ASSERT_TRUE(w.has(prefix + name));
    const TensorView& t = w.get(prefix + name);
    EXPECT_EQ(t.shape, e["shape"].get<std::vector<int64_t>>());
    EXPECT_STREQ(dtype_name(t.dtype), e["dtype"].get<std::string>().c_str());
    const auto want = e["values"].get<std::vector<double>>();
    if (t.dtype == DType::I64) {
      std::vector<int64_t> want_i(want.begin(), want.end());
      EXPECT_EQ(w.get_i64(prefix + name), want_i);
    } else {
      const std::vector<float> got = w.get_f32(prefix + name, t.shape);
      ASSERT_EQ(got.size(), want.size());
      for (size_t i = 0; i < got.size(); ++i) EXPECT_EQ(got[i], float(want[i])) << i;
    }
  }
}

}  // namespace

TEST(Weights, SafetensorsAndTorchZipAgree) {
  const WeightFile st(kDir + "fixture.safetensors"), pt(kDir + "fixture.pt");
  EXPECT_EQ(st.names(), pt.names());
  check_fixture(st, "");
  check_fixture(pt, "");
  // torch keeps the views as views: transposed strides and an offset into a shared storage.
  EXPECT_FALSE(pt.get("transposed").contiguous());
  EXPECT_EQ(pt.get("transposed").strides, (std::vector<int64_t>{1, 3}));
  EXPECT_TRUE(st.get("transposed").contiguous());
  for (const auto& n : st.names()) EXPECT_EQ(st.get_bytes(n), pt.get_bytes(n)) << n;
}

TEST(Weights, NestedCheckpointIsFlattened) {
  const WeightFile pt(kDir + "nested.pt");
  check_fixture(pt, "model.");
  EXPECT_FALSE(pt.has("epoch"));  // non-tensor values are skipped
}

TEST(Weights, MissingAndMisShapedTensorsNameFileAndTensor) {
  const WeightFile w(kDir + "fixture.safetensors");
  std::string msg = error_of([&] { w.require({"linear.weight", "enc.a", "enc.b"}); });
  EXPECT_NE(msg.find("fixture.safetensors"), std::string::npos) << msg;
  EXPECT_NE(msg.find("2 tensors missing: enc.a, enc.b"), std::string::npos) << msg;
  msg = error_of([&] { w.get_f32("linear.weight", {4, 3}); });
  EXPECT_NE(msg.find("'linear.weight' has shape [3, 4], expected [4, 3]"), std::string::npos)
      << msg;
  msg = error_of([&] { w.get("nope"); });
  EXPECT_NE(msg.find("no tensor 'nope'"), std::string::npos) << msg;
  msg = error_of([&] { w.get_i64("half"); });
  EXPECT_NE(msg.find("not an integer"), std::string::npos) << msg;
}

TEST(Weights, DamagedSafetensors) {
  const std::string p = temp("bad.safetensors");
  const auto expect_error = [&](const std::string& bytes, const std::string& part) {
    write_file_atomic(p, bytes);
    const std::string msg = error_of([&] { WeightFile w(p); });
    EXPECT_NE(msg.find(p), std::string::npos) << msg;
    EXPECT_NE(msg.find(part), std::string::npos) << msg;
  };
  expect_error("abc", "truncated");
  expect_error(std::string("\x64\0\0\0\0\0\0\0{}", 10), "length 100 exceeds the file");
  expect_error(safetensors_bytes("{\"a\": [", ""), "header JSON");
  // Headers over the four data bytes "abcd", each with the part of the message it must give.
  const std::pair<std::string, std::string> kBadHeaders[] = {
      {R"({"w":{"dtype":"Q7","shape":[1],"data_offsets":[0,4]}})",
       "tensor 'w': unknown dtype 'Q7'"},
      {R"({"w":{"dtype":"F32","shape":[2],"data_offsets":[0,8]}})",
       "tensor 'w': data_offsets [0, 8] out of range"},
      {R"({"w":{"dtype":"F32","shape":[3],"data_offsets":[0,4]}})",
       "tensor 'w': 4 bytes for shape [3] F32"},
      // Found by fuzz_checkpoint: a float offset (3.6e90) reached uint64_t by nlohmann's undefined
      // cast; offsets and dimensions must be integers.
      {R"({"w":{"dtype":"F32","shape":[1],"data_offsets":[0,3.6e90]}})",
       "tensor 'w': data_offsets must be an integer, got 3.6e+90"},
      {R"({"w":{"dtype":"F32","shape":[1.5],"data_offsets":[0,4]}})",
       "tensor 'w': a dimension must be an integer, got 1.5"},
      {R"({"w":{"dtype":"F32","data_offsets":[0,4]}})", "tensor 'w': bad header entry"},
      // Two names over the same bytes; a shape whose byte count overflows 64 bits.
      {R"({"a":{"dtype":"F32","shape":[1],"data_offsets":[0,4]},)"
       R"("b":{"dtype":"F32","shape":[1],"data_offsets":[0,4]}})",
       "two tensors overlap at byte 0"},
      {R"({"w":{"dtype":"F32","shape":[4611686018427387905,4],"data_offsets":[0,4]}})",
       "tensor 'w': shape [4611686018427387905, 4] is larger than the file's data"},
  };
  for (const auto& [header, part] : kBadHeaders)
    expect_error(safetensors_bytes(header, "abcd"), part);
  // An F32 tensor relabelled I32 is not read as weights.
  write_file_atomic(
      p, safetensors_bytes(R"({"w":{"dtype":"I32","shape":[1],"data_offsets":[0,4]}})", "abcd"));
  const std::string relabelled = error_of([&] { WeightFile(p).get_f32("w"); });
  EXPECT_NE(relabelled.find("tensor 'w' is I32, not a floating-point tensor"), std::string::npos)
      << relabelled;
  // A truncated copy of the real fixture.
  const std::string whole = read_file(kDir + "fixture.safetensors");
  expect_error(whole.substr(0, whole.size() - 10), "out of range");
  std::filesystem::remove(p);
}

TEST(Weights, DamagedTorchCheckpoints) {
  const std::string p = temp("bad.pt");
  const std::string whole = read_file(kDir + "fixture.pt");
  for (size_t cut : {whole.size() - 30, whole.size() / 2, size_t(100)}) {
    write_file_atomic(p, whole.substr(0, cut));
    const std::string msg = error_of([&] { WeightFile w(p); });
    EXPECT_NE(msg.find(p), std::string::npos) << cut << ": " << msg;
  }
  write_file_atomic(p, std::string("\x80\x02\x8a\x0a\x6c\xfc\x9c\x46\xf9\x20\x6a\xa8\x50\x19", 14));
  EXPECT_NE(error_of([&] { WeightFile w(p); }).find("legacy"), std::string::npos);
  std::filesystem::remove(p);
}

// Hostile pickles (tools/make_hostile_checkpoints.py): one line naming the file, no crash.
TEST(Weights, HostileTorchCheckpoints) {
  for (const auto& [file, says] : std::vector<std::pair<std::string, std::string>>{
           {"hostile_self.pt", "a pickled container that holds itself"},
           {"hostile_deep.pt", "nested more than 100 levels deep"},
           {"hostile_stride.pt", "tensor 'w': view (shape [3, 2]) overflows 64-bit offsets"}}) {
    const std::string msg = error_of([&] { WeightFile w(kDir + file); });
    EXPECT_EQ(msg.rfind(kDir + file + ": ", 0), 0u) << msg;
    EXPECT_NE(msg.find(says), std::string::npos) << msg;
  }
}

TEST(Weights, WriterRoundTrip) {
  const std::string p = temp("rt.safetensors");
  std::vector<uint8_t> f32(6 * 4), bf16{0x80, 0x3f, 0x00, 0xc0};  // BF16 1.0, -2.0
  const float vals[6] = {1, 2, 3, 4, 5, 6.5f};
  std::memcpy(f32.data(), vals, sizeof vals);
  SafetensorsWriter st;
  st.add_bytes("a", DType::F32, {2, 3}, f32);
  st.add_bytes("b", DType::BF16, {2}, bf16);
  st.add_bytes("empty", DType::F32, {0, 4}, {});
  st.write(p);
  const WeightFile w(p);
  EXPECT_EQ(w.get_f32("a", {2, 3}), std::vector<float>(vals, vals + 6));
  EXPECT_EQ(w.get_f32("b"), (std::vector<float>{1.0f, -2.0f}));
  EXPECT_TRUE(w.get_f32("empty", {0, 4}).empty());
  std::filesystem::remove(p);
}

// A weight that is NaN or infinite, in any float dtype (F64 also by overflowing float), is
// refused when read, naming the file, the tensor and the element.
TEST(Weights, NonFiniteWeightsAreRefusedNamingTensorAndElement) {
  const std::string p = temp("nonfinite.safetensors");
  std::vector<uint8_t> f32(5 * 4, 0), f16{0x00, 0x3c, 0x00, 0x7c}, f64(2 * 8, 0);  // F16 1, inf
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::memcpy(f32.data() + 3 * 4, &nan, 4);
  const double beyond_float = 1e300;
  std::memcpy(f64.data() + 8, &beyond_float, 8);
  SafetensorsWriter st;
  st.add_bytes("nan", DType::F32, {5}, f32);
  st.add_bytes("inf", DType::F16, {2}, f16);
  st.add_bytes("big", DType::F64, {2}, f64);
  st.write(p);
  const WeightFile w(p);
  EXPECT_EQ(error_of([&] { w.get_f32("nan"); }), p + ": tensor 'nan': element 3 is nan");
  EXPECT_EQ(error_of([&] { w.get_f32("inf"); }), p + ": tensor 'inf': element 1 is inf");
  EXPECT_EQ(error_of([&] { w.get_f32("big"); }), p + ": tensor 'big': element 1 is inf");
  std::filesystem::remove(p);
}
