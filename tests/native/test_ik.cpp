// Two-bone IK, foot contacts and foot locking (ik.hpp).
#include <catch2/catch.hpp>

#include <cmath>
#include <map>
#include <memory>
#include <tuple>

#include "silk/bvh.hpp"
#include "silk/ik.hpp"
#include "silk/inbetween.hpp"
#include "silk/kinematics.hpp"
#include "silk/metrics.hpp"
#include "silk/model_file.hpp"
#include "silk/profile.hpp"
#include "test_support.hpp"

using namespace silk;

namespace {

bool finite(const dquat& q) { return std::isfinite(q.w + q.x + q.y + q.z); }

// A chain root → upper → middle → end, bones along +X of lengths l1 and l2, the middle joint
// bent by `bend` degrees about +Z and the upper by −bend/2 (the knee points toward −Y).
Skeleton chain_skeleton(double l1, double l2) {
  Skeleton s;
  s.joints.push_back({"root", -1, dvec3(0.0), {}, false, dvec3(0.0)});
  s.joints.push_back({"upper", 0, dvec3(0.0), {}, false, dvec3(0.0)});
  s.joints.push_back({"middle", 1, dvec3(l1, 0, 0), {}, false, dvec3(0.0)});
  s.joints.push_back({"end", 2, dvec3(l2, 0, 0), {}, false, dvec3(0.0)});
  return s;
}

Poses chain_pose(const Skeleton& s, double bend_degrees) {
  Poses p(1, s.size());
  for (int j = 0; j < s.size(); ++j) {
    p.rotation(0, j) = dquat(1, 0, 0, 0);
    p.position(0, j) = s.joints[j].offset;
  }
  p.rotation(0, 1) = axis_quat(Axis::Z, -bend_degrees / 2);
  p.rotation(0, 2) = axis_quat(Axis::Z, bend_degrees);
  return p;
}

const Limb kChain{1, 2, 3};

std::string sample(const std::string& name) { return test::source_path("samples/bandai/" + name); }

}  // namespace

TEST_CASE("two-bone IK reaches a reachable target exactly and keeps the bone lengths") {
  const Skeleton s = chain_skeleton(40, 35);
  for (const dvec3& target : {dvec3(50, 10, 5), dvec3(20, -30, 10), dvec3(-10, 5, 30), dvec3(0, 0, 74)}) {
    Poses p = chain_pose(s, 30);
    solve_limb(p, s, 0, kChain, target);
    const Poses g = forward_kinematics(s, p);
    INFO("target " << target.x << " " << target.y << " " << target.z);
    CHECK(glm::length(g.position(0, 3) - target) < 1e-9);
    CHECK(glm::length(g.position(0, 2) - g.position(0, 1)) == Approx(40).epsilon(1e-12));
    CHECK(glm::length(g.position(0, 3) - g.position(0, 2)) == Approx(35).epsilon(1e-12));
  }
}

TEST_CASE("two-bone IK keeps the end's global rotation and the bend side of the pole") {
  const Skeleton s = chain_skeleton(40, 35);
  Poses p = chain_pose(s, 40);
  const dquat end_before = forward_kinematics(s, p).rotation(0, 3);
  solve_limb(p, s, 0, kChain, dvec3(45, -5, 8));
  const Poses g = forward_kinematics(s, p);
  const dquat end_after = g.rotation(0, 3);
  CHECK(std::abs(glm::dot(end_before, end_after)) == Approx(1.0).epsilon(1e-12));
  // The knee bent toward −Y before; it still lies on the −Y side of the line hip → target.
  const dvec3 a = g.position(0, 1), b = g.position(0, 2), t = g.position(0, 3);
  const dvec3 u = glm::normalize(t - a);
  const dvec3 side = (b - a) - glm::dot(b - a, u) * u;
  CHECK(side.y < -1.0);

  // A hint of the opposite sign (the hinge is +Z here) decides the side of a straight limb but
  // leaves a clearly bent one on its own: switching a bent limb's plane to the hint's side
  // turned the whole limb about its line at once (an upper arm 86-120° in a frame).
  const auto knee_after = [&](double bend) {
    const Poses g0 = forward_kinematics(s, chain_pose(s, bend));
    dquat gu = g0.rotation(0, 1), gm = g0.rotation(0, 2);
    const dvec3 a0 = g0.position(0, 1), b0 = g0.position(0, 2), c0 = g0.position(0, 3);
    solve_two_bone(a0, b0, c0, dvec3(60, 0, 0), dvec3(0, 0, -1), gu, gm);
    const dvec3 knee = a0 + gu * s.joints[2].offset;
    CHECK(glm::length(knee + gm * s.joints[3].offset - dvec3(60, 0, 0)) < 1e-9);
    return knee;
  };
  CHECK(knee_after(40).y < -1.0);
  CHECK(knee_after(0).y > 1.0);
  CHECK(knee_after(-40).y > 1.0);
}

