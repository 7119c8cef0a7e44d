#pragma once
/// Runs the built `caravan` binary (or any shell command) for the command-line tests: exit code and
/// the combined stdout and stderr.
#include <sys/wait.h>

#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

namespace caravan::testing {

inline const std::filesystem::path& CaravanBinary() {
  static const std::filesystem::path path = std::filesystem::path(CARAVAN_BINARY_DIR) / "apps" / "caravan";
  return path;
}

struct CliResult {
  int exit_code = -1;
  std::string out;  // stdout and stderr
};

/// `cmd` through /bin/sh, stderr merged into stdout.
inline CliResult RunShell(const std::string& cmd) {
  CliResult r;
  FILE* p = popen((cmd + " 2>&1").c_str(), "r");
  if (!p) return r;
  char buf[4096];
  while (size_t n = fread(buf, 1, sizeof buf, p)) r.out.append(buf, n);
  const int status = pclose(p);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

/// The caravan binary with `args`, each single-quoted.
inline CliResult RunCli(const std::vector<std::string>& args) {
  std::string cmd = CaravanBinary().string();
  for (const auto& a : args) cmd += " '" + a + "'";
  return RunShell(cmd);
}

}  // namespace caravan::testing
