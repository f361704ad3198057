#pragma once
// A gtest fixture with a fresh, empty folder for each test, removed after it; the io tests write
// their files there.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <string>

namespace casg::test {

class ScratchDirTest : public ::testing::Test {
 protected:
  // `name` keeps test files apart; the process id keeps parallel runs apart.
  explicit ScratchDirTest(const std::string& name)
      : dir_(std::filesystem::temp_directory_path() /
             ("casg_" + name + "_" + std::to_string(::getpid()))) {}
  void SetUp() override {
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::filesystem::path dir_;
};

}  // namespace casg::test