namespace {

// solve_two_bone on a limb a → b → c whose joints' global rotations are the identity: the new
// middle and end positions.
std::pair<dvec3, dvec3> solved(const dvec3& a, const dvec3& b, const dvec3& c, const dvec3& target,
                               const dvec3& hinge, dquat* upper = nullptr) {
  dquat gu(1, 0, 0, 0), gm(1, 0, 0, 0);
  solve_two_bone(a, b, c, target, hinge, gu, gm);
  if (upper) *upper = gu;
  const dvec3 knee = a + gu * (b - a);
  return {knee, knee + gm * (c - b)};
}

// The shortest-arc rotation from direction v to direction w (not opposite).
dquat arc(const dvec3& v, const dvec3& w) {
  const dvec3 axis = glm::cross(glm::normalize(v), glm::normalize(w));
  return glm::angleAxis(std::atan2(glm::length(axis), glm::dot(glm::normalize(v), glm::normalize(w))),
                        glm::normalize(axis));
}

// The hinge of a limb's positions, (b − a) × (c − b) normalised.
dvec3 hinge_of(const dvec3& a, const dvec3& b, const dvec3& c) { return glm::normalize(glm::cross(b - a, c - b)); }

}  // namespace

TEST_CASE("two-bone IK: a nearly straight limb bends to its hint's side, whatever its noise") {
  // A straight limb along +X whose middle joint is off the line by 1e-4 in every direction (the
  // rounding and the network's error of a straight knee), bent toward a target closer than its
  // length. With the hint +Z the knee goes to −Y (n = u × m) every time, to within the noise;
  // without one it follows the noise (its own plane), which the old rule let flip.
  const dvec3 a(0.0), c(75, 0, 0), target(60, 0, 5);
  std::vector<dvec3> knees;
  for (int k = 0; k < 64; ++k) {
    const double angle = 2.0 * 3.14159265358979 * k / 64.0;
    const dvec3 off = 1e-4 * dvec3(0.0, std::cos(angle), std::sin(angle));
    const dvec3 b = dvec3(40, 0, 0) + off;
    const auto [knee, end] = solved(a, b, c, target, dvec3(0, 0, 1));
    INFO("noise at " << k * 360 / 64 << " deg");
    CHECK(glm::length(end - target) < 1e-9);
    CHECK(knee.y < -10.0);
    knees.push_back(knee);
    const auto [own_knee, own_end] = solved(a, b, c, target, dvec3(0.0));
    CHECK(glm::length(own_end - target) < 1e-9);
    CHECK(glm::dot(own_knee - a, glm::normalize(off)) > 10.0);
  }
  for (const dvec3& knee : knees) CHECK(glm::length(knee - knees.front()) < 1e-2);
}

