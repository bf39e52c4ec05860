// Skeleton profiles: the built-in ones match their data, and the heuristic guesses the rest.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <string>

#include "silk/bvh.hpp"
#include "silk/error.hpp"
#include "silk/kinematics.hpp"
#include "silk/profile.hpp"
#include "test_support.hpp"

using namespace silk;

namespace {

std::string bandai(int dataset, const std::string& file) {
  return test::unpacked_data("bandai/Bandai-Namco-Research-Motiondataset-" +
                             std::to_string(dataset) + "/data/" + file);
}

const char* const kLafanWalk = "lafan1-excerpts/walk1_subject1__frames0-1799.bvh";
const char* const kLafanRun = "lafan1-excerpts/run1_subject5__frames0-1799.bvh";

// How well a local axis of the hip follows the walking direction: the axis in the world,
// projected on the ground, against the direction of the hip's ground displacement over the
// next second (half the clip when shorter), averaged over the frames where the hip travels at
// least 0.3 hip heights per second, so that standing still and turning count little. With
// `projected`, the axis' ground projection is not normalised: an axis that points up (the
// spine) then scores near 0 instead of the direction of the spine's slight lean.
double forward_cosine(const Clip& clip, int hip, const dvec3& axis, bool projected = false) {
  const Poses g = forward_kinematics(clip.skeleton, clip.local);
  const int ahead = std::max(
      1, std::min(static_cast<int>(std::lround(1.0 / clip.frame_time)), g.frames / 2));
  double height = 0.0;
  for (int f = 0; f < g.frames; ++f) height += g.position(f, hip).y / g.frames;
  const double min_step = 0.3 * height * ahead * clip.frame_time;
  double sum = 0.0;
  int count = 0;
  for (int f = 0; f + ahead < g.frames; ++f) {
    dvec3 step = g.position(f + ahead, hip) - g.position(f, hip);
    dvec3 facing = g.rotation(f, hip) * axis;
    step.y = facing.y = 0.0;
    if (glm::length(step) < min_step || glm::length(facing) < 1e-6) continue;
    sum += glm::dot(glm::normalize(step), projected ? facing : glm::normalize(facing));
    ++count;
  }
  REQUIRE(count > 0);
  return sum / count;
}

double forward_cosine(const Clip& clip, const SkeletonProfile& p) {
  return forward_cosine(clip, p.hip, p.forward);
}

// The profile's axis beats every other signed axis of the hip at following the motion.
void check_best_axis(const Clip& clip, const SkeletonProfile& p) {
  const double mine = forward_cosine(clip, p.hip, p.forward, true);
  for (int i = 0; i < 3; ++i)
    for (double sign : {1.0, -1.0}) {
      dvec3 axis(0.0);
      axis[i] = sign;
      if (axis == p.forward) continue;
      INFO("axis (" << axis.x << ", " << axis.y << ", " << axis.z << ")");
      CHECK(forward_cosine(clip, p.hip, axis, true) < mine - 0.5);
    }
}

Joint joint(const std::string& name, int parent, dvec3 offset, bool moves = false) {
  Joint j;
  j.name = name;
  j.parent = parent;
  j.offset = offset;
  if (moves)
    for (Axis a : {Axis::X, Axis::Y, Axis::Z}) j.channels.push_back({Channel::Kind::Position, a});
  for (Axis a : {Axis::Z, Axis::Y, Axis::X}) j.channels.push_back({Channel::Kind::Rotation, a});
  return j;
}

bool contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

}  // namespace

TEST_CASE("the built-in profiles are lafan1 and bandai-namco") {
  auto names = builtin_profile_names();
  std::sort(names.begin(), names.end());
  CHECK(names == std::vector<std::string>{"bandai-namco", "lafan1"});
}

TEST_CASE("LaFAN1 clips get the lafan1 profile: Hips, local +Y") {
  const Clip clip = read_bvh_file(test::shared_data(kLafanWalk));
  const SkeletonProfile p = match_profile(clip.skeleton);
  CHECK(p.name == "lafan1");
  CHECK(p.known);
  CHECK(p.hip == 0);
  CHECK(p.forward == dvec3(0, 1, 0));
  CHECK(p.message.empty());
  // walk1 also walks backward and sideways; run1 mostly runs forward.
  const Clip run = read_bvh_file(test::shared_data(kLafanRun));
  const double c = forward_cosine(run, p);
  INFO("LaFAN1 run1_subject5 forward cosine " << c);
  CHECK(c > 0.8);
  check_best_axis(run, p);
}

