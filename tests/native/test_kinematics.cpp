// Forward kinematics, its inverse and the per-joint sign chain, by hand and on real clips.
#include <catch2/catch.hpp>

#include <algorithm>
#include <string>
#include <vector>

#include "silk/bvh.hpp"
#include "silk/error.hpp"
#include "silk/kinematics.hpp"
#include "test_support.hpp"

using namespace silk;

namespace {

Joint joint(const std::string& name, int parent, dvec3 offset) {
  Joint j;
  j.name = name;
  j.parent = parent;
  j.offset = offset;
  return j;
}

void require_near(const dvec3& a, const dvec3& b, double tol = 1e-12) {
  INFO("(" << a.x << ", " << a.y << ", " << a.z << ") vs (" << b.x << ", " << b.y << ", " << b.z
           << ")");
  REQUIRE(glm::length(a - b) < tol);
}

// Largest difference of positions and rotations (up to sign) between two Poses.
std::pair<double, double> max_diff(const Poses& a, const Poses& b) {
  double dp = 0.0, dq = 0.0;
  for (std::size_t i = 0; i < a.positions.size(); ++i) {
    dp = std::max(dp, glm::length(a.positions[i] - b.positions[i]));
    dq = std::max(dq, std::min(glm::length(a.rotations[i] - b.rotations[i]),
                               glm::length(a.rotations[i] + b.rotations[i])));
  }
  return {dp, dq};
}

const char* const kLafan = "lafan1-excerpts/run1_subject5__frames0-1799.bvh";

}  // namespace

TEST_CASE("FK of a hand-built chain matches the values worked out by hand") {
  // root (1,2,3) turned 90° about Z; child 2 cm along the root's x, turned 90° about X; a
  // grandchild 3 cm along the child's y; a second child of the root 1 cm along its z.
  Skeleton s;
  s.joints = {joint("root", -1, {0, 0, 0}), joint("child", 0, {2, 0, 0}),
              joint("grandchild", 1, {0, 3, 0}), joint("side", 0, {0, 0, 1})};
  Poses local(1, 4);
  local.position(0, 0) = {1, 2, 3};
  for (int j = 1; j < 4; ++j) local.position(0, j) = s.joints[j].offset;
  local.rotation(0, 0) = axis_quat(Axis::Z, 90);
  local.rotation(0, 1) = axis_quat(Axis::X, 90);

  const Poses g = forward_kinematics(s, local);
  // P1 = P0 + Rz(90)(2,0,0) = (1,2,3) + (0,2,0).
  require_near(g.position(0, 1), {1, 4, 3});
  // P2 = P1 + Rz(90) Rx(90) (0,3,0) = P1 + Rz(90) (0,0,3).
  require_near(g.position(0, 2), {1, 4, 6});
  // P3 = P0 + Rz(90)(0,0,1).
  require_near(g.position(0, 3), {1, 2, 4});
  // G2 = G1 = Rz(90) Rx(90): it maps x to y, y to z, z to x.
  require_near(g.rotation(0, 2) * dvec3(1, 0, 0), {0, 1, 0});
  require_near(g.rotation(0, 2) * dvec3(0, 1, 0), {0, 0, 1});
  require_near(g.rotation(0, 3) * dvec3(1, 0, 0), {0, 1, 0});

  const Poses back = global_to_local(s, g);
  const auto [dp, dq] = max_diff(back, local);
  CHECK(dp < 1e-12);
  CHECK(dq < 1e-12);
}

TEST_CASE("FK refuses poses of another skeleton") {
  Skeleton s;
  s.joints = {joint("root", -1, {0, 0, 0})};
  CHECK_THROWS_AS(forward_kinematics(s, Poses(2, 3)), Error);
  CHECK_THROWS_AS(global_to_local(s, Poses(2, 3)), Error);
}

TEST_CASE("global_to_local inverts FK on real clips") {
  for (const std::string& path :
       {test::shared_data(kLafan), test::shared_data("cmu/131_01.bvh"),
        test::unpacked_data(
            "bandai/Bandai-Namco-Research-Motiondataset-2/data/dataset-2_walk_normal_001.bvh")}) {
    INFO(path);
    const Clip clip = read_bvh_file(path);
    const Poses global = forward_kinematics(clip.skeleton, clip.local);
    const auto [dp, dq] = max_diff(global_to_local(clip.skeleton, global), clip.local);
    CHECK(dp < 1e-9);  // centimetres
    CHECK(dq < 1e-12);
  }
}