TEST_CASE("two-bone IK turns a nearly straight limb by its swing alone, with or without a hint") {
  // Straightened toward an unreachable target, the upper joint turns by the shortest arc from
  // the old line to the new one: no twist about the limb, whichever way the noise bends it
  // (the old rule took the new plane from the noise and twisted a leg by up to 180°).
  const dvec3 a(0.0), c(75, 0, 0);
  for (const dvec3& target : {dvec3(0, 200, 30), dvec3(-50, -120, 80), dvec3(150, 10, 0)})
    for (const dvec3& hint : {dvec3(0.0), dvec3(0, 0, 1), dvec3(1, 1, 1)})
      for (int k = 0; k < 16; ++k) {
        const double angle = 2.0 * 3.14159265358979 * k / 16.0;
        const dvec3 b = dvec3(40, 0, 0) + 1e-4 * dvec3(0.0, std::cos(angle), std::sin(angle));
        dquat upper;
        const auto [knee, end] = solved(a, b, c, target, hint, &upper);
        const dvec3 u = glm::normalize(target);
        const dquat swing = arc(c - a, u);
        INFO("target " << target.x << " " << target.y << " " << target.z << ", hint " << hint.x << " " << hint.y
                       << " " << hint.z << ", noise at " << k * 360 / 16 << " deg");
        CHECK(std::abs(glm::dot(upper, swing)) > std::cos(1e-3));  // within 0.1°
        CHECK(glm::length(end - a - 75.0 * u) < 1e-6);
      }
}

TEST_CASE("two-bone IK: a bent limb keeps its own plane, carried by the swing") {
  // Bent 40° (hinge +Z, knee toward −Y), with a hint 60° off its hinge on the same side: the
  // limb's own plane wins, turned by the shortest arc from the old line to the new.
  const Skeleton s = chain_skeleton(40, 35);
  const Poses g = forward_kinematics(s, chain_pose(s, 40));
  const dvec3 a = g.position(0, 1), b = g.position(0, 2), c = g.position(0, 3);
  const dvec3 own = hinge_of(a, b, c);
  REQUIRE(own.z > 0.999);
  for (const dvec3& hint : {dvec3(0, 0.866, 0.5), dvec3(0, -0.866, 0.5), dvec3(0.0), dvec3(0, 0, 1)})
    for (const dvec3& target : {dvec3(45, -5, 8), dvec3(20, 40, -10), dvec3(0, 0, 60)}) {
      dquat gu = g.rotation(0, 1), gm = g.rotation(0, 2);
      solve_two_bone(a, b, c, target, hint, gu, gm);
      const dvec3 knee = a + gu * s.joints[2].offset, end = knee + gm * s.joints[3].offset;
      INFO("hint " << hint.x << " " << hint.y << " " << hint.z << ", target " << target.x << " " << target.y << " "
                   << target.z);
      CHECK(glm::length(end - target) < 1e-9);
      const dvec3 carried = arc(c - a, target - a) * own;
      CHECK(glm::length(hinge_of(a, knee, end) - carried) < 1e-9);
    }
}

