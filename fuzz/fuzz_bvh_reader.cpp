// libFuzzer harness: parse_bvh on arbitrary bytes; what it returns must write and read back.
// The property is silk::fuzz::check_parse (fuzz_checks.hpp); scripts/fuzz runs this harness.
#include <cstdint>
#include <cstdio>
#include <cstdlib>

#include "fuzz_checks.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string problem =
      silk::fuzz::check_parse(std::string_view(reinterpret_cast<const char*>(data), size));
  if (!problem.empty()) {
    std::fprintf(stderr, "fuzz_bvh_reader: %s\n", problem.c_str());
    std::abort();
  }
  return 0;
}
