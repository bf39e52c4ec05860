// libFuzzer harness: parse_keys on arbitrary text.
// The property is silk::fuzz::check_keys (fuzz_checks.hpp); scripts/fuzz runs this harness.
#include "fuzz_checks.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return silk::fuzz::run_harness("fuzz_keys", &silk::fuzz::check_keys, data, size);
}