TEST_CASE("Bandai Namco clips of both datasets get the bandai-namco profile: Hips, local +Z") {
  for (const auto& path : {bandai(1, "dataset-1_walk_normal_001.bvh"),
                           bandai(2, "dataset-2_walk_normal_001.bvh")}) {
    INFO(path);
    const Clip clip = read_bvh_file(path);
    const SkeletonProfile p = match_profile(clip.skeleton);
    CHECK(p.name == "bandai-namco");
    CHECK(p.known);
    CHECK(p.hip == clip.skeleton.find("Hips"));
    CHECK(p.hip == 1);
    CHECK(p.forward == dvec3(0, 0, 1));
    CHECK(builtin_profile("bandai-namco", clip.skeleton).hip == 1);
  }
}

TEST_CASE("Bandai Namco's hips +Z points where the character walks and runs") {
  // The cosine between the hips' +Z on the ground and the walking direction: 0.980-0.999 here.
  for (const auto& path :
       {bandai(1, "dataset-1_walk_normal_001.bvh"), bandai(1, "dataset-1_run_normal_001.bvh"),
        bandai(1, "dataset-1_dash_normal_001.bvh"), bandai(1, "dataset-1_walk_old_001.bvh"),
        bandai(2, "dataset-2_walk_normal_001.bvh"), bandai(2, "dataset-2_walk_elderly_002.bvh"),
        bandai(2, "dataset-2_run_active_001.bvh"), bandai(2, "dataset-2_run_feminine_003.bvh")}) {
    const Clip clip = read_bvh_file(path);
    const SkeletonProfile p = match_profile(clip.skeleton);
    const double c = forward_cosine(clip, p);
    INFO(path << ": forward cosine " << c);
    CHECK(c > 0.97);
    check_best_axis(clip, p);
  }
}

TEST_CASE("builtin_profile refuses a skeleton or a name it does not know") {
  const Clip lafan = read_bvh_file(test::shared_data(kLafanWalk));
  CHECK(builtin_profile("lafan1", lafan.skeleton).hip == 0);
  CHECK_THROWS_AS(builtin_profile("bandai-namco", lafan.skeleton), Error);
  CHECK_THROWS_WITH(builtin_profile("bandai-namco", lafan.skeleton),
                    Catch::Contains("joint 0 is 'Hips'") && Catch::Contains("'joint_Root'"));
  CHECK_THROWS_WITH(builtin_profile("mixamo", lafan.skeleton),
                    Catch::Contains("no built-in skeleton profile 'mixamo'"));
}

TEST_CASE("a CMU skeleton gets the heuristic profile with a message") {
  const Clip clip = read_bvh_file(test::shared_data("cmu/131_01.bvh"));
  REQUIRE(clip.skeleton.size() == 31);
  const SkeletonProfile p = match_profile(clip.skeleton);
  CHECK(p.name == "heuristic");
  CHECK_FALSE(p.known);
  CHECK(p.hip == clip.skeleton.find("Hips"));
  // CMU stands facing +Z with its left leg at +X.
  INFO("forward (" << p.forward.x << ", " << p.forward.y << ", " << p.forward.z << ")");
  CHECK(p.forward.z > 0.99);
  CHECK(contains(p.message, "No model was trained on this skeleton"));
  CHECK(contains(p.message, "retargeting"));
  CHECK(contains(p.message, "'Hips'"));
  CHECK(contains(p.message, "'LHipJoint', 'RHipJoint'"));
  // 131_01 turns and sidesteps; in 131_02 the subject walks forward.
  const Clip walk = read_bvh_file(test::shared_data("cmu/131_02.bvh"));
  CHECK(forward_cosine(walk, match_profile(walk.skeleton)) > 0.95);
}

TEST_CASE("the heuristic recovers the built-in profiles of renamed skeletons") {
  // Odd rest poses lay every bone along +X; the spine, not world +Y, gives the hip's up.
  SECTION("LaFAN1") {
    Clip clip = read_bvh_file(test::shared_data(kLafanRun));
    clip.skeleton.joints[9].name = "Back";  // Spine: no built-in profile matches any more
    const SkeletonProfile p = match_profile(clip.skeleton);
    CHECK_FALSE(p.known);
    CHECK(p.hip == 0);
    CHECK(glm::dot(p.forward, dvec3(0, 1, 0)) > 0.99);
    CHECK(forward_cosine(clip, p) > 0.8);
  }
  SECTION("Bandai Namco") {
    Clip clip = read_bvh_file(bandai(2, "dataset-2_walk_normal_001.bvh"));
    clip.skeleton.joints[0].name = "Root";
    const SkeletonProfile p = match_profile(clip.skeleton);
    CHECK_FALSE(p.known);
    CHECK(p.hip == 1);  // Hips, not the static joint_Root above it nor the Chest with arms
    CHECK(glm::dot(p.forward, dvec3(0, 0, 1)) > 0.99);
    CHECK(forward_cosine(clip, p) > 0.95);
  }
}