TEST_CASE("two-bone IK straightens toward an unreachable target, and degenerate cases give no NaN") {
  const Skeleton s = chain_skeleton(40, 35);
  Poses p = chain_pose(s, 60);
  solve_limb(p, s, 0, kChain, dvec3(0, 300, 0));
  Poses g = forward_kinematics(s, p);
  CHECK(glm::length(g.position(0, 3) - dvec3(0, 75, 0)) < 1e-9);  // straight, toward it
  CHECK(glm::length(g.position(0, 2) - dvec3(0, 40, 0)) < 1e-9);

  // Too close: the limb folds as far as it can, |l1 − l2| from the upper joint.
  p = chain_pose(s, 60);
  solve_limb(p, s, 0, kChain, dvec3(1, 1, 0));
  g = forward_kinematics(s, p);
  CHECK(glm::length(g.position(0, 3) - g.position(0, 1)) == Approx(5).epsilon(1e-9));

  // The target at the upper joint itself, a straight limb, zero-length bones.
  for (const auto& [l1, l2, bend] : {std::tuple{40.0, 40.0, 0.0}, std::tuple{40.0, 40.0, 30.0}, std::tuple{0.0, 35.0, 20.0},
                                     std::tuple{40.0, 0.0, 20.0}, std::tuple{0.0, 0.0, 0.0}}) {
    const Skeleton z = chain_skeleton(l1, l2);
    for (const dvec3& target : {dvec3(0.0), dvec3(10, 0, 0), dvec3(0, 20, 5), dvec3(-80, 0, 0)}) {
      Poses q = chain_pose(z, bend);
      solve_limb(q, z, 0, kChain, target);
      const Poses h = forward_kinematics(z, q);
      for (int j = 0; j < z.size(); ++j) {
        CHECK(finite(h.rotation(0, j)));
        CHECK(std::isfinite(h.position(0, j).x + h.position(0, j).y + h.position(0, j).z));
      }
      CHECK(glm::length(h.position(0, 2) - h.position(0, 1)) == Approx(l1).margin(1e-9));
      CHECK(glm::length(h.position(0, 3) - h.position(0, 2)) == Approx(l2).margin(1e-9));
    }
  }
  // A straight limb toward a reachable target off its line bends (in some plane) and reaches it.
  p = chain_pose(s, 0);
  solve_limb(p, s, 0, kChain, dvec3(50, 20, 0));
  CHECK(glm::length(forward_kinematics(s, p).position(0, 3) - dvec3(50, 20, 0)) < 1e-9);

  // Hints of every kind on the degenerate limbs: none, a usual one, one along the limb (no
  // direction ⊥ it), a tiny one, a huge one.
  for (const auto& [l1, l2, bend] : {std::tuple{40.0, 40.0, 0.0}, std::tuple{40.0, 40.0, 30.0}, std::tuple{0.0, 35.0, 20.0},
                                     std::tuple{40.0, 0.0, 20.0}, std::tuple{0.0, 0.0, 0.0}, std::tuple{40.0, 35.0, 0.0}})
    for (const dvec3& hint : {dvec3(0.0), dvec3(0, 0, 1), dvec3(1, 0, 0), dvec3(1e-300, 0, 0), dvec3(0, 1e300, 0),
                             dvec3(std::nan(""), 0, 0)}) {
      const Skeleton z = chain_skeleton(l1, l2);
      for (const dvec3& target : {dvec3(0.0), dvec3(10, 0, 0), dvec3(0, 20, 5), dvec3(-80, 0, 0), dvec3(75, 0, 0)}) {
        Poses q = chain_pose(z, bend);
        solve_limb(q, z, 0, kChain, target, hint);
        const Poses h = forward_kinematics(z, q);
        for (int j = 0; j < z.size(); ++j) CHECK(finite(h.rotation(0, j)));
        CHECK(glm::length(h.position(0, 2) - h.position(0, 1)) == Approx(l1).margin(1e-9));
        CHECK(glm::length(h.position(0, 3) - h.position(0, 2)) == Approx(l2).margin(1e-9));
      }
    }
}

TEST_CASE("a limb's hinge from a real walk: the same in every part of it, and none for a straight limb") {
  const Clip clip = read_bvh_file(sample("dataset-2_walk_normal_001.bvh"));
  const IkRig rig = ik_rig(clip.skeleton, map_skeleton(clip), sampled_global(clip, 1 << 20));
  const Poses global = forward_kinematics(clip.skeleton, clip.local);
  for (const Limb& leg : {rig.limbs[rig.feet[0].limb], rig.limbs[rig.feet[1].limb]}) {
    const dvec3 whole = limb_hinge(clip.local, leg);
    CHECK(glm::length(whole) == Approx(1.0));
    // A knee is a hinge in the thigh's frame: every window of the walk gives the same axis, and
    // every clearly bent frame's own hinge is near it.
    for (int start = 0; start + 60 <= global.frames; start += 60) {
      const dvec3 part = limb_hinge(clip.local.slice(start, 60), leg);
      INFO(clip.skeleton.joints[leg.upper].name << ", frames from " << start);
      CHECK(glm::dot(part, whole) > std::cos(glm::radians(5.0)));
    }
    for (int f = 0; f < global.frames; ++f) {
      const dvec3 a = global.position(f, leg.upper), b = global.position(f, leg.middle), c = global.position(f, leg.end);
      const dvec3 bend = glm::cross(b - a, c - b) / (glm::length(b - a) * glm::length(c - b));
      if (glm::length(bend) < 0.5) continue;  // bent by 30° or more
      const dvec3 own = glm::conjugate(global.rotation(f, leg.upper)) * glm::normalize(bend);
      INFO(clip.skeleton.joints[leg.upper].name << ", frame " << f);
      CHECK(glm::dot(own, whole) > std::cos(glm::radians(20.0)));
    }
  }
  const Skeleton s = chain_skeleton(40, 35);
  CHECK(limb_hinge(chain_pose(s, 0), kChain) == dvec3(0.0));
  CHECK(glm::length(limb_hinge(chain_pose(s, 30), kChain) - dvec3(0, 0, 1)) < 1e-12);
}

