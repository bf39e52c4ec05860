// The retargeting (retarget.hpp, docs/retargeting.md) on synthetic rigs whose answer is known
// (synthetic_rig.hpp): the model's pose of a rig's frame is the Bandai Namco clip's own, the
// way back gives the rig's pose again, and what SILK writes keeps each rig's file layout.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "silk/bvh.hpp"
#include "silk/error.hpp"
#include "silk/inbetween.hpp"
#include "silk/kinematics.hpp"
#include "silk/mapping.hpp"
#include "silk/model_file.hpp"
#include "silk/retarget.hpp"
#include "silk/rotation.hpp"
#include "synthetic_rig.hpp"
#include "test_support.hpp"

using namespace silk;

namespace {

const std::shared_ptr<const SilkModel>& shipped_model() {
  static const auto model = std::make_shared<const SilkModel>(read_model_file(test::source_path("models/silk-small-bandai.safetensors")));
  return model;
}

std::vector<Clip> bandai_clips() {
  return {read_bvh_file(test::source_path("samples/bandai/dataset-2_walk_normal_001.bvh")),
          read_bvh_file(test::source_path("samples/bandai/dataset-2_run_normal_001.bvh"))};
}

test::RigSpec rig_kind(const std::string& kind) {
  for (const test::RigSpec& spec : test::synthetic_rig_kinds())
    if (spec.kind == kind) return spec;
  throw std::logic_error("no rig kind " + kind);
}

// The retargeting of the rig with the mapping its construction knows, so that it is measured
// whatever map_skeleton finds (test_mapping.cpp checks that).
std::shared_ptr<const Retarget> known_retarget(const test::SyntheticRig& rig, const BodyMapping& bandai_mapping) {
  const BodyMapping mapping = mapping_from_json(test::expected_mapping_json(rig, bandai_mapping), rig.spec.kind, rig.clip);
  return retarget_for(*shipped_model(), rig.clip, &mapping);
}

double angle_degrees(const dquat& a, const dquat& b) { return turn_angle(a, b) * 180.0 / 3.14159265358979; }

struct Error3 {
  double sum = 0.0, max = 0.0;
  int count = 0;
  std::string worst;
  void add(double e, const std::string& where) {
    sum += e, ++count;
    if (e > max) max = e, worst = where;
  }
  double mean() const { return count ? sum / count : 0.0; }
};

// to_model of every rig frame at a Bandai Namco frame's time, its FK on the model's skeleton
// against the Bandai Namco clip's FK, for every joint of the model the mapping drives.
Error3 to_model_error(const test::SyntheticRig& rig, const Clip& bandai, const Retarget& retarget) {
  const Skeleton& ms = retarget.model().skeleton;
  const Poses reference = forward_kinematics(bandai.skeleton, bandai.local);
  const int J = rig.clip.skeleton.size();
  Poses model_pose(1, ms.size());
  Error3 error;
  for (int k = 0; k < bandai.frames(); ++k) {
    const int f = rig.frame_at(k);
    if (f < 0) continue;
    retarget.to_model(&rig.clip.local.rotations[static_cast<std::size_t>(f) * J], &rig.clip.local.positions[static_cast<std::size_t>(f) * J],
                      model_pose.rotations.data(), model_pose.positions.data());
    const Poses g = forward_kinematics(ms, model_pose);
    for (const BodyMapping::Part& part : retarget.model().mapping.parts) {
      const int b = bandai.skeleton.find(ms.joints[part.joint].name);
      error.add(glm::length(g.position(0, part.joint) - reference.position(k, b)), ms.joints[part.joint].name + " at frame " + std::to_string(k));
    }
  }
  return error;
}

struct RoundTrip {
  Error3 position;  // cm, every joint of the rig
  Error3 rotation;  // degrees, every joint's global rotation
};

// to_model then from_model (starting from the frame itself) of every frame of the rig.
RoundTrip round_trip_error(const test::SyntheticRig& rig, const Retarget& retarget) {
  const Skeleton& cs = rig.clip.skeleton;
  const int J = cs.size(), M = retarget.model().skeleton.size();
  Poses model_pose(1, M);
  Poses back = rig.clip.local;
  for (int f = 0; f < rig.clip.frames(); ++f) {
    const std::size_t at = static_cast<std::size_t>(f) * J;
    retarget.to_model(&rig.clip.local.rotations[at], &rig.clip.local.positions[at], model_pose.rotations.data(), model_pose.positions.data());
    retarget.from_model(model_pose.rotations.data(), model_pose.positions.data(), &back.rotations[at], &back.positions[at]);
  }
  const Poses a = forward_kinematics(cs, rig.clip.local), b = forward_kinematics(cs, back);
  RoundTrip out;
  for (int f = 0; f < rig.clip.frames(); ++f)
    for (int j = 0; j < J; ++j) {
      const std::string where = cs.joints[j].name + " at frame " + std::to_string(f);
      out.position.add(glm::length(rig.to_bandai_world(b.position(f, j)) - rig.to_bandai_world(a.position(f, j))), where);
      out.rotation.add(angle_degrees(a.rotation(f, j), b.rotation(f, j)), where);
    }
  return out;
}

std::string summary(const char* what, const Error3& e, const char* unit) {
  char line[300];
  std::snprintf(line, sizeof line, "%s%smean %.3g %s, max %.3g %s (%s)", what, *what ? " " : "", e.mean(), unit, e.max, unit, e.worst.c_str());
  return line;
}

constexpr double kToModelCm = 0.5;

}  // namespace

