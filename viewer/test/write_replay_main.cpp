// Test helper: writes replay.html and fig5.svg for each run folder given, like `caravan replay`.
#include <cstdio>

#include "caravan/io/replay.hpp"

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s RUN_DIR...\n", argv[0]);
    return 2;
  }
  int status = 0;
  for (int i = 1; i < argc; ++i) {
    const std::string error = caravan::WriteReplay(argv[i]);
    if (!error.empty()) {
      std::fprintf(stderr, "%s\n", error.c_str());
      status = 1;
    }
  }
  return status;
}