TEST_CASE("IK modes parse by name; the rig comes from the mapping, its feet's heights from the clip") {
  CHECK(ik_mode_names() == std::vector<std::string>{"off", "limbs", "limbs+feet"});
  for (const std::string& name : ik_mode_names()) CHECK(to_string(parse_ik_mode(name)) == name);
  CHECK_THROWS_WITH(parse_ik_mode("feet"), Catch::Contains("expected off, limbs or limbs+feet"));

  const Clip clip = read_bvh_file(sample("dataset-2_walk_normal_001.bvh"));
  const IkRig rig = ik_rig(clip.skeleton, map_skeleton(clip), sampled_global(clip, 1 << 20));
  REQUIRE(rig.limbs.size() == 4);
  REQUIRE(rig.feet.size() == 2);
  CHECK(clip.skeleton.joints[rig.limbs[0].upper].name == "UpperLeg_L");
  CHECK(clip.skeleton.joints[rig.limbs[3].end].name == "Hand_R");
  for (const Foot& foot : rig.feet) {
    CHECK(rig.limbs[foot.limb].end == foot.ankle);
    CHECK(foot.toe == foot.ankle + 1);
    CHECK(foot.ankle_ground > foot.toe_ground);
  }
  CHECK(skating_joints(rig).size() == 4);
  // The capture's own standing heights: its ankles at 11.7 cm, its toes at 4.2.
  for (const Foot& foot : rig.feet) {
    CHECK(foot.ankle_ground == Approx(11.7).margin(0.1));
    CHECK(foot.toe_ground == Approx(4.2).margin(0.1));
  }
  // LaFAN1 (a rig the old profiles also knew) and CMU, whose hips carry zero-length joints.
  for (const char* file : {"lafan1-excerpts/walk1_subject1__frames0-1799.bvh", "cmu/131_01.bvh"}) {
    INFO(file);
    const Clip other = read_bvh_file(test::shared_data(file));
    const IkRig r = ik_rig(other.skeleton, map_skeleton(other), sampled_global(other, 256));
    CHECK(r.limbs.size() == 4);
    CHECK(r.feet.size() == 2);
  }
  // A limb with a joint between its bones (a twist joint) is left out, not solved wrongly.
  BodyMapping broken = map_skeleton(clip);
  broken.left.shin = broken.left.foot;
  CHECK(ik_rig(clip.skeleton, broken, sampled_global(clip, 64)).limbs.size() == 3);
}