TEST_CASE("each synthetic rig moves the joints standing for Bandai Namco ones as the clip moves them") {
  // The tool's own answer: what the rigs are measured against below.
  const Clip bandai = bandai_clips()[0];
  const Poses reference = forward_kinematics(bandai.skeleton, bandai.local);
  std::string table;
  for (const test::RigSpec& spec : test::synthetic_rig_kinds()) {
    INFO("rig " << spec.kind);
    const test::SyntheticRig rig = test::make_synthetic_rig(bandai, spec);
    CHECK(rig.clip.frame_time == Approx(1.0 / spec.fps));
    const Poses g = forward_kinematics(rig.clip.skeleton, rig.clip.local);
    Error3 e;
    for (int k = 0; k < bandai.frames(); ++k) {
      const int f = rig.frame_at(k);
      if (f < 0) continue;
      for (int b = 0; b < bandai.skeleton.size(); ++b) {
        const int j = rig.joint_for(b);
        if (j >= 0) e.add(glm::length(rig.to_bandai_world(g.position(f, j)) - reference.position(k, b)), bandai.skeleton.joints[b].name);
      }
    }
    CHECK(e.count >= 21 * 50);
    CHECK(e.max < 1e-3);
    // Another zero pose or unit shows in the offsets, another up axis in the hips' height.
    if (spec.zero_pose != test::ZeroPose::Bandai || spec.unit != 1.0) {
      const int thigh = rig.joint_for(bandai.skeleton.find("UpperLeg_L"));
      CHECK(glm::length(rig.clip.skeleton.joints[thigh].offset - bandai.skeleton.joints[14].offset) > 1e-3);
    }
    const dvec3 hips = g.position(0, rig.joint_for(bandai.skeleton.find("Hips"))) / spec.unit;
    CHECK((spec.z_up ? hips.z : hips.y) > 80.0);
    table += spec.kind + ": " + std::to_string(rig.clip.skeleton.size()) + " joints, " + std::to_string(rig.clip.frames()) +
             " frames, " + summary("joints off the clip's", e, "cm") + "\n";
  }
  WARN("synthetic rigs:\n" << table);
}

TEST_CASE("to_model puts every mapped joint where the Bandai Namco clip has it, on every synthetic rig") {
  std::string table;
  for (const Clip& bandai : bandai_clips()) {
    const BodyMapping original = map_skeleton(bandai);
    for (const test::RigSpec& spec : test::synthetic_rig_kinds()) {
      INFO("rig " << spec.kind);
      const test::SyntheticRig rig = test::make_synthetic_rig(bandai, spec);
      const auto retarget = known_retarget(rig, original);
      // The file holds 6 significant digits: a leg of four bones in metres (Rigify's) sums their rounding.
      CHECK(retarget->scale() == Approx(1.0 / spec.unit).epsilon(1e-5));
      const Error3 e = to_model_error(rig, bandai, *retarget);
      INFO(summary("to_model", e, "cm"));
      CHECK(e.count >= 21 * 10);
      CHECK(e.max < kToModelCm);
      table += spec.kind + ": " + summary("", e, "cm") + "\n";
    }
  }
  WARN("to_model against the Bandai Namco clips' own positions (walk, then run):\n" << table);
}

