// libFuzzer harness: parse_keys on arbitrary text.
// The property is silk::fuzz::check_keys (fuzz_checks.hpp); scripts/fuzz runs this harness.
#include <cstdint>
#include <cstdio>
#include <cstdlib>

#include "fuzz_checks.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string problem =
      silk::fuzz::check_keys(std::string_view(reinterpret_cast<const char*>(data), size));
  if (!problem.empty()) {
    std::fprintf(stderr, "fuzz_keys: %s\n", problem.c_str());
    std::abort();
  }
  return 0;
}
