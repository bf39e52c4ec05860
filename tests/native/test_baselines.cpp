// The zero-velocity and interpolation baselines (docs/benchmarks.md, "Baselines").
#include <catch2/catch.hpp>

#include <cmath>
#include <cstring>
#include <vector>

#include "silk/baselines.hpp"
#include "silk/bvh.hpp"
#include "silk/error.hpp"
#include "silk/kinematics.hpp"
#include "silk/metrics.hpp"
#include "test_support.hpp"

using silk::dquat;
using silk::dvec3;
using silk::Poses;

namespace {

const double kPi = std::acos(-1.0);
const int kHip = 0;

// Local poses in which every joint, frame and value differs from the others.
Poses varied_poses(int frames, int joints) {
  Poses p(frames, joints);
  for (int f = 0; f < frames; ++f)
    for (int j = 0; j < joints; ++j) {
      const dvec3 axis = glm::normalize(dvec3(1.0 + j, 0.5 * f, 2.0));
      p.rotation(f, j) = glm::angleAxis(0.2 + 0.05 * f + 0.4 * j, axis);
      p.position(f, j) = dvec3(1.5 * f + j, 7.0 - j, 0.25 * f * f);
    }
  return p;
}

template <class T>
bool same_bits(const T& a, const T& b) {
  return std::memcmp(&a, &b, sizeof(T)) == 0;
}

// Frames outside (last_known, target) and every joint's position but the hip's, bitwise.
void check_untouched(const Poses& before, const Poses& after, int last_known, int target) {
  for (int f = 0; f < before.frames; ++f)
    for (int j = 0; j < before.joints; ++j) {
      const bool filled = f > last_known && f < target;
      if (!filled) CHECK(same_bits(before.rotation(f, j), after.rotation(f, j)));
      if (!filled || j != kHip) CHECK(same_bits(before.position(f, j), after.position(f, j)));
    }
}

}  // namespace

TEST_CASE("zero-velocity copies the last known frame into the gap") {
  const Poses before = varied_poses(12, 3);
  Poses filled = before;
  silk::fill_zero_velocity(filled, kHip, 3, 8);
  for (int f = 4; f < 8; ++f) {
    for (int j = 0; j < filled.joints; ++j)
      CHECK(same_bits(filled.rotation(f, j), before.rotation(3, j)));
    CHECK(same_bits(filled.position(f, kHip), before.position(3, kHip)));
  }
  check_untouched(before, filled, 3, 8);
}

TEST_CASE("interpolation weights are k / (L + 1) in float32") {
  // L = 14: 1/15 is not a binary fraction, so the float32 rounding shows. With the hip going
  // from 0 to 1 in x, its x at frame k is exactly the weight (0 + w · (1 − 0)).
  const int last_known = 2, L = 14, target = last_known + L + 1;
  Poses poses = varied_poses(target + 3, 2);
  poses.position(last_known, kHip) = dvec3(0.0);
  poses.position(target, kHip) = dvec3(1.0, 0.0, 0.0);
  silk::fill_interpolation(poses, kHip, last_known, target);
  bool float32_shows = false;
  for (int k = 1; k <= L; ++k) {
    const double w32 = static_cast<double>(static_cast<float>(k) / static_cast<float>(L + 1));
    CHECK(poses.position(last_known + k, kHip).x == w32);
    float32_shows = float32_shows || w32 != k / double(L + 1);
  }
  CHECK(float32_shows);
}

TEST_CASE("interpolation: hip position by exact LERP, nothing outside the gap changes") {
  // L = 3: weights 1/4, 1/2, 3/4 are exact, and so is every product below.
  const int last_known = 4, target = 8;
  Poses before = varied_poses(11, 3);
  before.position(last_known, kHip) = dvec3(1.0, -2.0, 0.5);
  before.position(target, kHip) = dvec3(5.0, 2.0, -3.5);
  Poses filled = before;
  silk::fill_interpolation(filled, kHip, last_known, target);
  CHECK(filled.position(5, kHip) == dvec3(2.0, -1.0, -0.5));
  CHECK(filled.position(6, kHip) == dvec3(3.0, 0.0, -1.5));
  CHECK(filled.position(7, kHip) == dvec3(4.0, 1.0, -2.5));
  check_untouched(before, filled, last_known, target);
}

