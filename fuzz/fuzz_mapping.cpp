// libFuzzer harness: the skeleton mapping and the retargeting on skeletons and motions made
// from the bytes (the tiny fixture model's rig, or SILK_FUZZ_MODEL's). The property is
// silk::fuzz::check_mapping (fuzz_checks.hpp); scripts/fuzz runs this harness.
#include <cstdlib>

#include "fuzz_checks.hpp"

namespace {

const std::shared_ptr<const silk::ModelRig>& rig() {
  static const std::shared_ptr<const silk::ModelRig> model_rig = [] {
    const char* path = std::getenv("SILK_FUZZ_MODEL");
    return std::make_shared<const silk::ModelRig>(silk::model_rig(*silk::fuzz::fixture_model(path && *path ? path : SILK_FUZZ_TINY_MODEL)));
  }();
  return model_rig;
}

std::string check(std::string_view data) { return silk::fuzz::check_mapping(data, rig()); }

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  rig();  // read before the first input, so the time it takes is not an input's
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return silk::fuzz::run_harness("fuzz_mapping", &check, data, size);
}