TEST_CASE("touches on a real Bandai Namco walk alternate between the feet and are soft thresholds") {
  const Clip clip = read_bvh_file(sample("dataset-2_walk_normal_001.bvh"));
  const IkRig rig = ik_rig(clip.skeleton, map_skeleton(clip), sampled_global(clip, 1 << 20));
  const Poses global = forward_kinematics(clip.skeleton, clip.local);
  const std::vector<FootTouch> touches = foot_touches(global, rig);
  const auto down = [](const FootTouch& t) { return std::max(t.ankle, t.toe) > 0.5; };
  // Count the changes of "which foot alone is down": walking swaps it at every step.
  int swaps = 0, left_only = 0, right_only = 0, none = 0, both = 0, between = 0;
  int last = -1;
  for (int f = 0; f < global.frames; ++f) {
    const bool l = down(touches[2 * f]), r = down(touches[2 * f + 1]);
    if (l && !r) ++left_only;
    if (r && !l) ++right_only;
    if (!l && !r) ++none;
    const int alone = l && !r ? 0 : r && !l ? 1 : -1;
    if (alone >= 0 && last >= 0 && alone != last) ++swaps;
    if (alone >= 0) last = alone;
    for (const FootTouch& t : {touches[2 * f], touches[2 * f + 1]}) {
      CHECK(t.ankle >= 0.0);
      CHECK(t.ankle <= 1.0);
      CHECK(t.toe >= 0.0);
      CHECK(t.toe <= 1.0);
      both += t.ankle > 0.5 && t.toe > 0.5;  // flat-foot frames: heel and toe down together
      between += t.ankle > 0.05 && t.ankle < 0.95;
    }
  }
  INFO("frames " << global.frames << ", left only " << left_only << ", right only " << right_only << ", none "
                 << none << ", swaps " << swaps << ", flat " << both << ", ankle partly down " << between);
  CHECK(swaps >= 6);
  CHECK(left_only > global.frames / 10);
  CHECK(right_only > global.frames / 10);
  CHECK(none < global.frames / 4);  // walking: a foot is nearly always down
  CHECK(both > global.frames / 10);
  CHECK(between > global.frames / 20);  // a foot lands and lifts through partial touches
  // No softness is the hard threshold; softness only spreads it: a joint surely down (or up)
  // with it is down (or up) without it, and one on the threshold touches by about a half.
  IkSettings hard;
  hard.contact_softness = 0.0;
  const std::vector<FootTouch> sharp = foot_touches(global, rig, hard);
  for (std::size_t k = 0; k < touches.size(); ++k) {
    CHECK((sharp[k].ankle == 0.0 || sharp[k].ankle == 1.0));
    if (touches[k].ankle > 0.5) CHECK(sharp[k].ankle == 1.0);
    if (touches[k].ankle < 0.5) CHECK(sharp[k].ankle == 0.0);
  }
}

// The foot placement as a function of the body's height: windows of a real walk whose gap is
// the interpolation baseline (it skates, so the placement works), raised by h from −3 to 3 cm
// in steps of 0.02 cm. Returns the largest change of a placed ankle or toe (the raise taken
// off) between neighbouring steps, per cm of raise.
double placement_gain(const Clip& clip, const IkRig& rig, int hips, const IkSettings& settings) {
  constexpr int kContext = 10, kGap = 30;
  constexpr double kStep = 0.02;
  std::vector<int> keys;
  for (int b = 0; b + kContext + kGap < clip.frames() && b < 400; b += kContext + kGap)
    for (int k = b; k < b + kContext; ++k) keys.push_back(k);
  keys.push_back(keys.back() + kGap + 1);
  InbetweenOptions interp;
  interp.method = InbetweenMethod::Interp;
  const InbetweenResult filled = inbetween(clip, keys, interp);
  double gain = 0.0;
  for (const Gap& g : filled.gaps) {
    const int first = g.start_key - (kContext - 1), span = kContext + g.length() + 1;
    std::vector<dvec3> last;
    for (int s = -150; s <= 150; ++s) {
      const double h = s * kStep;
      Poses window = filled.clip.local.slice(first, span);
      for (int f = 0; f < span; ++f) window.position(f, hips).y += h;
      const Poses before = forward_kinematics(clip.skeleton, window);
      std::vector<dvec3> predicted;
      for (int f = kContext; f < kContext + g.length(); ++f)
        for (int j = 0; j < clip.skeleton.size(); ++j) predicted.push_back(before.position(f, j));
      apply_ik(window, clip.skeleton, rig, kContext, kContext + g.length(), predicted, IkMode::LimbsFeet, settings);
      const Poses after = forward_kinematics(clip.skeleton, window);
      std::vector<dvec3> feet;
      for (int f = kContext; f < kContext + g.length(); ++f)
        for (const Foot& foot : rig.feet)
          for (const int j : {foot.ankle, foot.toe}) feet.push_back(after.position(f, j) - dvec3(0.0, h, 0.0));
      for (std::size_t k = 0; k < last.size(); ++k) gain = std::max(gain, glm::length(feet[k] - last[k]) / kStep);
      last = feet;
    }
  }
  return gain;
}

