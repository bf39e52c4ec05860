// libFuzzer harness: parse_model_file on arbitrary bytes.
// The property is silk::fuzz::check_model_file (fuzz_checks.hpp); scripts/fuzz runs this harness.
#include <cstdint>
#include <cstdio>
#include <cstdlib>

#include "fuzz_checks.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string problem =
      silk::fuzz::check_model_file(std::string_view(reinterpret_cast<const char*>(data), size));
  if (!problem.empty()) {
    std::fprintf(stderr, "fuzz_model_file: %s\n", problem.c_str());
    std::abort();
  }
  return 0;
}
