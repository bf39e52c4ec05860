// libFuzzer harness: parse_bvh on arbitrary bytes; what it returns must write and read back.
// The property is silk::fuzz::check_parse (fuzz_checks.hpp); scripts/fuzz runs this harness.
#include "fuzz_checks.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return silk::fuzz::run_harness("fuzz_bvh_reader", &silk::fuzz::check_parse, data, size);
}
