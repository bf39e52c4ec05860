// libFuzzer harness: what `silk info` does after reading (profile matching) and forward kinematics.
// The property is silk::fuzz::check_info (fuzz_checks.hpp); scripts/fuzz runs this harness.
#include "fuzz_checks.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return silk::fuzz::run_harness("fuzz_bvh_info", &silk::fuzz::check_info, data, size);
}