TEST_CASE("the model's skeleton is measured on the reference poses its file holds") {
  const SilkModel& model = *shipped_model();
  REQUIRE(model.reference_poses.size() > 1);
  const ModelRig rig = model_rig(model);
  CHECK(rig.poses.frames == static_cast<int>(model.reference_poses.size()));
  // Real frames of motion: the hands move between them.
  const int hand = rig.mapping.left.hand;
  double spread = 0.0;
  for (int f = 1; f < rig.poses.frames; ++f) spread = std::max(spread, glm::length(rig.poses.position(f, hand) - rig.poses.position(0, hand)));
  CHECK(spread > 10.0);
}

TEST_CASE("to_model then from_model gives back the rig's own pose") {
  const Clip bandai = bandai_clips()[0];
  const BodyMapping original = map_skeleton(bandai);
  std::string table;
  for (const test::RigSpec& spec : test::synthetic_rig_kinds()) {
    INFO("rig " << spec.kind);
    const test::SyntheticRig rig = test::make_synthetic_rig(bandai, spec);
    const RoundTrip r = round_trip_error(rig, *known_retarget(rig, original));
    INFO(summary("positions", r.position, "cm") << "; " << summary("rotations", r.rotation, "degrees"));
    CHECK(r.position.max < 1e-6);
    CHECK(r.rotation.max < 1e-6);
    table += spec.kind + ": " + summary("positions", r.position, "cm") + "; " + summary("rotations", r.rotation, "deg") + "\n";
  }
  WARN("to_model then from_model:\n" << table);
}

TEST_CASE("a rig's rotation orders and 6-channel joints survive SILK's in-between written over its file") {
  const Clip bandai = bandai_clips()[0];
  const BodyMapping original = map_skeleton(bandai);
  InbetweenOptions options;
  options.model = shipped_model();
  for (const char* kind : {"mixed-orders", "yxz-six-channels", "bandai", "everything"}) {
    INFO("rig " << kind);
    const test::SyntheticRig rig = test::make_synthetic_rig(bandai, rig_kind(kind));
    // The mapping the rig was built with: "bandai" then goes through the retargeting too, and
    // "everything" (Z up) is mapped whatever map_skeleton makes of it.
    const BodyMapping mapping = mapping_from_json(test::expected_mapping_json(rig, original), kind, rig.clip);
    options.mapping = &mapping;
    const double r = rig.spec.fps / 30.0;
    std::vector<int> keys;
    for (int f = 0; f <= static_cast<int>(std::lround(20 * r)); ++f) keys.push_back(f);
    keys.push_back(static_cast<int>(std::lround(50 * r)));
    keys.push_back(static_cast<int>(std::lround(80 * r)));
    const InbetweenResult result = inbetween(rig.clip, keys, options);
    CHECK_FALSE(result.retargeting.empty());

    const std::string written = write_bvh_over(rig.bvh, result.clip, result.filled);
    const std::size_t header = rig.bvh.find("Frame Time:");
    CHECK(written.compare(0, header, rig.bvh, 0, header) == 0);
    const std::vector<std::string> before = test::motion_lines(rig.bvh), after = test::motion_lines(written);
    REQUIRE(after.size() == before.size());
    int rewritten = 0;
    for (std::size_t f = 0; f < before.size(); ++f) {
      if (result.filled[f]) rewritten += after[f] != before[f];
      else CHECK(after[f] == before[f]);
    }
    CHECK(rewritten == static_cast<int>(std::count(result.filled.begin(), result.filled.end(), true)));

    const Clip again = parse_bvh(written, std::string(kind) + "-inbetween.bvh");
    REQUIRE(again.skeleton.size() == rig.clip.skeleton.size());
    const std::shared_ptr<const Retarget> retarget = retarget_for(*shipped_model(), rig.clip, &mapping);
    for (int j = 0; j < again.skeleton.size(); ++j) {
      const Joint& joint = again.skeleton.joints[j];
      INFO(joint.name);
      CHECK(joint.channels == rig.clip.skeleton.joints[j].channels);
      const bool six = joint.channels.size() == 6;
      for (int f = 0; f < again.frames(); ++f) {
        if (!result.filled[static_cast<std::size_t>(f)]) continue;
        const dquat &q = again.local.rotation(f, j), &p = result.clip.local.rotation(f, j);
        CHECK(std::min(glm::length(q - p), glm::length(q + p)) < 1e-6);
        // A 6-channel joint keeps its bone: only the one that carries the hips moves.
        if (six && j != retarget->mapping().hips && joint.parent >= 0)
          CHECK(glm::length(again.local.position(f, j) - rig.clip.local.position(0, j)) < 1e-5);
      }
    }
  }
}
