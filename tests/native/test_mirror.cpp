// Mirroring (mirror.hpp) on real takes of three rigs: the mirrored clip puts each joint's
// partner where the reflection puts the joint, twice is the clip again, and a rig whose sides
// do not match is refused by name.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "silk/bvh.hpp"
#include "silk/error.hpp"
#include "silk/kinematics.hpp"
#include "silk/mapping.hpp"
#include "silk/mirror.hpp"
#include "silk/model_io.hpp"
#include "silk/profile.hpp"
#include "test_support.hpp"

using namespace silk;

namespace {

struct Check {
  double reflected = 0;  // the largest |p'_{s(j)} − P p_j|, clip units
  double twice = 0;      // the largest |p''_j − p_j|
  double twice_angle = 0;  // the largest angle between L''_j and L_j (radians)
};

Check mirror_check(const Clip& clip, const MirrorRig& rig) {
  const Clip once = mirror_clip(clip, rig), back = mirror_clip(once, rig);
  const Poses g = forward_kinematics(clip.skeleton, clip.local), g1 = forward_kinematics(clip.skeleton, once.local),
              g2 = forward_kinematics(clip.skeleton, back.local);
  const dmat3 P = dmat3(1.0) - 2.0 * glm::outerProduct(rig.normal, rig.normal);
  Check c;
  for (int f = 0; f < clip.frames(); ++f)
    for (int j = 0; j < clip.skeleton.size(); ++j) {
      c.reflected = std::max(c.reflected, glm::length(g1.position(f, rig.partner[j]) - P * g.position(f, j)));
      c.twice = std::max(c.twice, glm::length(g2.position(f, j) - g.position(f, j)));
      const double w = std::abs(glm::dot(back.local.rotation(f, j), clip.local.rotation(f, j)));
      c.twice_angle = std::max(c.twice_angle, 2.0 * std::acos(std::min(1.0, w)));
    }
  return c;
}

bool axis_permutation(const dmat3& q) {
  for (int c = 0; c < 3; ++c)
    for (int r = 0; r < 3; ++r)
      if (std::abs(q[c][r]) > 1e-12 && std::abs(std::abs(q[c][r]) - 1.0) > 1e-12) return false;
  return true;
}

}  // namespace

TEST_CASE("a mirrored Bandai Namco take is the reflection with left and right swapped", "[mirror]") {
  for (const std::string& path : test::list_files(test::source_path("samples/bandai"), ".bvh")) {
    INFO(path);
    const Clip clip = read_bvh_file(path);
    const MirrorRig rig = mirror_rig({clip}, map_skeleton(clip));
    const int hand_l = clip.skeleton.find("Hand_L"), hand_r = clip.skeleton.find("Hand_R");
    CHECK(rig.partner[hand_l] == hand_r);
    CHECK(rig.partner[clip.skeleton.find("Toes_R")] == clip.skeleton.find("Toes_L"));
    CHECK(rig.partner[clip.skeleton.find("Chest")] == clip.skeleton.find("Chest"));
    // Bandai Namco's joint axes follow its bones: every Q_j is a permutation of the axes,
    // measured from one take alone (a run's swinging arms included).
    for (int j = 0; j < clip.skeleton.size(); ++j) {
      INFO(clip.skeleton.joints[j].name);
      CHECK(axis_permutation(rig.axes[j]));
      CHECK(glm::determinant(rig.axes[j]) == Approx(-1.0));
    }
    const Check c = mirror_check(clip, rig);
    CHECK(c.reflected < 0.1);  // cm: the captured skeleton's own left/right difference
    CHECK(c.twice < 1e-9);
    CHECK(c.twice_angle < 1e-6);
  }
}

TEST_CASE("clips of other rigs mirror onto their own skeleton", "[mirror]") {
  for (const std::string& path : {test::shared_data("lafan1-excerpts/walk1_subject1__frames0-1799.bvh"),
                                  test::shared_data("cmu/131_01.bvh")}) {
    INFO(path);
    const Clip clip = read_bvh_file(path);
    const Check c = mirror_check(clip, mirror_rig({clip}, map_skeleton(clip)));
    CHECK(c.reflected < 1.0);  // cm or CMU units: the wrists' end offsets differ a little per side
    CHECK(c.twice < 1e-9);
    CHECK(c.twice_angle < 1e-6);
  }
}

TEST_CASE("a rig whose sides do not match is refused by name", "[mirror]") {
  Clip clip = read_bvh_file(test::source_path("samples/bandai/dataset-2_walk_normal_001.bvh"));
  const BodyMapping mapping = map_skeleton(clip);
  // A finger on the left hand only.
  Joint finger;
  finger.name = "Finger_L";
  finger.parent = clip.skeleton.find("Hand_L");
  finger.offset = dvec3(8, 0, 0);
  clip.skeleton.joints.push_back(finger);
  Poses local(clip.frames(), clip.skeleton.size());
  for (int f = 0; f < clip.frames(); ++f)
    for (int j = 0; j < clip.skeleton.size(); ++j) {
      const bool old = j < clip.local.joints;
      local.rotation(f, j) = old ? clip.local.rotation(f, j) : dquat(1, 0, 0, 0);
      local.position(f, j) = old ? clip.local.position(f, j) : finger.offset;
    }
  clip.local = local;
  CHECK_THROWS_WITH(mirror_rig({clip}, mapping), Catch::Contains("'Hand_L' has 1 unmapped children") &&
                                                      Catch::Contains("'Hand_R' has 0"));
}

// Mirror averaging (inbetween.hpp) mirrors the network's rows of a mirrored window back into
// the window's own: they must be the rows the window's mirror has.
TEST_CASE("a window's static rows mirror into the rows of the mirrored window", "[mirror]") {
  const Clip clip = read_bvh_file(test::source_path("samples/bandai/dataset-2_walk_normal_001.bvh"));
  const MirrorRig rig = mirror_rig({clip}, map_skeleton(clip));
  const SkeletonProfile profile = match_profile(clip.skeleton);
  const WindowShape shape{10, 30};
  const FeatureLayout layout{clip.skeleton.size()};
  const int S = layout.static_size(), J = clip.skeleton.size();
  for (int start : {0, 37, 90}) {
    const Poses window = clip.local.slice(start, shape.frames());
    std::vector<double> rows = window_statics(window, clip.skeleton, profile, shape);
    const std::vector<double> original = rows;
    const std::vector<double> theirs = window_statics(mirror_poses(clip.skeleton, window, rig), clip.skeleton, profile, shape);
    mirror_static_rows(rows.data(), shape.frames(), layout, rig);
    double root = 0, position = 0, rotation = 0, twice = 0;
    for (int f = 0; f < shape.frames(); ++f) {
      const double* a = rows.data() + f * S;
      const double* b = theirs.data() + f * S;
      for (int k = 0; k < 4; ++k) root = std::max(root, std::abs(a[k] - b[k]));
      for (int k = 4; k < 4 + 3 * J; ++k) position = std::max(position, std::abs(a[k] - b[k]));
      for (int k = 4 + 3 * J; k < S; ++k) rotation = std::max(rotation, std::abs(a[k] - b[k]));
    }
    mirror_static_rows(rows.data(), shape.frames(), layout, rig);
    for (std::size_t k = 0; k < rows.size(); ++k) twice = std::max(twice, std::abs(rows[k] - original[k]));
    INFO("window at " << start);
    CHECK(root < 0.1);       // cm and (cos, sin): the captured skeleton's own asymmetry
    CHECK(position < 0.2);   // cm
    CHECK(rotation < 1e-6);
    CHECK(twice < 1e-9);
  }
}
