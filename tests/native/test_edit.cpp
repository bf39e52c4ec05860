// Editing a clip (edit.hpp) on real takes: poses, rigid moves, reaching, joining.
#include <catch2/catch.hpp>

#include <cmath>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "silk/bvh.hpp"
#include "silk/edit.hpp"
#include "silk/error.hpp"
#include "silk/inbetween.hpp"
#include "silk/kinematics.hpp"
#include "silk/metrics.hpp"
#include "silk/model_file.hpp"
#include "silk/rotation.hpp"
#include "synthetic_rig.hpp"
#include "test_support.hpp"

using namespace silk;

namespace {

const double kPi = 3.14159265358979323846;

Clip walk() { return read_bvh_file(test::source_path("samples/bandai/dataset-2_walk_normal_001.bvh")); }
Clip run() { return read_bvh_file(test::source_path("samples/bandai/dataset-2_run_normal_001.bvh")); }

const std::shared_ptr<const SilkModel>& shipped_model() {
  static const auto model = std::make_shared<const SilkModel>(read_model_file(test::source_path("models/silk-small-bandai.safetensors")));
  return model;
}

std::string refusal(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

double degrees(const dquat& a, const dquat& b) { return turn_angle(a, b) * 180.0 / kPi; }

}  // namespace

TEST_CASE("set_pose replaces one frame, normalising rotations near unit length and refusing others") {
  Clip clip = walk();
  const Clip before = clip;
  const int J = clip.skeleton.size();
  std::vector<dquat> r(clip.local.rotations.begin() + 50 * J, clip.local.rotations.begin() + 51 * J);
  std::vector<dvec3> p(clip.local.positions.begin() + 50 * J, clip.local.positions.begin() + 51 * J);
  for (dquat& q : r) q *= 1.0009;  // within the tolerance: normalised
  set_pose(clip, 10, r, p);
  for (int j = 0; j < J; ++j) {
    CHECK(glm::length(clip.local.rotation(10, j)) == Approx(1.0).margin(1e-15));
    CHECK(degrees(clip.local.rotation(10, j), before.local.rotation(50, j)) < 1e-9);
    CHECK(clip.local.rotation(11, j) == before.local.rotation(11, j));
  }
  r[3] *= 1.01;
  CHECK_THAT(refusal([&] { set_pose(clip, 10, r, p); }), Catch::Contains("'" + clip.skeleton.joints[3].name + "' has length 1.01"));
  r[3] /= 1.01;
  CHECK_THAT(refusal([&] { set_pose(clip, clip.frames(), r, p); }), Catch::Contains("not within the clip's"));
  r.pop_back();
  CHECK_THAT(refusal([&] { set_pose(clip, 10, r, p); }), Catch::Contains("each of the 22 joints, got 21 and 22"));
}

TEST_CASE("set_pose refuses a position a joint without position channels cannot hold") {
  Clip clip = read_bvh_file(test::shared_data("lafan1-excerpts/walk1_subject1__frames0-1799.bvh"));
  const int J = clip.skeleton.size();
  std::vector<dquat> r(clip.local.rotations.begin(), clip.local.rotations.begin() + J);
  std::vector<dvec3> p(clip.local.positions.begin(), clip.local.positions.begin() + J);
  const int knee = clip.skeleton.find("LeftLeg");
  p[knee].x += 1.0;
  CHECK_THAT(refusal([&] { set_pose(clip, 0, r, p); }), Catch::Contains("'LeftLeg' has no position channels"));
  p[knee].x -= 1.0;
  Clip fixed = clip;
  fixed.skeleton.joints[knee].channels.clear();  // a joint without rotation channels cannot turn
  r[knee] = glm::normalize(r[knee] * glm::angleAxis(0.3, dvec3(1, 0, 0)));
  CHECK_THAT(refusal([&] { set_pose(fixed, 0, r, p); }), Catch::Contains("'LeftLeg' has no rotation channels"));
  r[knee] = clip.local.rotation(0, knee);
  p[0].x += 100.0;  // the root has them
  set_pose(clip, 0, r, p);
  CHECK(clip.local.position(0, 0).x == p[0].x);
}

TEST_CASE("turn_joint turns a joint in the world: its global rotation R·G, what hangs below it with it, nothing else") {
  const Clip before = walk();
  const Skeleton& s = before.skeleton;
  const int J = s.size(), elbow = s.find("LowerArm_L"), hand = s.find("Hand_L");
  REQUIRE(elbow >= 0);
  REQUIRE(s.joints[hand].parent == elbow);
  const auto below = [&](int j, int top) {
    for (int k = j; k >= 0; k = s.joints[k].parent)
      if (k == top) return true;
    return false;
  };
  const Poses g0 = forward_kinematics(s, before.local);
  const dquat R = glm::angleAxis(0.8, glm::normalize(dvec3(0.3, 1.0, -0.4)));
  // The elbow (whose parents are turned: a local turn would miss) and the root (no parent).
  for (const int top : {elbow, 0}) {
    Clip clip = before;
    turn_joint(clip, 50, top, R);
    const Poses g1 = forward_kinematics(s, clip.local);
    for (int f = 0; f < clip.frames(); ++f)
      for (int j = 0; j < J; ++j) {
        INFO("joint " << s.joints[j].name << ", frame " << f << ", turned " << s.joints[top].name);
        if (f != 50 || j != top) REQUIRE(clip.local.rotation(f, j) == before.local.rotation(f, j));
        if (f != 50) continue;
        if (below(j, top)) {
          REQUIRE(degrees(g1.rotation(f, j), R * g0.rotation(f, j)) < 1e-7);
          const dvec3 pivot = g0.position(f, top);
          REQUIRE(glm::length(g1.position(f, j) - (pivot + R * (g0.position(f, j) - pivot))) < 1e-9 * (1.0 + glm::length(pivot)));
        } else {
          REQUIRE(g1.rotation(f, j) == g0.rotation(f, j));
          REQUIRE(g1.position(f, j) == g0.position(f, j));
        }
      }
    CHECK(degrees(g1.rotation(50, top), g0.rotation(50, top)) > 45.0);
    CHECK(glm::length(clip.local.rotation(50, top)) == Approx(1.0).margin(1e-15));
  }
  // A turn near unit length is normalised: the same turn.
  Clip near = before, exact = before;
  turn_joint(near, 50, hand, R * 1.0009);
  turn_joint(exact, 50, hand, R);
  CHECK(degrees(near.local.rotation(50, hand), exact.local.rotation(50, hand)) < 1e-9);
}

TEST_CASE("turn_joint refuses a frame, a joint or a turn it cannot take, and a joint without rotation channels, leaving the clip") {
  Clip clip = walk();
  const Clip before = clip;
  const dquat R = glm::angleAxis(0.5, dvec3(1, 0, 0));
  CHECK(refusal([&] { turn_joint(clip, clip.frames(), 3, R); }) == "turn joint: frames 273 to 273 are not within the clip's 273 frames");
  CHECK(refusal([&] { turn_joint(clip, -1, 3, R); }) == "turn joint: frames -1 to -1 are not within the clip's 273 frames");
  CHECK(refusal([&] { turn_joint(clip, 5, 22, R); }) == "turn joint: the clip has no joint 22: its 22 joints are 0 to 21");
  CHECK(refusal([&] { turn_joint(clip, 5, -1, R); }) == "turn joint: the clip has no joint -1: its 22 joints are 0 to 21");
  CHECK_THAT(refusal([&] { turn_joint(clip, 5, 3, R * 1.01); }),
             Catch::Contains("turn joint: the turn of '" + clip.skeleton.joints[3].name + "' has length 1.01"));
  CHECK_THAT(refusal([&] { turn_joint(clip, 5, 3, dquat(std::nan(""), 0, 0, 0)); }), Catch::Contains("has length nan"));
  CHECK(clip.local.rotations == before.local.rotations);
  Clip fixed = clip;
  const int knee = fixed.skeleton.find("LowerLeg_L");
  fixed.skeleton.joints[knee].channels.clear();
  CHECK(refusal([&] { turn_joint(fixed, 5, knee, R); }) == "turn joint: 'LowerLeg_L' has no rotation channels, so it cannot turn");
  turn_joint(fixed, 5, knee, dquat(1, 0, 0, 0));  // no turn: nothing to hold
  CHECK(fixed.local.rotations == before.local.rotations);
}

TEST_CASE("move_frames moves a frame range as one rigid motion on the ground") {
  Clip clip = walk();
  const Poses before = forward_kinematics(clip.skeleton, clip.local);
  const dvec3 pivot(30.0, 0.0, -20.0), shift(100.0, 55.0, 40.0);  // the vertical part is dropped
  move_frames(clip, 40, clip.frames() - 1, dvec3(0, 1, 0), pivot, kPi / 2, shift);
  const Poses after = forward_kinematics(clip.skeleton, clip.local);
  const dquat turn = glm::angleAxis(kPi / 2, dvec3(0, 1, 0));
  for (int f = 0; f < clip.frames(); ++f)
    for (int j = 0; j < clip.skeleton.size(); ++j) {
      const dvec3 want = f < 40 ? before.position(f, j) : pivot + turn * (before.position(f, j) - pivot) + dvec3(100.0, 0.0, 40.0);
      REQUIRE(glm::length(after.position(f, j) - want) < 1e-9);
      if (j > 1) REQUIRE(clip.local.rotation(f, j) == walk().local.rotation(f, j));  // only the root moves
    }
  CHECK_THAT(refusal([&] { move_frames(clip, 5, 2, dvec3(0, 1, 0), pivot, 0.0, shift); }), Catch::Contains("frames 5 to 2"));
  Clip fixed = clip;
  fixed.skeleton.joints[0].channels.clear();  // a root without channels cannot move
  CHECK_THAT(refusal([&] { move_frames(fixed, 0, 3, dvec3(0, 1, 0), pivot, 0.0, shift); }), Catch::Contains("no position channels"));
}

TEST_CASE("reach puts a hand or a foot on the target, bending the limb as it bends") {
  Clip clip = walk();
  const BodyMapping mapping = map_skeleton(clip);
  const Poses before = forward_kinematics(clip.skeleton, clip.local);
  for (LimbEnd end : {LimbEnd::LeftHand, LimbEnd::RightHand, LimbEnd::LeftFoot, LimbEnd::RightFoot}) {
    INFO(to_string(end));
    CHECK(parse_limb_end(to_string(end)) == end);
    const LimbJoints& side = mapping.side(end == LimbEnd::LeftHand || end == LimbEnd::LeftFoot ? 0 : 1);
    const bool arm = end == LimbEnd::LeftHand || end == LimbEnd::RightHand;
    const int upper = arm ? side.upper_arm : side.thigh, middle = arm ? side.forearm : side.shin, tip = arm ? side.hand : side.foot;
    const int f = 30;
    Clip edited = clip;
    const dvec3 target = before.position(f, tip) + dvec3(8.0, 5.0, 6.0);
    reach(edited, mapping, f, end, target);
    const Poses after = forward_kinematics(edited.skeleton, edited.local);
    CHECK(glm::length(after.position(f, tip) - target) < 1e-6);
    CHECK(degrees(after.rotation(f, tip), before.rotation(f, tip)) < 1e-6);  // the hand or foot keeps its turn
    // The bend stays on its side: the knee or elbow sticks out of the line from the limb's
    // root to its end in about the same direction as before.
    const auto bend = [&](const Poses& p) {
      const dvec3 line = glm::normalize(p.position(f, tip) - p.position(f, upper));
      const dvec3 out = p.position(f, middle) - p.position(f, upper);
      return glm::normalize(out - glm::dot(out, line) * line);
    };
    CHECK(glm::dot(bend(after), bend(before)) > std::cos(30.0 * kPi / 180.0));
    CHECK(glm::length(after.position(f, upper) - before.position(f, upper)) < 1e-9);
    for (int g = 0; g < clip.frames(); ++g)
      if (g != f) REQUIRE(edited.local.rotation(g, middle) == clip.local.rotation(g, middle));
    // Out of reach: the limb straightens toward the target.
    const dvec3 far = before.position(f, upper) + 500.0 * glm::normalize(target - before.position(f, upper));
    reach(edited, mapping, f, end, far);
    const Poses straight = forward_kinematics(edited.skeleton, edited.local);
    const dvec3 a = straight.position(f, upper), b = straight.position(f, middle), c = straight.position(f, tip);
    CHECK(glm::length(glm::cross(glm::normalize(b - a), glm::normalize(far - a))) < 1e-3);
    CHECK(glm::length(glm::cross(glm::normalize(c - a), glm::normalize(far - a))) < 1e-3);
  }
  CHECK_THAT(refusal([] { parse_limb_end("left knee"); }), Catch::Contains("expected left hand, right hand, left foot or right foot"));
}

TEST_CASE("reach refuses a limb with a joint between its parts, naming them") {
  test::RigSpec spec;
  spec.kind = "twist";
  spec.twist = true;
  const Clip rig = test::make_synthetic_rig(walk(), spec).clip;
  const BodyMapping mapping = map_skeleton(rig);
  Clip edited = rig;
  CHECK_THAT(refusal([&] { reach(edited, mapping, 3, LimbEnd::LeftHand, dvec3(0.0, 100.0, 20.0)); }),
             Catch::Contains("left hand's limb") && Catch::Contains("two-bone IK needs a chain of two bones"));
  reach(edited, mapping, 3, LimbEnd::LeftFoot, dvec3(10.0, 10.0, 10.0));  // the legs have no twist joints
}

TEST_CASE("resample keeps the motion at the times both rates share") {
  const Clip clip = walk();
  const Clip fast = resample(clip, clip.frame_time / 4);
  CHECK(fast.frames() == 4 * (clip.frames() - 1) + 1);
  const Clip back = resample(fast, clip.frame_time);
  REQUIRE(back.frames() == clip.frames());
  for (int f = 0; f < clip.frames(); ++f)
    for (int j = 0; j < clip.skeleton.size(); ++j) {
      REQUIRE(degrees(back.local.rotation(f, j), clip.local.rotation(f, j)) < 1e-6);
      REQUIRE(glm::length(back.local.position(f, j) - clip.local.position(f, j)) < 1e-9);
    }
  CHECK(resample(clip, 1.0 / 24.0).frames() == 1 + static_cast<int>(std::floor((clip.frames() - 1) * 24.0 / 30.0 + 1e-9)));
  // Rates no clip has, and one that would make more frames than memory holds, are refused.
  CHECK_THROWS_WITH(resample(clip, 0.0), Catch::Contains("resample: expected a frame time from 1e-05 to 3600 s, found 0"));
  CHECK_THROWS_WITH(resample(clip, 1e-300), Catch::Contains("found 1e-300"));
  Clip slow = clip;
  slow.frame_time = 1.0;  // a minute or more of frames a second apart, at 100,000 fps
  CHECK_THROWS_WITH(resample(slow, 1e-5), Catch::Contains("would be more than a million"));
}

TEST_CASE("join_clips places the second take where and facing as the first ends, and SILK fills the transition") {
  Clip first = walk();
  first.local = first.local.slice(0, 60);
  Clip second = run();
  // Turn and move the second take far away: the join must bring it back.
  move_frames(second, 0, second.frames() - 1, dvec3(0, 1, 0), dvec3(0.0), 2.0, dvec3(-300.0, 0.0, 500.0));
  const BodyMapping m = map_skeleton(first);
  const JoinedClips joined = join_clips(first, m, second, m, 30);
  REQUIRE(joined.clip.frames() == 60 + 30 + second.frames());
  CHECK(joined.transition_start == 60);
  CHECK(joined.keys.size() == std::size_t(60 + second.frames()));
  const Poses g = forward_kinematics(joined.clip.skeleton, joined.clip.local);
  const Poses ga = forward_kinematics(first.skeleton, first.local);
  // Facing: the hips' forward axis on the ground at the first frame of b is a's at its end.
  const auto facing = [&](const Poses& p, int f) {
    dvec3 v = p.rotation(f, m.hips) * m.forward;
    v.y = 0.0;
    return glm::normalize(v);
  };
  CHECK(glm::length(facing(g, 90) - facing(ga, 59)) < 1e-9);
  // Where: a's end advanced by its speed over its last five frames, for 31 frames.
  dvec3 v = (ga.position(59, m.hips) - ga.position(54, m.hips)) / 5.0;
  v.y = 0.0;
  dvec3 want = ga.position(59, m.hips) + 31.0 * v;
  want.y = g.position(90, m.hips).y;
  CHECK(glm::length(g.position(90, m.hips) - want) < 1e-6);
  for (int j = 1; j < first.skeleton.size(); ++j) CHECK(joined.clip.local.rotation(90, j) == second.local.rotation(0, j));

  InbetweenOptions options;
  options.model = shipped_model();
  const InbetweenResult filled = inbetween(joined.clip, joined.keys, options);
  const Poses gf = forward_kinematics(filled.clip.skeleton, filled.clip.local);
  // The transition covers the ground between the takes without a jump.
  double largest = 0.0;
  for (int f = 60; f <= 90; ++f) largest = std::max(largest, glm::length(gf.position(f, m.hips) - gf.position(f - 1, m.hips)));
  double capture = 0.0;
  const Poses gr = forward_kinematics(second.skeleton, second.local);
  for (int f = 1; f < second.frames(); ++f) capture = std::max(capture, glm::length(gr.position(f, m.hips) - gr.position(f - 1, m.hips)));
  CHECK(largest < 1.5 * capture);
}

TEST_CASE("join_clips retargets a take of another rig and rate onto the first, and refuses it without the model") {
  Clip first = walk();
  first.local = first.local.slice(0, 60);
  const Clip lafan = read_bvh_file(test::shared_data("lafan1-excerpts/run1_subject5__frames0-1799.bvh"));
  Clip second = resample(lafan, lafan.frame_time / 2);  // 60 fps
  second.local = second.local.slice(0, 240);
  const BodyMapping m = map_skeleton(first), ml = map_skeleton(second);
  CHECK_THAT(refusal([&] { join_clips(first, m, second, ml, 30); }), Catch::Contains("skeleton is not the first's"));
  const auto rig = std::make_shared<const ModelRig>(model_rig(*shipped_model()));
  const JoinedClips joined = join_clips(first, m, second, ml, 30, rig);
  CHECK(joined.clip.skeleton.names() == first.skeleton.names());
  CHECK(joined.clip.frames() == 60 + 30 + 120);
  // LaFAN1 prints its frame time as 0.033333, Bandai Namco as 0.0333333: one rate, not resampled.
  const JoinedClips same_rate = join_clips(first, m, lafan, map_skeleton(lafan), 30, rig);
  CHECK(same_rate.clip.frames() == 60 + 30 + lafan.frames());
  // The run stands on the walk's ground at the walk's hip height, give or take the stride.
  const Poses g = forward_kinematics(joined.clip.skeleton, joined.clip.local);
  double hips = 0.0, walk_hips = 0.0;
  for (int f = 90; f < joined.clip.frames(); ++f) hips += g.position(f, m.hips).y / 120.0;
  for (int f = 0; f < 60; ++f) walk_hips += g.position(f, m.hips).y / 60.0;
  CHECK(hips == Approx(walk_hips).epsilon(0.15));
  InbetweenOptions options;
  options.model = shipped_model();
  const InbetweenResult filled = inbetween(joined.clip, joined.keys, options);
  CHECK(filled.gaps.size() == 1);
}