TEST_CASE("foot placement moves little when the body moves a little: touches are soft thresholds") {
  const Clip clip = read_bvh_file(sample("dataset-2_walk_normal_001.bvh"));
  const BodyMapping mapping = map_skeleton(clip);
  const IkRig rig = ik_rig(clip.skeleton, mapping, sampled_global(clip, 1 << 20));
  IkSettings hard;
  hard.contact_softness = 0.0;
  const double soft_gain = placement_gain(clip, rig, mapping.hips, {}), hard_gain = placement_gain(clip, rig, mapping.hips, hard);
  INFO("largest change of a placed foot per cm the body is raised: " << soft_gain << " with soft touches, " << hard_gain
                                                                      << " with yes/no contacts");
  // Yes/no contacts hold a foot or let it go as it crosses contact_height: centimetres at once
  // (873 cm per cm when written, 14 with soft touches).
  CHECK(hard_gain > 100.0);
  CHECK(soft_gain < 20.0);
}

TEST_CASE("IK on real in-betweens: outside frames untouched, bones exact, feet skate less") {
  const auto model = std::make_shared<const SilkModel>(read_model_file(test::source_path("models/silk-small-bandai.safetensors")));
  const Clip clip = read_bvh_file(sample("dataset-2_walk_normal_001.bvh"));
  const SkeletonProfile profile = model->profile();
  const IkRig rig = ik_rig(clip.skeleton, map_skeleton(clip), sampled_global(clip, 1 << 20));
  const std::vector<FootJoint> feet = skating_joints(rig);
  std::vector<int> parents = clip.skeleton.parents();
  std::vector<bool> moving(clip.skeleton.size(), false);
  for (int j = profile.hip; j >= 0; j = parents[j]) moving[j] = true;
  std::vector<dvec3> offsets;
  for (int j = 0; j < clip.skeleton.size(); ++j) offsets.push_back(clip.local.position(0, j));

  std::vector<int> keys;  // as the benchmark: 10 context keys, a gap of 30, the target
  for (int b = 0; b + 40 < clip.frames() && b < 800; b += 40)
    for (int k = b; k < b + 10; ++k) keys.push_back(k);
  keys.push_back(keys.back() + 31);
  std::map<IkMode, double> skating;
  std::map<IkMode, InbetweenResult> results;
  for (IkMode ik : {IkMode::Off, IkMode::Limbs, IkMode::LimbsFeet}) {
    InbetweenOptions options;
    options.model = model;
    options.ik = ik;
    results[ik] = inbetween(clip, keys, options);
    const InbetweenResult& r = results[ik];
    const Poses global = forward_kinematics(clip.skeleton, r.clip.local);
    // Skating over every gap (with its start key for the first speed).
    double sum = 0;
    int windows = 0;
    for (const Gap& g : r.gaps) {
      sum += foot_skating(global.slice(g.start_key, g.length() + 1), g.length() + 1, feet);
      ++windows;
    }
    skating[ik] = sum / windows;
    CHECK(bone_length_error(global, parents, offsets, moving) < 1e-6);
    for (int f = 0; f < clip.frames(); ++f)
      if (!r.filled[f])
        for (int j = 0; j < clip.skeleton.size(); ++j) {
          CHECK(r.clip.local.rotation(f, j) == clip.local.rotation(f, j));
          CHECK(r.clip.local.position(f, j) == clip.local.position(f, j));
        }
  }
  INFO("skating off " << skating[IkMode::Off] << ", limbs " << skating[IkMode::Limbs] << ", limbs+feet "
                      << skating[IkMode::LimbsFeet]);
  // Zhang et al.'s weighted skating: 1.01 -> 0.56 cm/frame when written; limbs alone ~ off.
  CHECK(skating[IkMode::LimbsFeet] < 0.8 * skating[IkMode::Off]);
  CHECK(skating[IkMode::Limbs] < 1.05 * skating[IkMode::Off]);
  // Foot placement holds a touching foot and eases in and out: in frames where the prediction
  // (limbs) has the foot flat on the ground its toe nearly stops, and no ankle accelerates
  // inside a gap much harder than the prediction's or the captured walk's own ankles do.
  const Poses limbs = forward_kinematics(clip.skeleton, results[IkMode::Limbs].clip.local);
  const Poses placed = forward_kinematics(clip.skeleton, results[IkMode::LimbsFeet].clip.local);
  const std::vector<FootTouch> touches = foot_touches(limbs, rig);
  const auto xz = [](const dvec3& p) { return dvec3(p.x, 0.0, p.z); };
  double speed_before = 0, speed_after = 0, accel_before = 0, accel_after = 0;
  int flat = 0;
  for (const Gap& g : results[IkMode::LimbsFeet].gaps)
    for (int f = g.start_key + 1; f < g.target; ++f)
      for (std::size_t i = 0; i < rig.feet.size(); ++i) {
        const Foot& foot = rig.feet[i];
        const auto accel = [&](const Poses& p) {
          return glm::length(xz(p.position(f + 1, foot.ankle) - 2.0 * p.position(f, foot.ankle) +
                                p.position(f - 1, foot.ankle)));
        };
        if (f + 1 < g.target) {  // the step into the target is the network's, in both
          accel_before = std::max(accel_before, accel(limbs));
          accel_after = std::max(accel_after, accel(placed));
        }
        const FootTouch& touch = touches[static_cast<std::size_t>(f) * rig.feet.size() + i];
        if (std::min(touch.ankle, touch.toe) < 0.9) continue;
        speed_before += glm::length(xz(limbs.position(f, foot.toe) - limbs.position(f - 1, foot.toe)));
        speed_after += glm::length(xz(placed.position(f, foot.toe) - placed.position(f - 1, foot.toe)));
        ++flat;
      }
  const Poses truth = forward_kinematics(clip.skeleton, clip.local);
  double accel_truth = 0;
  for (int f = 1; f + 1 < truth.frames; ++f)
    for (const Foot& foot : rig.feet)
      accel_truth = std::max(accel_truth, glm::length(xz(truth.position(f + 1, foot.ankle) -
                                                         2.0 * truth.position(f, foot.ankle) +
                                                         truth.position(f - 1, foot.ankle))));
  INFO("flat-foot frames " << flat << ": toe speed " << speed_before / flat << " -> " << speed_after / flat
                           << " cm/frame; largest ankle acceleration " << accel_before << " -> " << accel_after
                           << " cm/frame² (the capture's own " << accel_truth << ")");
  REQUIRE(flat > 20);
  // 0.96 -> 0.19 with the absolute-output model; 0.64 -> 0.23 with the residual one, whose
  // feet slide less to begin with.
  CHECK(speed_after < 0.5 * speed_before);
  // When written: 5.2 -> 6.0, the capture's 4.8; without the smoothness term an earlier model's
  // 9.1 became 13.1 (the foot stopped within a frame where a hold began). The residual model:
  // 3.8 -> 6.5 (7.7 with the smoothness weight of 1 that suited the absolute model).
  CHECK(accel_after < 1.5 * std::max(accel_before, accel_truth));
  // The default is limbs+feet, for InbetweenSteps as for the pipeline.
  InbetweenSteps steps(*model, clip, keys);
  std::vector<float> out;
  Transformer network(model->network, model->tensors, steps.token_count());
  while (!steps.done()) {
    out.resize(static_cast<std::size_t>(steps.token_count()) * model->network.d_out);
    network.forward(steps.tokens().data(), steps.token_count(), out.data());
    steps.apply(out.data());
  }
  CHECK(steps.result().clip.local.rotations == results[IkMode::LimbsFeet].clip.local.rotations);
}