TEST_CASE("interpolation takes the shorter arc for every joint") {
  // From the identity to a quarter turn about +Y, given as +q on joint 0 and as −q on joint 1
  // (the same rotation): both must turn by w · 90° the short way, so the result at weight w
  // is (cos(w·45°), 0, sin(w·45°), 0).
  const int last_known = 1, L = 5, target = last_known + L + 1;
  Poses poses(target + 1, 2);
  const dquat quarter = glm::angleAxis(kPi / 2.0, dvec3(0.0, 1.0, 0.0));
  for (int j = 0; j < 2; ++j) poses.rotation(last_known, j) = dquat(1.0, 0.0, 0.0, 0.0);
  poses.rotation(target, 0) = quarter;
  poses.rotation(target, 1) = -quarter;
  silk::fill_interpolation(poses, kHip, last_known, target);
  for (int k = 1; k <= L; ++k) {
    const double w = static_cast<double>(static_cast<float>(k) / static_cast<float>(L + 1));
    for (int j = 0; j < 2; ++j) {
      const dquat q = poses.rotation(last_known + k, j);
      CHECK(q.w == Approx(std::cos(w * kPi / 4.0)).margin(1e-12));
      CHECK(q.x == Approx(0.0).margin(1e-12));
      CHECK(q.y == Approx(std::sin(w * kPi / 4.0)).margin(1e-12));
      CHECK(q.z == Approx(0.0).margin(1e-12));
    }
  }
  CHECK(same_bits(poses.rotation(target, 1), -quarter));  // the end itself is not rewritten
}

TEST_CASE("the baselines refuse a gap or hip that does not fit") {
  Poses poses = varied_poses(10, 2);
  CHECK_THROWS_AS(silk::fill_interpolation(poses, 2, 1, 5), silk::Error);
  CHECK_THROWS_AS(silk::fill_interpolation(poses, kHip, 5, 5), silk::Error);
  CHECK_THROWS_AS(silk::fill_interpolation(poses, kHip, 1, 10), silk::Error);
  CHECK_THROWS_AS(silk::fill_zero_velocity(poses, kHip, -1, 5), silk::Error);
}

TEST_CASE("on LaFAN1 motion interpolation beats zero-velocity") {
  // The benchmark layout (docs/benchmarks.md) on the test-subject excerpt: 10 context frames,
  // L transition frames, the target at 10 + L; windows of 65 frames every 40.
  silk::Clip clip = silk::read_bvh_file(
      silk::test::shared_data("lafan1-excerpts/run1_subject5__frames0-1799.bvh"));
  silk::make_rotations_continuous(clip.local);  // once per file, before windowing (§1.4)
  const int hip = clip.skeleton.find("Hips");
  REQUIRE(hip >= 0);
  for (int L : {15, 30}) {
    double l2q_zero = 0.0, l2q_interp = 0.0, npss_zero = 0.0, npss_interp = 0.0;
    int windows = 0;
    for (int i = 0; i + 65 < clip.frames(); i += 40, ++windows) {
      const Poses window = clip.local.slice(i, L + 20);
      const Poses truth = silk::forward_kinematics(clip.skeleton, window).slice(10, L);
      Poses zero = window, interp = window;
      silk::fill_zero_velocity(zero, hip, 9, 10 + L);
      silk::fill_interpolation(interp, hip, 9, 10 + L);
      const Poses zero_global = silk::forward_kinematics(clip.skeleton, zero).slice(10, L);
      const Poses interp_global = silk::forward_kinematics(clip.skeleton, interp).slice(10, L);
      l2q_zero += silk::l2q(truth, zero_global);
      l2q_interp += silk::l2q(truth, interp_global);
      npss_zero += silk::npss(truth, zero_global, L);
      npss_interp += silk::npss(truth, interp_global, L);
    }
    INFO("L = " << L << ", " << windows << " windows: L2Q zero-velocity " << l2q_zero / windows
                << ", interpolation " << l2q_interp / windows << "; NPSS " << npss_zero / windows
                << ", " << npss_interp / windows);
    REQUIRE(windows > 0);
    CHECK(l2q_interp < l2q_zero);
    CHECK(std::isfinite(npss_interp));
    CHECK(npss_interp < npss_zero);
  }
}
