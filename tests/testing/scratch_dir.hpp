#pragma once
/// Per-process scratch folders for the tests that write files, reading those files back, and the
/// test scenarios in tests/scenarios.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <utility>

namespace caravan::testing {

/// This process's scratch folder, <gtest TempDir>/<prefix><pid>: each test program passes its own
/// prefix (e.g. "caravan_cli_test_"), so parallel and concurrent runs do not share a folder.
inline std::filesystem::path ScratchRoot(const std::string& prefix) {
  return std::filesystem::path(::testing::TempDir()) / (prefix + std::to_string(::getpid()));
}

/// Global test environment that removes ScratchRoot(prefix) at the end when every test passed (it
/// is kept for a look otherwise).
class RemoveScratch final : public ::testing::Environment {
 public:
  explicit RemoveScratch(std::string prefix) : prefix_(std::move(prefix)) {}
  void TearDown() override {
    if (::testing::UnitTest::GetInstance()->Passed()) std::filesystem::remove_all(ScratchRoot(prefix_));
  }

 private:
  std::string prefix_;
};

/// Registers RemoveScratch(prefix) and returns ScratchRoot(prefix). Call once per test program, at
/// namespace scope: `const fs::path kScratchRoot = caravan::testing::AddScratchRoot("caravan_x_test_");`.
inline std::filesystem::path AddScratchRoot(const std::string& prefix) {
  ::testing::AddGlobalTestEnvironment(new RemoveScratch(prefix));
  return ScratchRoot(prefix);
}

/// `root / name` with whatever was there removed and its parent folder created: a path at which
/// nothing exists yet (for code under test that must create the folder itself).
inline std::filesystem::path VacantPath(const std::filesystem::path& root, const std::string& name) {
  const std::filesystem::path dir = root / name;
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir.parent_path());
  return dir;
}

/// `root / name` as a new, empty folder.
inline std::filesystem::path FreshDir(const std::filesystem::path& root, const std::string& name) {
  const std::filesystem::path dir = VacantPath(root, name);
  std::filesystem::create_directories(dir);
  return dir;
}

/// The whole content of a file, byte for byte; empty when it cannot be opened.
inline std::string ReadFile(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

/// The path of the test scenario `name` in tests/scenarios of the source tree.
inline std::string TestScenario(const std::string& name) {
  return (std::filesystem::path(CARAVAN_SOURCE_DIR) / "tests" / "scenarios" / name).string();
}

}  // namespace caravan::testing
