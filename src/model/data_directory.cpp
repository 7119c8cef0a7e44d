// DataDirectory(): where the shipped robot descriptions and presets are found at run time, so that
// an install keeps working after its prefix is moved or copied (issue 13, item 3).
#include <dlfcn.h>

#include <cstdlib>
#include <filesystem>
#include <string>
#include <system_error>

#include "caravan/model/presets.hpp"

namespace caravan {

namespace {

namespace fs = std::filesystem;

bool HoldsPresets(const fs::path& dir) {
  std::error_code ec;
  return fs::is_directory(dir / "presets", ec);
}

// The file that holds this code: the program when the library is linked statically (the caravan
// tool, a consumer), the shared object when it is part of one (e.g. a Python module).
fs::path ThisModule() {
  Dl_info info{};
  if (dladdr(reinterpret_cast<const void*>(&ThisModule), &info) != 0 && info.dli_fname != nullptr &&
      *info.dli_fname != '\0') {
    std::error_code ec;
    const fs::path module = fs::canonical(info.dli_fname, ec);
    if (!ec) return module;
  }
  // dladdr names a program by argv[0], which may be relative to another directory.
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  return ec ? fs::path() : exe;
}

bool InBuildTree(const fs::path& module) {
  std::error_code ec;
  const fs::path build = fs::weakly_canonical(CARAVAN_BINARY_DIR, ec);
  if (ec || module.empty()) return false;
  const fs::path rel = module.lexically_relative(build);
  return !rel.empty() && *rel.begin() != "..";
}

}  // namespace

std::string DataDirectory() {
  if (const char* env = std::getenv("CARAVAN_DATA_DIR"); env != nullptr && *env != '\0') return env;
  // PREFIX/share/caravan seen from PREFIX/bin/caravan, PREFIX/lib/libx.so, PREFIX/lib/<arch>/libx.so
  // or PREFIX/lib/python3/dist-packages/x.so: a few levels up from the module.
  const fs::path module = ThisModule();
  if (!module.empty()) {
    fs::path dir = module.parent_path();
    for (int up = 0; up < 4 && !dir.empty(); ++up, dir = dir.parent_path()) {
      if (const fs::path data = dir / CARAVAN_INSTALL_DATADIR; HoldsPresets(data)) return data.string();
      if (dir == dir.root_path()) break;
    }
  }
  // Programs of the build tree (tests, benchmarks, build/apps/caravan) use the source tree's data/;
  // any other program, the prefix the library was configured for (where it was not moved from).
  return InBuildTree(module) ? CARAVAN_SOURCE_DATA_DIR : CARAVAN_INSTALL_PREFIX_DATADIR;
}

}  // namespace caravan
