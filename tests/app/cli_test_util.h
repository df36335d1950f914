// Running the `vins` binary from tests, as a user would, and reading what it wrote.
#pragma once

#include <sys/wait.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace vins::test {

/// Exit code and combined stdout + stderr of one `vins` invocation.
struct CliResult {
  int code = -1;    ///< process exit code (-1 if it did not exit normally)
  std::string out;  ///< stdout and stderr together
};

/// Runs a shell command and captures its stdout (append 2>&1 for stderr too).
inline CliResult run_shell(const std::string& cmd) {
  CliResult r;
  FILE* pipe = popen(cmd.c_str(), "r");
  if (!pipe) return r;
  std::array<char, 4096> buf{};
  while (fgets(buf.data(), buf.size(), pipe)) r.out += buf.data();
  const int status = pclose(pipe);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

/// Runs `vins ARGS` (the binary under test) and captures its output.
inline CliResult run_vins(const std::string& args) {
  return run_shell(std::string(VINS_BINARY) + " " + args + " 2>&1");
}

/// Whole content of a file ("" if it cannot be read).
inline std::string read_file(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// The number after the first `"key":` in a JSON text; NaN if absent.
inline double json_number(const std::string& json, const std::string& key) {
  const auto at = json.find("\"" + key + "\":");
  if (at == std::string::npos) return std::nan("");
  return std::strtod(json.c_str() + at + key.size() + 3, nullptr);
}

}  // namespace vins::test