TEST_CASE("FK of some frames is the window's FK of them bit for bit and a subtree is the joints below its root") {
  const Clip clip = read_bvh_file(test::shared_data(kLafan));
  const Poses local = clip.local.slice(100, 24);
  const Poses global = forward_kinematics(clip.skeleton, local);
  // Every frame alone gives the same bits as the whole window's, and so does a range of them,
  // which leaves the frames outside it as they were.
  Poses each(local.frames, local.joints);
  for (int f = 0; f < local.frames; ++f) forward_kinematics_frames(clip.skeleton, local, f, f + 1, each);
  REQUIRE(each.rotations == global.rotations);
  REQUIRE(each.positions == global.positions);
  Poses part(local.frames, local.joints);
  const Poses untouched = part;
  forward_kinematics_frames(clip.skeleton, local, 5, 17, part);
  for (int f = 0; f < local.frames; ++f)
    for (int j = 0; j < local.joints; ++j) {
      const bool inside = f >= 5 && f < 17;
      REQUIRE(part.rotation(f, j) == (inside ? global : untouched).rotation(f, j));
      REQUIRE(part.position(f, j) == (inside ? global : untouched).position(f, j));
    }
  REQUIRE_THROWS_AS(forward_kinematics_frames(clip.skeleton, local, 5, local.frames + 1, part), Error);
  REQUIRE_THROWS_AS(forward_kinematics_frames(clip.skeleton, local, 7, 6, part), Error);

  // The subtree of the left thigh, parents first: the leg and nothing else.
  const int thigh = clip.skeleton.find("LeftUpLeg");
  REQUIRE(thigh >= 0);
  const std::vector<int> leg = subtree_joints(clip.skeleton, {thigh});
  REQUIRE(leg.front() == thigh);
  for (int j = 0; j < clip.skeleton.size(); ++j) {
    const bool below = clip.skeleton.is_ancestor(thigh, j);
    REQUIRE(below == (std::find(leg.begin(), leg.end(), j) != leg.end()));
  }
  for (std::size_t i = 1; i < leg.size(); ++i) REQUIRE(leg[i - 1] < leg[i]);
}

TEST_CASE("LaFAN1 excerpts stand on the floor with their hips at the documented height") {
  // Walking upright the hips sit at 82-95 cm (RMIB's get_train_stats: about 82 cm over the whole set);
  // running, subject 5 crouches to about 79 cm.
  struct Case {
    const char* file;
    double hips_min, hips_max;
  };
  for (const Case& c : {Case{"lafan1-excerpts/walk1_subject1__frames0-1799.bvh", 82, 95},
                        Case{kLafan, 75, 85}}) {
    INFO(c.file);
    const Clip clip = read_bvh_file(test::shared_data(c.file));
    const Poses g = forward_kinematics(clip.skeleton, clip.local);
    double hips = 0.0, feet[4] = {0, 0, 0, 0};
    const int foot_joints[4] = {clip.skeleton.find("LeftFoot"), clip.skeleton.find("LeftToe"),
                                clip.skeleton.find("RightFoot"), clip.skeleton.find("RightToe")};
    for (int f = 0; f < g.frames; ++f) {
      hips += g.position(f, 0).y;
      for (int k = 0; k < 4; ++k) feet[k] += g.position(f, foot_joints[k]).y;
    }
    hips /= g.frames;
    CHECK(hips > c.hips_min);
    CHECK(hips < c.hips_max);
    for (double y : feet) {
      INFO("mean foot height " << y / g.frames);
      CHECK(y / g.frames > -5.0);
      CHECK(y / g.frames < 25.0);
    }
  }
}

TEST_CASE("make_rotations_continuous chains signs per joint and changes no rotation") {
  Clip clip = read_bvh_file(test::shared_data(kLafan));
  // Scramble signs first, as an Euler -> quaternion conversion may leave them.
  Poses scrambled = clip.local;
  for (std::size_t i = 0; i < scrambled.rotations.size(); ++i)
    if ((i * 2654435761u) % 7 < 3) scrambled.rotations[i] = -scrambled.rotations[i];
  make_rotations_continuous(scrambled);
  for (int f = 1; f < scrambled.frames; ++f)
    for (int j = 0; j < scrambled.joints; ++j)
      REQUIRE(glm::dot(scrambled.rotation(f - 1, j), scrambled.rotation(f, j)) >= 0.0);
  // The first frame is the chain's start: unchanged.
  for (int j = 0; j < scrambled.joints; ++j)
    REQUIRE(scrambled.rotation(0, j) ==
            (((static_cast<std::size_t>(j) * 2654435761u) % 7 < 3) ? -clip.local.rotation(0, j)
                                                                   : clip.local.rotation(0, j)));
  const auto [dp, dq] = max_diff(forward_kinematics(clip.skeleton, scrambled),
                                 forward_kinematics(clip.skeleton, clip.local));
  CHECK(dp < 1e-9);
  CHECK(dq < 1e-12);
}
