// io/npy: round trip, and hostile headers refused in one line naming the file before any
// allocation (negative, non-numeric or overflowing shapes, data shorter than the shape).
#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <vector>

#include "core/error.hpp"
#include "io/npy.hpp"

namespace fs = std::filesystem;

namespace {

// A version-1 .npy with `shape` written verbatim into its header and `floats` float32 zeros.
fs::path npy_with_shape(const std::string& name, const std::string& shape, size_t floats) {
  const fs::path p = fs::temp_directory_path() / (name + "_" + std::to_string(::getpid()) + ".npy");
  std::string header = "{'descr': '<f4', 'fortran_order': False, 'shape': " + shape + ", }";
  header.append(64 - (10 + header.size() + 1) % 64, ' ');
  header += '\n';
  std::ofstream o(p, std::ios::binary);
  o << "\x93NUMPY" << char(1) << char(0) << char(header.size() & 0xff) << char(header.size() >> 8)
    << header;
  o << std::string(floats * 4, '\0');
  return p;
}

std::string error_of(const fs::path& p) {
  try {
    casg::io::read_npy(p);
  } catch (const casg::Error& e) {
    return e.what();
  }
  return "(no error)";
}

}  // namespace

TEST(Npy, RoundTripAndOneDimensionalShapes) {
  const fs::path p = fs::temp_directory_path() / ("npy_rt_" + std::to_string(::getpid()) + ".npy");
  const float v[] = {1, 2, 3, 4, 5, 6};
  casg::io::write_npy(p, {2, 3}, v);
  const casg::io::NpyArray a = casg::io::read_npy(p);
  EXPECT_EQ(a.shape, (std::vector<int64_t>{2, 3}));
  EXPECT_EQ(a.data, std::vector<float>(v, v + 6));
  fs::remove(p);
  const fs::path one = npy_with_shape("one", "(5,)", 5);
  EXPECT_EQ(casg::io::read_npy(one).shape, (std::vector<int64_t>{5}));
  fs::remove(one);
}

TEST(Npy, HostileShapesAreRefused) {
  struct Case {
    const char* shape;
    size_t floats;
    const char* says;
  };
  for (const Case& c :
       {Case{"(-2, 36)", 72, "bad shape (-2, 36)"}, Case{"(2x, 3)", 6, "bad shape (2x, 3)"},
        Case{"(4611686018427387906, 36)", 72, "data shorter than its shape"},
        Case{"(4294967296, 4294967296)", 8, "data shorter than its shape"},
        Case{"(99999999999999999999, 1)", 8, "bad shape"},
        Case{"(3, 4)", 11, "data shorter than its shape (3, 4)"}}) {
    const fs::path p = npy_with_shape("hostile", c.shape, c.floats);
    const std::string msg = error_of(p);
    EXPECT_EQ(msg.rfind(p.string() + ": ", 0), 0u) << c.shape << " -> " << msg;
    EXPECT_NE(msg.find(c.says), std::string::npos) << c.shape << " -> " << msg;
    fs::remove(p);
  }
}

// Found by fuzz_npy (docs/RELIABILITY.md): an array with no elements reached memcpy with the
// empty vector's null data pointer (undefined behaviour, reported by the sanitizer build).
TEST(Npy, EmptyArraysReadAsEmpty) {
  for (const auto& [shape, dims] : {std::pair{"(0, 36)", std::vector<int64_t>{0, 36}},
                                    std::pair{"(0,)", std::vector<int64_t>{0}},
                                    std::pair{"(7, 0)", std::vector<int64_t>{7, 0}}}) {
    const fs::path p = npy_with_shape("empty", shape, 0);
    const casg::io::NpyArray a = casg::io::read_npy(p);
    EXPECT_TRUE(a.data.empty()) << shape;
    EXPECT_EQ(a.shape, dims) << shape;
    fs::remove(p);
  }
}

// A NaN or infinite value is never written: the path, row and column are named and no file is
// left.
TEST(Npy, NonFiniteValuesAreNotWritten) {
  const fs::path p =
      fs::temp_directory_path() / ("nonfinite_" + std::to_string(::getpid()) + ".npy");
  std::vector<float> v(3 * 7, 1.0f);
  v[2 * 7 + 5] = -INFINITY;
  try {
    casg::io::write_npy(p, {3, 7}, v.data());
    ADD_FAILURE() << "written";
  } catch (const casg::Error& e) {
    EXPECT_EQ(std::string(e.what()), p.string() + ": row 2, column 5 is -inf");
  }
  EXPECT_FALSE(fs::exists(p));
  v[2 * 7 + 5] = 0.0f;
  casg::io::write_npy(p, {3, 7}, v.data());
  EXPECT_EQ(casg::io::read_npy(p).data, v);
  fs::remove(p);
}
