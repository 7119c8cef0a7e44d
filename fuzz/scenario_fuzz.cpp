// libFuzzer target for the scenario loader (issue 12): any text is either a scenario or a ScenarioError.
// Anything else -- another exception, a crash, a hang, a sanitizer report -- is a finding. Built only with
// -DCARAVAN_FUZZ=ON and clang; scripts/fuzz builds and runs it, fuzz/regressions/ holds past findings.
#include <cstddef>
#include <cstdint>
#include <string>

#include "caravan/io/scenario.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    caravan::LoadScenarioText(std::string(reinterpret_cast<const char*>(data), size), "<fuzz>");
  } catch (const caravan::ScenarioError&) {
    // Expected: a bad scenario, reported.
  }
  return 0;
}
