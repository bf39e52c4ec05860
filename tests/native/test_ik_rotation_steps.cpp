// No pops in rotations: on real clips, no joint of an in-between turns in one frame much more
// than the capture's own joint does over the same frames, whatever the IK setting (ik.cpp:
// the hinge of a nearly straight limb).
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <memory>
#include <sstream>

#include "silk/bvh.hpp"
#include "silk/ik.hpp"
#include "silk/inbetween.hpp"
#include "silk/metrics.hpp"
#include "silk/model_file.hpp"
#include "test_support.hpp"

using namespace silk;

namespace {

// The largest step of joint j's local rotation over the transitions f → f + 1, f in
// [first, last): rotation_step (metrics.hpp) of that joint alone.
double joint_step(const Poses& local, int j, int first, int last) {
  Poses one(local.frames, 1);
  for (int f = 0; f < local.frames; ++f) one.rotation(f, 0) = local.rotation(f, j);
  return rotation_step(one, first, last);
}

// Keys: 10 context frames from `start`, then a key after each gap; frames at 30 fps, times
// `scale` clip frames for a clip at another rate.
std::vector<int> pattern_keys(int start, const std::vector<int>& gaps, int scale = 1) {
  std::vector<int> keys;
  for (int k = start; k < start + 10 * scale; ++k) keys.push_back(k);
  for (int g : gaps) keys.push_back(keys.back() + g * scale + 1);
  return keys;
}

}  // namespace

TEST_CASE("in-betweens of real clips turn no joint in one frame much more than the capture does") {
  const auto model = std::make_shared<const SilkModel>(read_model_file(test::source_path("models/silk-small-bandai.safetensors")));
  // The gaps of "0-9,40,80", "0-9,25,55", "0-9,45" and a 60-frame gap ("0-9,70").
  const std::vector<std::vector<int>> patterns = {{30, 39}, {15, 29}, {35}, {60}};
  int cases = 0;
  double worst_excess = -1e9;  // the largest step minus its bound, over everything
  std::string worst;
  // Bandai Namco's own takes, and CMU's at 120 fps through the retargeting (LaFAN1's sprint
  // still flips forearms and toes beyond this bound: docs/features.md, "Rotations near
  // degenerate").
  std::vector<std::string> paths = test::list_files(test::source_path("samples/bandai"), ".bvh");
  for (const char* cmu : {"cmu/131_01.bvh", "cmu/131_02.bvh", "cmu/131_03.bvh"}) paths.push_back(test::shared_data(cmu));
  for (const std::string& path : paths) {
    const Clip clip = read_bvh_file(path);
    const std::string name = std::filesystem::path(path).filename().string();
    const int J = clip.skeleton.size();
    const int scale = static_cast<int>(std::lround(1.0 / (30.0 * clip.frame_time)));
    for (const auto& gaps : patterns)
      for (int start : {0, 120 * scale}) {  // the long walks in a second phase of the cycle as well
        const std::vector<int> keys = pattern_keys(start, gaps, scale);
        if (keys.back() >= clip.frames()) continue;
        for (IkMode ik : {IkMode::Off, IkMode::Limbs, IkMode::LimbsFeet}) {
          InbetweenOptions options;
          options.model = model;
          options.ik = ik;
          const InbetweenResult r = inbetween(clip, keys, options);
          ++cases;
          for (const Gap& g : r.gaps)
            for (int j = 0; j < J; ++j) {
              // The transitions inside the gap and at its keys: start key → ... → target.
              const double made = joint_step(r.clip.local, j, g.start_key, g.target);
              const double own = joint_step(clip.local, j, g.start_key, g.target);
              const double bound = std::max(1.5 * own, own + 10.0);
              std::ostringstream where;
              where << name << " keys from " << start << ", gap " << g.start_key << "-" << g.target << ", ik "
                    << to_string(ik) << ", " << clip.skeleton.joints[j].name << ": " << made << " deg, the capture's "
                    << own << ", bound " << bound;
              if (made - bound > worst_excess) {
                worst_excess = made - bound;
                worst = where.str();
              }
              INFO(where.str());
              CHECK(made <= bound);
            }
        }
      }
  }
  INFO("closest to its bound: " << worst);
  CHECK(cases >= 9 * 3 * 3);
  WARN("closest to its bound (" << cases << " in-betweens): " << worst);
}
