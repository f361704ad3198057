// io/npz: arrays of stored (np.savez) and deflated (np.savez_compressed) archives, read on demand
// (a string member is never parsed unless asked for), and every failure one line naming the file.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <vector>

#include "core/error.hpp"
#include "io/atomic_file.hpp"
#include "io/npz.hpp"
#include "tests/error_of.hpp"

namespace fs = std::filesystem;
using casg::test::error_of;

namespace {

const fs::path kTake = fs::path(CASG_SOURCE_DIR) / "data/beat2/2_scott_0_1_1.npz";  // stored
const fs::path kModel =
    fs::path(CASG_SOURCE_DIR) / "tests/data/motion/smplx_synthetic.npz";  // deflated

fs::path scratch(const std::string& name) {
  return fs::temp_directory_path() / (name + "_" + std::to_string(::getpid()) + ".npz");
}

}  // namespace

TEST(Npz, ReadsStoredAndDeflatedArchives) {
  const casg::io::NpzFile take(kTake);
  const casg::io::NpyArray poses = take.array("poses");
  EXPECT_EQ(poses.shape, (std::vector<int64_t>{1906, 165}));
  EXPECT_EQ(take.array("mocap_frame_rate").data, std::vector<float>{30.0f});  // a 0-d array
  EXPECT_TRUE(take.has("betas"));
  EXPECT_FALSE(take.has("bet"));

  const casg::io::NpzFile model(kModel);
  const auto names = model.names();
  for (const char* n : {"v_template", "shapedirs", "J_regressor", "kintree_table", "gender"})
    EXPECT_NE(std::find(names.begin(), names.end(), n), names.end()) << n;
  const casg::io::NpyArray tree = model.array("kintree_table");  // int64
  ASSERT_EQ(tree.shape, (std::vector<int64_t>{2, 55}));
  EXPECT_EQ(tree.data[1], 0.0f);
  EXPECT_EQ(tree.data[55 + 54], 54.0f);
  EXPECT_EQ(model.array("f").shape, (std::vector<int64_t>{20, 3}));  // int32
  // The string member is there and left alone until asked for.
  EXPECT_NE(error_of([&] { model.array("gender"); }).find("only little-endian float"),
            std::string::npos);
}

TEST(Npz, FailuresNameTheFileAndTheArray) {
  EXPECT_EQ(error_of([] {
              casg::io::NpzFile("/nonexistent/x.npz");
            }).rfind("/nonexistent/x.npz: not a readable .npz (zip) archive", 0),
            0u);
  const fs::path text = scratch("text");
  casg::io::write_file_atomic(text, "not a zip at all");
  EXPECT_EQ(
      error_of([&] { casg::io::NpzFile{text}; }).rfind(text.string() + ": not a readable .npz", 0),
      0u);
  const casg::io::NpzFile take(kTake);
  EXPECT_EQ(error_of([&] { take.array("nope"); }), kTake.string() + ": array 'nope' is missing");

  // A damaged member: one byte of the stored poses flipped is a CRC error; of a deflated one, an
  // error of the inflater or of the CRC. Neither passes for data.
  for (const fs::path& source : {kTake, kModel}) {
    std::string bytes = casg::io::read_file(source);
    const size_t at = source == kTake ? 200000 : 60000;  // inside poses / shapedirs
    bytes[at] = char(bytes[at] ^ 0x5a);
    const fs::path bad = scratch("damaged");
    casg::io::write_file_atomic(bad, bytes);
    const casg::io::NpzFile npz(bad);
    const std::string what = source == kTake ? "poses" : "shapedirs";
    const std::string m = error_of([&] { npz.array(what); });
    EXPECT_EQ(m.rfind(bad.string() + ": array '" + what + "': damaged (", 0), 0u) << m;
    fs::remove(bad);
  }
  fs::remove(text);
}

// Members of several dtypes and a 0-d one come back as written, stored, from a file that
// appeared whole.
TEST(Npz, WrittenArchivesReadBack) {
  const fs::path p = scratch("written");
  const std::vector<float> f = {1.5f, -2.0f, 3.25f, 4.0f, 5.0f, 6.0f};
  const std::vector<double> d = {0.1, 0.2, 0.3};
  const int32_t rate = 30;
  const std::vector<uint64_t> u = {7, 4294967295ull};
  casg::io::write_npz(
      p,
      {{"f", casg::io::npy_bytes({2, 3}, "<f4", 4, {reinterpret_cast<const char*>(f.data()), 24})},
       {"d", casg::io::npy_bytes({3}, "<f8", 8, {reinterpret_cast<const char*>(d.data()), 24})},
       {"rate", casg::io::npy_bytes({}, "<i4", 4, {reinterpret_cast<const char*>(&rate), 4})},
       {"u", casg::io::npy_bytes({2}, "<u8", 8, {reinterpret_cast<const char*>(u.data()), 16})}});
  const casg::io::NpzFile npz(p);
  EXPECT_EQ(npz.names(), (std::vector<std::string>{"f", "d", "rate", "u"}));
  EXPECT_EQ(npz.array("u").data, (std::vector<float>{7.0f, 4294967295.0f}));
  EXPECT_EQ(npz.array("f").shape, (std::vector<int64_t>{2, 3}));
  EXPECT_EQ(npz.array("f").data, f);
  EXPECT_EQ(npz.array("d").data, (std::vector<float>{0.1f, 0.2f, 0.3f}));
  EXPECT_TRUE(npz.array("rate").shape.empty());
  EXPECT_EQ(npz.array("rate").data, std::vector<float>{30.0f});
  for (const auto& e : fs::directory_iterator(p.parent_path()))
    EXPECT_EQ(e.path().string().find(p.filename().string() + ".tmp"), std::string::npos)
        << e.path();
  fs::remove(p);
}

// A float member holding NaN is refused naming the archive, the array, row and column; a float64
// value beyond float32 is finite and written (members are checked in their own dtype).
TEST(Npz, NonFiniteMembersAreNotWritten) {
  const fs::path p =
      fs::temp_directory_path() / ("nonfinite_" + std::to_string(::getpid()) + ".npz");
  const std::vector<double> d{1, 2, 1e300, std::nan("")};
  const std::string bytes(reinterpret_cast<const char*>(d.data()), 32);
  EXPECT_EQ(error_of([&] {
              casg::io::write_npz(p, {{"t", casg::io::npy_bytes({2, 2}, "<f8", 8, bytes)}});
            }),
            p.string() + ": array 't': row 1, column 1 is nan");
  EXPECT_FALSE(fs::exists(p));
  casg::io::write_npz(p, {{"t", casg::io::npy_bytes({3}, "<f8", 8, bytes.substr(0, 24))}});
  EXPECT_TRUE(fs::exists(p));
  fs::remove(p);
}
