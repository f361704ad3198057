// io::first_invalid_utf8 against RFC 3629's table of well-formed sequences.
#include <gtest/gtest.h>

#include <string>

#include "io/utf8.hpp"
#include "tests/error_of.hpp"

using casg::io::first_invalid_utf8;

namespace {

constexpr size_t kValid = std::string::npos;

TEST(Utf8, AcceptsEveryLengthOfWellFormedSequence) {
  EXPECT_EQ(first_invalid_utf8(""), kValid);
  EXPECT_EQ(first_invalid_utf8("plain ascii"), kValid);
  EXPECT_EQ(first_invalid_utf8("caf\xc3\xa9"), kValid);       // U+00E9
  EXPECT_EQ(first_invalid_utf8("\xe2\x82\xac"), kValid);      // U+20AC
  EXPECT_EQ(first_invalid_utf8("\xed\x9f\xbf"), kValid);      // U+D7FF, below surrogates
  EXPECT_EQ(first_invalid_utf8("\xf0\x9f\x98\x80"), kValid);  // U+1F600
  EXPECT_EQ(first_invalid_utf8("\xf4\x8f\xbf\xbf"), kValid);  // U+10FFFF, the last
}

TEST(Utf8, NamesTheFirstByteOfAnIllFormedSequence) {
  EXPECT_EQ(first_invalid_utf8("ab\xff"), 2u);            // never in UTF-8
  EXPECT_EQ(first_invalid_utf8("a\x80"), 1u);             // a continuation alone
  EXPECT_EQ(first_invalid_utf8("\xc0\xaf"), 0u);          // overlong '/'
  EXPECT_EQ(first_invalid_utf8("\xc1\xbf"), 0u);          // overlong
  EXPECT_EQ(first_invalid_utf8("x\xe0\x80\xaf"), 1u);     // overlong 3-byte
  EXPECT_EQ(first_invalid_utf8("\xf0\x80\x80\xaf"), 0u);  // overlong 4-byte
  EXPECT_EQ(first_invalid_utf8("\xed\xa0\x80"), 0u);      // U+D800, a surrogate
  EXPECT_EQ(first_invalid_utf8("\xf4\x90\x80\x80"), 0u);  // above U+10FFFF
  EXPECT_EQ(first_invalid_utf8("\xf5\x80\x80\x80"), 0u);  // lead byte above F4
  EXPECT_EQ(first_invalid_utf8("ok\xe2\x82"), 2u);        // cut short at the end
  EXPECT_EQ(first_invalid_utf8("\xe2\x28\xa1"), 0u);      // a bad second byte
  EXPECT_EQ(first_invalid_utf8("\xf0\x9f\x98\x28"), 0u);  // a bad last byte
}

TEST(Utf8, CheckNamesFileLineAndByte) {
  EXPECT_EQ(casg::test::error_of([] { casg::io::check_utf8("one\ntw\xfeo\n", "t.txt"); }),
            "t.txt:2: not UTF-8 text (byte 0xFE at offset 6); save it as UTF-8");
  casg::io::check_utf8("fine \xc3\xa9", "t.txt");
}

}  // namespace
