// io/list_file.hpp: the one --list reader (generate, eval).
#include "io/list_file.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <string>
#include <vector>

#include "core/error.hpp"
#include "tests/io/scratch_dir_test.hpp"

namespace casg::io {
namespace {

class ListFile : public test::ScratchDirTest {
 protected:
  ListFile() : ScratchDirTest("list_file") {}
  std::string write(const std::string& text) {
    const std::string p = (dir_ / "list.txt").string();
    std::ofstream(p, std::ios::binary) << text;
    return p;
  }
  // The message of the error reading `path` gives.
  static std::string error(const std::string& path, size_t min_fields, size_t max_fields) {
    try {
      read_list_file(path, min_fields, max_fields, "'<a> <b>'");
    } catch (const Error& e) {
      return e.what();
    }
    return "(no error)";
  }
};

TEST_F(ListFile, CrlfTrailingBlanksCommentsAndBlankLinesAreNotPartOfTheEntries) {
  const std::string p = write(
      "# header\r\n"
      "\t# indented comment\n"
      "   \n"
      "\r\n"
      "\ta.wav   a.bvh\r\n"
      "b.wav\tb.bvh  \t \n"
      "c.wav c.bvh c.ref");  // no final newline
  const std::vector<ListLine> lines = read_list_file(p, 2, 3, "'<a> <b> [c]'");
  ASSERT_EQ(lines.size(), 3u);
  EXPECT_EQ(lines[0].fields, (std::vector<std::string>{"a.wav", "a.bvh"}));
  EXPECT_EQ(lines[0].where, p + ":5");
  EXPECT_EQ(lines[1].fields, (std::vector<std::string>{"b.wav", "b.bvh"}));
  EXPECT_EQ(lines[1].where, p + ":6");
  EXPECT_EQ(lines[2].fields, (std::vector<std::string>{"c.wav", "c.bvh", "c.ref"}));
}

TEST_F(ListFile, ErrorsNameTheListAndTheLine) {
  const std::string p = write("# header\na.wav\n");
  EXPECT_EQ(error(p, 2, 2), p + ":2: expected '<a> <b>'");
  write("a b c\n");
  EXPECT_EQ(error(p, 2, 2), p + ":1: expected '<a> <b>'");
  write("# only a comment\n\n");
  EXPECT_EQ(error(p, 2, 2), p + ": no entries listed");
  write("\n\nnot_there.wav x.bvh\n");
  const std::vector<ListLine> lines = read_list_file(p, 2, 2, "'<a> <b>'");
  try {
    lines[0].input(0);
    ADD_FAILURE() << "a missing file was accepted";
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()), p + ":3: no such file: not_there.wav");
  }
}

}  // namespace
}  // namespace casg::io
