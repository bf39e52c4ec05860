// libFuzzer harness: the whole in-betweening path. The input's first line is the keys, the
// rest a BVH clip; every method (interp, zero, silk with the tiny fixture model) runs on it
// and its result is written as BVH and read back. The property is
// silk::fuzz::check_inbetween (fuzz_checks.hpp); scripts/fuzz runs this harness.
#include <cstdlib>

#include "fuzz_checks.hpp"

namespace {

// SILK_FUZZ_MODEL names another model file; else the fixture of the source tree (the path
// CMake compiles in, SILK_FUZZ_TINY_MODEL).
const std::shared_ptr<const silk::SilkModel>& model() {
  const char* path = std::getenv("SILK_FUZZ_MODEL");
  return silk::fuzz::fixture_model(path && *path ? path : SILK_FUZZ_TINY_MODEL);
}

std::string check(std::string_view data) { return silk::fuzz::check_inbetween(data, model()); }

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  model();  // read before the first input, so the time it takes is not an input's
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return silk::fuzz::run_harness("fuzz_inbetween", &check, data, size);
}
