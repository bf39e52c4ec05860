// libFuzzer harness: parse_model_file on arbitrary bytes.
// The property is silk::fuzz::check_model_file (fuzz_checks.hpp); scripts/fuzz runs this harness.
#include "fuzz_checks.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return silk::fuzz::run_harness("fuzz_model_file", &silk::fuzz::check_model_file, data, size);
}