TEST_CASE("the heuristic reads the usual ways of naming sides") {
  // Blender-style names, a hip without position channels under a moving reference node.
  Skeleton s;
  s.joints = {joint("Reference", -1, {0, 0, 0}, true), joint("pelvis", 0, {0, 90, 0}),
              joint("thigh.L", 1, {9, 0, 0}),          joint("shin.L", 2, {0, -45, 0}),
              joint("thigh.R", 1, {-9, 0, 0}),         joint("shin.R", 4, {0, -45, 0}),
              joint("spine", 1, {0, 10, 0})};
  SkeletonProfile p = match_profile(s);
  CHECK(p.hip == 1);
  CHECK(glm::length(p.forward - dvec3(0, 0, 1)) < 1e-12);
  CHECK_FALSE(contains(p.message, "with position channels"));

  // l_/r_ prefixes on a skeleton turned to face +X (its left at -Z); the hip moves, and it
  // is higher than the chest, which has a left and a right limb too.
  s.joints = {joint("root", -1, {0, 0, 0}), joint("hip", 0, {0, 90, 0}, true),
              joint("l_hip", 1, {0, 0, -9}), joint("r_hip", 1, {0, 0, 9}),
              joint("chest", 1, {0, 30, 0}), joint("l_arm", 4, {0, 0, -15}),
              joint("r_arm", 4, {0, 0, 15})};
  p = match_profile(s);
  CHECK(p.hip == 1);
  CHECK(glm::length(p.forward - dvec3(1, 0, 0)) < 1e-12);
  CHECK(contains(p.message, "with position channels"));
}

TEST_CASE("the heuristic refuses a skeleton without a left and a right leg") {
  Skeleton s;
  s.joints = {joint("Hips", -1, {0, 0, 0}, true), joint("LowerBack", 0, {0, 10, 0}),
              joint("Lhand", 0, {5, 0, 0}), joint("Rhand", 0, {-5, 0, 0})};
  CHECK_THROWS_AS(match_profile(s), Error);
  CHECK_THROWS_WITH(match_profile(s), Catch::Contains("cannot find the hips"));

  // Legs that sit on top of each other give no lateral direction.
  s.joints = {joint("Hips", -1, {0, 0, 0}, true), joint("LeftLeg", 0, {0, -40, 0}),
              joint("RightLeg", 0, {0, -40, 0})};
  CHECK_THROWS_WITH(match_profile(s), Catch::Contains("coincide"));
}

TEST_CASE("the heuristic's forward axis does not depend on the scale, up to offsets of 1e308") {
  // Found by fuzz_bvh_info (fuzz-regressions/fuzz_bvh_info/huge_offsets_overflow_the_heuristic.bvh):
  // the sums of offsets along the legs, and their squared lengths, overflowed to infinity and
  // the forward axis came out NaN. The heuristic now scales huge offsets down first.
  const auto skeleton = [](double scale) {
    Skeleton s;
    s.joints = {joint("Hips", -1, {0, 0, 0}, true),        joint("LeftUpLeg", 0, {9 * scale, 0, 0}),
                joint("LeftLeg", 1, {0, -40 * scale, 0}),  joint("RightUpLeg", 0, {-9 * scale, 0, 0}),
                joint("RightLeg", 3, {0, -40 * scale, 0}), joint("Spine", 0, {0, 10 * scale, 0}),
                joint("Chest", 5, {0, 10 * scale, 0})};
    return s;
  };
  const SkeletonProfile reference = match_profile(skeleton(1.0));
  CHECK(glm::length(reference.forward - dvec3(0, 0, 1)) < 1e-12);
  for (const double scale : {1e-3, 1e90, 1e100, 1e150, 1e200, 1e300, 1e306}) {
    INFO("scale " << scale);
    const SkeletonProfile p = match_profile(skeleton(scale));
    CHECK(p.hip == reference.hip);
    CHECK(glm::length(p.forward - reference.forward) < 1e-12);
  }
  // The fuzz input itself: legs at ±1e308, the largest doubles there are.
  const Clip clip = parse_bvh(test::read_text(test::test_data("fuzz-regressions/fuzz_bvh_info/huge_offsets_overflow_the_heuristic.bvh")),
                              "huge.bvh");
  const SkeletonProfile p = match_profile(clip.skeleton);
  CHECK(std::isfinite(p.forward.x));
  CHECK(std::abs(glm::length(p.forward) - 1.0) < 1e-12);
}
