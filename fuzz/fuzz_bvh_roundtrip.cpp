// libFuzzer harness: read -> write -> read keeps every number to print precision; writing is a fixed point.
// The property is silk::fuzz::check_round_trip (fuzz_checks.hpp); scripts/fuzz runs this harness.
#include "fuzz_checks.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return silk::fuzz::run_harness("fuzz_bvh_roundtrip", &silk::fuzz::check_round_trip, data, size);
}
