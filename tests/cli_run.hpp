#pragma once
// Runs the built casg binary (CASG_BINARY) the way a user does, for the CLI tests.
#include <sys/wait.h>
#include <array>
#include <cstdio>
#include <string>

namespace casg::test {

struct CliRun {
  int status;          // exit status (-1: could not start)
  std::string output;  // stdout and stderr together
};

// A shell command line, its stderr with its stdout.
inline CliRun run_command(const std::string& command) {
  const std::string cmd = command + " 2>&1";
  FILE* pipe = popen(cmd.c_str(), "r");
  if (!pipe) return {-1, "popen failed"};
  std::string out;
  std::array<char, 4096> buf;
  while (size_t n = fread(buf.data(), 1, buf.size(), pipe)) out.append(buf.data(), n);
  return {WEXITSTATUS(pclose(pipe)), out};
}

// `env` is prepended to the command line (e.g. "CASG_DEVICE=x").
inline CliRun run_casg(const std::string& args, const std::string& env = "") {
  return run_command(env + " " + CASG_BINARY + " " + args);
}

}  // namespace casg::test
