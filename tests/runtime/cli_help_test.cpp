// The CLI's shared habits: short flags, defaults and the environment table in --help, and
// -t/--threads over CASG_THREADS.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <regex>
#include <set>
#include <sstream>
#include <string>

#include "kernels/parallel.hpp"
#include "tests/cli_run.hpp"

namespace fs = std::filesystem;

namespace {

using casg::test::CliRun;
using casg::test::run_casg;

// Every "CASG_..." name the library and CLI sources pass to a reader of the environment
// (getenv, env_flag, ...); the tests' own variables, compile-time macros and other strings that
// begin so (the C API's status names) are not the user's.
std::set<std::string> variables_in_sources() {
  const std::regex quoted("[A-Za-z_]*env[A-Za-z_]*\\(\\s*\"(CASG_[A-Z0-9_]+)\"");
  std::set<std::string> names;
  const fs::path root = CASG_SOURCE_DIR;
  for (auto it = fs::recursive_directory_iterator(root); it != fs::recursive_directory_iterator();
       ++it) {
    const std::string name = it->path().filename().string();
    if (it->is_directory() &&
        (name == "tests" || name == "fuzz" || name.rfind("build", 0) == 0 || name[0] == '.')) {
      it.disable_recursion_pending();
      continue;
    }
    const std::string ext = it->path().extension().string();
    if (!it->is_regular_file() || (ext != ".cpp" && ext != ".hpp" && ext != ".h")) continue;
    std::ifstream in(it->path());
    std::stringstream text;
    text << in.rdbuf();
    const std::string s = text.str();
    for (std::sregex_iterator m(s.begin(), s.end(), quoted); m != std::sregex_iterator(); ++m)
      names.insert((*m)[1]);
  }
  return names;
}

std::set<std::string> names_at_line_starts(const std::string& text, const std::regex& line) {
  std::set<std::string> names;
  std::istringstream in(text);
  std::smatch m;
  for (std::string l; std::getline(in, l);)
    if (std::regex_search(l, m, line)) names.insert(m[1]);
  return names;
}

TEST(CliHelp, EnvironmentTableListsEveryVariableTheCodeReads) {
  const std::set<std::string> read = variables_in_sources();
  ASSERT_GE(read.size(), 8u)
      << "the scan found too few variables: is CASG_SOURCE_DIR the source tree?";
  const CliRun r = run_casg("--help");
  ASSERT_EQ(r.status, 0) << r.output;
  const size_t footer = r.output.find("Environment:\n");
  ASSERT_NE(footer, std::string::npos) << r.output;
  const std::set<std::string> listed =
      names_at_line_starts(r.output.substr(footer), std::regex("^  (CASG_[A-Z0-9_]+)="));
  EXPECT_EQ(listed, read)
      << "casg --help's environment table (apps/casg/environment.cpp) and the sources differ";
  // The README's table is the same list.
  std::ifstream readme(fs::path(CASG_SOURCE_DIR) / "README.md");
  std::stringstream text;
  text << readme.rdbuf();
  EXPECT_EQ(names_at_line_starts(text.str(), std::regex("^\\| `(CASG_[A-Z0-9_]+)")), read)
      << "README.md's environment table and the sources differ";
}

TEST(CliHelp, CommonOptionsHaveShortFlagsAndEveryHelpShowsDefaults) {
  CliRun r = run_casg("generate --help");
  ASSERT_EQ(r.status, 0) << r.output;
  for (const char* flag : {"-m,--model", "-f,--audio", "-o,--out", "-t,--threads"})
    EXPECT_NE(r.output.find(flag), std::string::npos) << flag << " missing from:\n" << r.output;
  EXPECT_NE(r.output.find("60000]=500"), std::string::npos) << "--chunk-ms's default:\n"
                                                            << r.output;
  EXPECT_NE(r.output.find("{vulkan,cpu}=vulkan"), std::string::npos) << "--device's default:\n"
                                                                     << r.output;
  r = run_casg("data prepare --help");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("=casg-small"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("-o,--out"), std::string::npos) << r.output;
  r = run_casg("train gen --help");
  ASSERT_EQ(r.status, 0) << r.output;
  EXPECT_NE(r.output.find("-m,--model"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("-t,--threads"), std::string::npos) << r.output;
  // The environment is the top level's footer, not every command's.
  EXPECT_EQ(r.output.find("Environment:"), std::string::npos) << r.output;
}

TEST(CliHelp, ThreadsFlagWinsOverTheEnvironment) {
  EXPECT_NE(run_casg("devices -t 3").output.find("cpu backend: 3 threads"), std::string::npos);
  // 4: within the cap (kernels/parallel.hpp: 4 per CPU) on a machine of one CPU.
  EXPECT_NE(run_casg("devices", "CASG_THREADS=4").output.find("cpu backend: 4 threads"),
            std::string::npos);
  EXPECT_NE(run_casg("devices --threads 2", "CASG_THREADS=5").output.find("cpu backend: 2 threads"),
            std::string::npos);
  // Refused by the option's range (apps/casg/option_range.hpp) and core/env.hpp's number rule,
  // both at most 4 threads per usable CPU (kernels/parallel.hpp).
  const std::string most = std::to_string(casg::max_cpu_threads());
  CliRun r = run_casg("devices -t 0");
  EXPECT_NE(r.status, 0) << r.output;
  EXPECT_EQ(r.output, "casg: error: --threads: must be in [1, " + most + "], got '0'\n");
  r = run_casg("devices", "CASG_THREADS=many");
  EXPECT_EQ(r.status, 1) << r.output;
  EXPECT_EQ(r.output,
            "casg: error: CASG_THREADS=many: expected a whole number from 1 to " + most + "\n");
}

}  // namespace
