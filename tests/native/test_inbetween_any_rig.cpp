// SILK on any humanoid rig and frame rate, end to end (inbetween.hpp, docs/retargeting.md):
// on synthetic rigs whose answer is known (synthetic_rig.hpp) the in-between is the one SILK
// makes on the Bandai Namco clip itself; on every real clip of the shared data it runs.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <tuple>
#include <vector>

#include "silk/bvh.hpp"
#include "silk/error.hpp"
#include "silk/inbetween.hpp"
#include "silk/kinematics.hpp"
#include "silk/mapping.hpp"
#include "silk/metrics.hpp"
#include "silk/model_file.hpp"
#include "silk/rotation.hpp"
#include "synthetic_rig.hpp"
#include "test_support.hpp"

using namespace silk;

namespace {

const std::shared_ptr<const SilkModel>& shipped_model() {
  static const auto model = std::make_shared<const SilkModel>(read_model_file(test::source_path("models/silk-small-bandai.safetensors")));
  return model;
}

// A Bandai Namco clip and its keys at 30 fps: every frame up to the first gap, then two more.
// The keys are multiples of 5, so they fall on frames at 24 fps too.
struct Take {
  Clip clip;
  std::vector<int> keys;  // 0..keys[0], then the rest
};

std::vector<Take> takes() {
  return {{read_bvh_file(test::source_path("samples/bandai/dataset-2_walk_normal_001.bvh")), {20, 50, 80}},
          {read_bvh_file(test::source_path("samples/bandai/dataset-2_run_normal_001.bvh")), {15, 40, 65}}};
}

std::vector<int> keys_of(const Take& take) {
  std::vector<int> keys;
  for (int f = 0; f < take.keys[0]; ++f) keys.push_back(f);
  keys.insert(keys.end(), take.keys.begin(), take.keys.end());
  return keys;
}

// The same keys on the rig's frames (exact: each is a multiple of 5 frames at 30 fps).
std::vector<int> rig_keys(const test::SyntheticRig& rig, const Take& take) {
  std::vector<int> keys;
  for (int f = 0; f <= rig.frame_at(take.keys[0]); ++f) keys.push_back(f);
  for (std::size_t i = 1; i < take.keys.size(); ++i) keys.push_back(rig.frame_at(take.keys[i]));
  return keys;
}

test::RigSpec rig_kind(const std::string& kind) {
  for (const test::RigSpec& spec : test::synthetic_rig_kinds())
    if (spec.kind == kind) return spec;
  throw std::logic_error("no rig kind " + kind);
}

struct Difference {
  double sum = 0.0, max = 0.0;
  int count = 0;
  std::string worst, retargeting;
  double mean() const { return count ? sum / count : 0.0; }
  std::string line() const {
    char text[300];
    std::snprintf(text, sizeof text, "mean %.3f cm, max %.3f cm (%s) [%s]", mean(), max, worst.c_str(),
                  retargeting.empty() ? "fits the model directly" : retargeting.c_str());
    return text;
  }
};

// SILK on the rig against SILK on the Bandai Namco clip: the distance between each mapped
// joint's global position in the two, in the Bandai Namco world, over every gap frame of the
// rig at a 30 fps frame's time. Also checks what every in-between must keep: finite unit
// rotations, the frames outside the gaps exactly as they were, in the clip and in the file.
// The reference is SILK on the Bandai Namco clip as it is (`through_retargeting` false: the
// model's own skeleton at 30 fps goes to the network directly) or sent through the
// retargeting onto itself (a mapping given does that), which isolates what the rig changes
// from what the retargeting costs.
Difference silk_difference(const test::SyntheticRig& rig, const Take& take, const InbetweenOptions& options,
                           bool through_retargeting = false) {
  InbetweenOptions silk_options = options;
  silk_options.model = shipped_model();
  InbetweenOptions reference_options;
  reference_options.model = shipped_model();
  const BodyMapping own = map_skeleton(take.clip);
  if (through_retargeting) reference_options.mapping = &own;
  const InbetweenResult reference = inbetween(take.clip, keys_of(take), reference_options);
  REQUIRE(reference.retargeting.empty() != through_retargeting);
  const Poses expected = forward_kinematics(take.clip.skeleton, reference.clip.local);

  const InbetweenResult result = inbetween(rig.clip, rig_keys(rig, take), silk_options);
  const Clip& out = result.clip;
  for (int f = 0; f < out.frames(); ++f)
    for (int j = 0; j < out.skeleton.size(); ++j) {
      const dquat& q = out.local.rotation(f, j);
      REQUIRE(std::isfinite(q.w + q.x + q.y + q.z + out.local.position(f, j).x + out.local.position(f, j).y + out.local.position(f, j).z));
      REQUIRE(glm::length(q) == Approx(1.0).margin(1e-6));
      if (!result.filled[static_cast<std::size_t>(f)]) {
        REQUIRE(q == rig.clip.local.rotation(f, j));
        REQUIRE(out.local.position(f, j) == rig.clip.local.position(f, j));
      }
    }
  const std::vector<std::string> before = test::motion_lines(rig.bvh),
                                 after = test::motion_lines(write_bvh_over(rig.bvh, out, result.filled));
  REQUIRE(after.size() == before.size());
  for (std::size_t f = 0; f < before.size(); ++f)
    if (!result.filled[f]) REQUIRE(after[f] == before[f]);

  const BodyMapping original = map_skeleton(take.clip);
  const Poses global = forward_kinematics(rig.clip.skeleton, out.local);
  Difference d;
  d.retargeting = result.retargeting;
  for (int k = take.keys[0] + 1; k < take.keys.back(); ++k) {
    const int f = rig.frame_at(k);
    if (f < 0 || !result.filled[static_cast<std::size_t>(f)] || !reference.filled[static_cast<std::size_t>(k)]) continue;
    for (const BodyMapping::Part& part : original.parts) {
      const int j = rig.joint_for(part.joint);
      if (j < 0) continue;  // a part the rig lacks (Neuron's toes)
      const double e = glm::length(rig.to_bandai_world(global.position(f, j)) - expected.position(k, part.joint));
      d.sum += e, ++d.count;
      if (e > d.max) d.max = e, d.worst = take.clip.skeleton.joints[part.joint].name + " at frame " + std::to_string(k);
    }
  }
  REQUIRE(d.count >= 21 * 8);
  return d;
}

// The requirement on SILK's in-between of a rig against the model's own clip: 1 cm mean.
constexpr double kSameInbetweenCm = 1.0;
// What a rig may change against the model's own clip sent through the retargeting: at 30 fps
// nothing but the 6 decimals its file is printed with; at 60, 120 and 240 fps the retargeting
// measures its frames on other samples of the motion (0.02 to 0.08 cm); at 24 fps the model's
// frames fall between the clip's, so the windows are interpolated twice (0.19 and 0.46 cm).
double same_through_retargeting_cm(const test::RigSpec& spec) {
  return spec.fps == 30.0 ? 0.01 : std::fmod(spec.fps, 30.0) == 0.0 ? 0.1 : 1.0;
}

// A rig without toes (Perception Neuron's) cannot give the same in-between: the model's toes
// keep their mean pose where the original's move (0.11-0.15 cm mean, 1.0 cm at most, on a
// foot). Every other rig does, to 1e-5 cm at 30 fps: Z up, the model's names in another zero
// pose or unit, twist joints, and CMU's zero-length LowerBack (whose hips once took the
// torso's average direction for their rigid child's, 0.076 cm off).
bool known_to_differ(const test::RigSpec& spec) { return spec.names == test::RigNames::Neuron; }

std::string keys_line(const Take& take) {
  return "keys 0-" + std::to_string(take.keys[0]) + "," + std::to_string(take.keys[1]) + "," + std::to_string(take.keys[2]);
}

}  // namespace

// Retargeting the model's own skeleton onto itself is not the identity: the anatomical frames
// measured on this clip's motion and on the model's reference poses (64 frames of all its
// training motion) disagree about the turn about the bone where motion decides it (the hands'
// and clavicles' secondary, 4-10 degrees), and the network answers a little differently. With
// mirror averaging (the default) that is 0.46 cm mean on the walk and 0.67 cm on the run, the
// largest 0.96 cm at 24 fps on the run (the resampling alone costs 0.46 cm there). One pass of
// the shipped network gave 0.57 and 0.98 cm, and 1.26 cm at 24 fps, so this case was marked
// may-fail until mirror averaging (0.61 and 1.00 with the network before it; 0.52 and 0.86
// with stage 4, trained on gaps up to 30 frames only; 0.82 and 1.16 with the frames measured
// on the model's mean pose, whose elbows bend in a plane of their own).
TEST_CASE("SILK on every synthetic rig equals SILK on the Bandai Namco clip within 1 cm") {
  std::string table;
  for (const Take& take : takes()) {
    for (const test::RigSpec& spec : test::synthetic_rig_kinds()) {
      INFO("rig " << spec.kind << ", " << keys_line(take));
      const test::SyntheticRig rig = test::make_synthetic_rig(take.clip, spec);
      Difference d;
      try {
        d = silk_difference(rig, take, {});
      } catch (const Error& e) {
        FAIL_CHECK("refused: " << e.what());
        table += spec.kind + ": refused (" + e.what() + ")\n";
        continue;
      }
      INFO(d.line());
      CHECK(d.mean() < kSameInbetweenCm);
      table += spec.kind + ": " + d.line() + "\n";
    }
  }
  WARN("SILK on each rig against SILK on the Bandai Namco clip (walk " << keys_line(takes()[0]) << ", then run "
                                                                     << keys_line(takes()[1]) << "):\n" << table);
}

TEST_CASE("SILK on a synthetic rig equals SILK on the Bandai Namco clip sent through the retargeting") {
  std::string table;
  for (const Take& take : takes()) {
    for (const test::RigSpec& spec : test::synthetic_rig_kinds()) {
      if (known_to_differ(spec)) continue;
      INFO("rig " << spec.kind << ", " << keys_line(take));
      const test::SyntheticRig rig = test::make_synthetic_rig(take.clip, spec);
      if (fits_directly(*shipped_model(), rig.clip)) continue;  // the model's own skeleton and layout
      const Difference d = silk_difference(rig, take, {}, true);
      INFO(d.line());
      CHECK_FALSE(d.retargeting.empty());
      CHECK(d.mean() < same_through_retargeting_cm(spec));
      table += spec.kind + ": " + d.line() + "\n";
    }
  }
  WARN("SILK on each rig against SILK on the Bandai Namco clip through the retargeting (walk, then run):\n" << table);
}

TEST_CASE("with the mapping it was built with, every synthetic rig gives SILK's in-between of the Bandai Namco clip through the retargeting") {
  // The retargeting and the resampling alone, whatever map_skeleton and fits_directly do: a
  // mapping given sends every rig through the retargeting, the model's names included.
  std::string table;
  for (const Take& take : takes()) {
    const BodyMapping original = map_skeleton(take.clip);
    for (const test::RigSpec& spec : test::synthetic_rig_kinds()) {
      if (known_to_differ(spec)) continue;
      INFO("rig " << spec.kind << ", " << keys_line(take));
      const test::SyntheticRig rig = test::make_synthetic_rig(take.clip, spec);
      const BodyMapping mapping = mapping_from_json(test::expected_mapping_json(rig, original), spec.kind, rig.clip);
      InbetweenOptions options;
      options.mapping = &mapping;
      const Difference d = silk_difference(rig, take, options, true);
      INFO(d.line());
      CHECK(d.mean() < same_through_retargeting_cm(spec));
      table += spec.kind + ": " + d.line() + "\n";
    }
  }
  WARN("SILK with each rig's own mapping against SILK on the Bandai Namco clip through the retargeting (walk, then run):\n"
       << table);
}

// A clip with the model's names in a T-pose zero pose, along +X, arms up, in metres or inches,
// or Z up is retargeted (fits_directly also compares the bones and the up axis: comparing
// names alone sent them to the network as they were, 12.6 cm to 17 m off). The run lands
// 0.67 cm off with mirror averaging (one pass: 0.997 cm, so it was marked may-fail then).
TEST_CASE("a clip with the model's joint names but another zero pose, unit or up axis is retargeted") {
  for (const Take& take : takes()) {
    for (const char* kind : {"t-pose", "along-x", "arms-up", "metres", "inches", "z-up"}) {
      INFO("rig " << kind << ", " << keys_line(take));
      const test::SyntheticRig rig = test::make_synthetic_rig(take.clip, rig_kind(kind));
      const Difference d = silk_difference(rig, take, {});
      INFO(d.line());
      CHECK_FALSE(d.retargeting.empty());
      CHECK(d.mean() < kSameInbetweenCm);
    }
  }
}

// The twist joint once taken for the hand (test_mapping.cpp) turned the model's hand with it:
// 2.9 cm off at the right hand on the walk, 6.7 cm on the run.
TEST_CASE("SILK on a rig with forearm twist joints equals SILK on the Bandai Namco clip through the retargeting") {
  for (const Take& take : takes()) {
    INFO(keys_line(take));
    const test::SyntheticRig rig = test::make_synthetic_rig(take.clip, rig_kind("twist"));
    const Difference d = silk_difference(rig, take, {}, true);
    INFO(d.line());
    CHECK(d.mean() < same_through_retargeting_cm(rig.spec));
    CHECK(d.max < 0.5);
  }
}

TEST_CASE("SILK runs on every real clip of the shared data, CMU and LaFAN1, and on Debian's CMU clips") {
  InbetweenOptions options;
  options.model = shipped_model();
  std::vector<std::string> files = test::list_files(test::shared_data("cmu"), ".bvh");
  for (const std::string& f : test::list_files(test::shared_data("lafan1-excerpts"), ".bvh")) files.push_back(f);
  // The cgspeed conversion of CMU subject 1 (LeftUpLeg, LeftToeBase: another convention than
  // subject 131's LeftHip, LeftToe), 120 fps: a jump and a climb on a playground frame
  // (Debian's assimp-testmodels, which scripts/install-deps installs), and a boxing take at
  // 100 fps whose Frames: line counts one frame short and whose LeftShoulder is the upper arm.
  for (const char* name : {"01_01.bvh", "01_03.bvh", "Boxing_Toes.bvh"})
    files.push_back(std::string("/usr/share/assimp/models/BVH/") + name);
  REQUIRE(files.size() >= 12);
  int ran = 0;
  for (const std::string& file : files) {
    INFO(file);
    const std::string text = test::read_text(file);
    const Clip clip = parse_bvh(text, file);
    if (clip.frames() < 100) continue;  // the 10-frame excerpt: its own test case below
    // One second of context, then gaps of one second (30 model frames) each.
    const int second = static_cast<int>(std::lround(1.0 / clip.frame_time));
    std::vector<int> keys;
    for (int f = 0; f < second; ++f) keys.push_back(f);
    for (int k = 1; k <= 4 && (k + 1) * second < clip.frames(); ++k) keys.push_back((k + 1) * second - 1);
    const InbetweenResult result = inbetween(clip, keys, options);
    CHECK_THAT(result.retargeting, Catch::StartsWith("retargeted onto the model's skeleton"));
    if (second != 30) CHECK_THAT(result.retargeting, Catch::Contains("resampled from"));
    const std::vector<std::string> before = test::motion_lines(text),
                                   after = test::motion_lines(write_bvh_over(text, result.clip, result.filled));
    REQUIRE(after.size() == before.size());
    int filled = 0;
    for (int f = 0; f < clip.frames(); ++f) {
      const bool gap = result.filled[static_cast<std::size_t>(f)];
      filled += gap;
      double moved = 0.0;
      bool same = true;
      for (int j = 0; j < clip.skeleton.size(); ++j) {
        const dquat& q = result.clip.local.rotation(f, j);
        const dvec3& p = result.clip.local.position(f, j);
        REQUIRE(std::isfinite(q.w + q.x + q.y + q.z + p.x + p.y + p.z));
        REQUIRE(glm::length(q) == Approx(1.0).margin(1e-6));
        moved = std::max(moved, 1.0 - std::abs(glm::dot(glm::normalize(q), glm::normalize(clip.local.rotation(f, j)))));
        same = same && q == clip.local.rotation(f, j) && p == clip.local.position(f, j);
      }
      if (gap) {
        CHECK(moved > 1e-6);  // SILK's motion, not the capture's
        CHECK(after[static_cast<std::size_t>(f)] != before[static_cast<std::size_t>(f)]);
      } else {
        CHECK(same);
        CHECK(after[static_cast<std::size_t>(f)] == before[static_cast<std::size_t>(f)]);
      }
    }
    CHECK(filled == static_cast<int>(keys.size() - static_cast<std::size_t>(second)) * (second - 1));
    ++ran;
  }
  CHECK(ran == static_cast<int>(files.size()) - 1);
}

TEST_CASE("at 120 fps the clip's frames between two model frames follow a curve without a kink at each") {
  // A gap of 120 frames is 30 model frames, 4 clip frames apart. Slerp between them moved the
  // joints in straight lines and turned their velocity at every model frame: the acceleration
  // at the model frames was many times that between them.
  const Clip clip = read_bvh_file(test::shared_data("cmu/131_01.bvh"));
  std::vector<int> keys;
  for (int f = 0; f < 120; ++f) keys.push_back(f);
  keys.push_back(239);
  InbetweenOptions options;
  options.model = shipped_model();
  const Clip out = inbetween(clip, keys, options).clip;
  const Poses global = forward_kinematics(out.skeleton, out.local);
  double at_model_frames = 0.0, between = 0.0;
  int n_at = 0, n_between = 0;
  for (int f = 120; f < 239; ++f)
    for (int j = 0; j < global.joints; ++j) {
      const double a = glm::length(global.position(f + 1, j) - 2.0 * global.position(f, j) + global.position(f - 1, j));
      if ((f - 119) % 4 == 0) at_model_frames += a, ++n_at;
      else between += a, ++n_between;
    }
  at_model_frames /= n_at, between /= n_between;
  INFO("mean acceleration at model frames " << at_model_frames << ", between them " << between);
  CHECK(between > 0.0);
  CHECK(at_model_frames < 2.0 * between);
}

TEST_CASE("SILK in-betweens CMU clips written without position channels and turns no joint much more than the capture") {
  // Exported in place, the hips never move: the network gets a walk on the spot, and its
  // in-between must still be a motion, with no joint spinning.
  InbetweenOptions options;
  options.model = shipped_model();
  for (const char* name : {"cmu/131_01.bvh", "cmu/131_03.bvh"}) {
    INFO(name);
    const Clip clip = test::rotations_only(read_bvh_file(test::shared_data(name)));
    const std::vector<int> keys = {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 130, 250, 490};
    const InbetweenResult result = inbetween(clip, keys, options);
    CHECK_THAT(result.retargeting, Catch::StartsWith("retargeted onto the model's skeleton"));
    for (const Gap& g : result.gaps) {
      INFO("gap " << g.start_key << "-" << g.target);
      const double made = rotation_step(result.clip.local, g.start_key, g.target);
      const double own = rotation_step(clip.local, g.start_key, g.target);
      CHECK(made > 0.0);
      CHECK(made <= std::max(1.5 * own, own + 10.0));
    }
    // Nothing moves the hips: no channel could carry it into the file.
    double moved = 0.0;
    for (int f = 0; f < clip.frames(); ++f)
      for (int j = 0; j < clip.skeleton.size(); ++j)
        moved = std::max(moved, glm::length(result.clip.local.position(f, j) - clip.skeleton.joints[j].offset));
    CHECK(moved < 1e-9);
  }
}

TEST_CASE("a mapped joint the clip never moves stays still in SILK's in-between") {
  // CMU's clavicles and LaFAN1's toes hold one rotation through every frame of their captures;
  // the model's clavicles and toes move. The joints below them still follow the model.
  InbetweenOptions options;
  options.model = shipped_model();
  InbetweenOptions interp = options;
  interp.method = InbetweenMethod::Interp;
  for (const auto& [file, held, below] : {std::tuple<const char*, const char*, const char*>{"cmu/131_02.bvh", "LeftCollar", "LeftShoulder"},
                                          {"lafan1-excerpts/walk1_subject1__frames0-1799.bvh", "RightToe", "RightFoot"}}) {
    INFO(file);
    const Clip clip = read_bvh_file(test::shared_data(file));
    const int scale = static_cast<int>(std::lround(1.0 / (30.0 * clip.frame_time)));
    std::vector<int> keys;
    for (int f = 0; f < 10 * scale; ++f) keys.push_back(f);
    keys.push_back(40 * scale), keys.push_back(80 * scale);
    const int j = clip.skeleton.find(held), follows = clip.skeleton.find(below);
    REQUIRE(j >= 0);
    REQUIRE(follows >= 0);
    const InbetweenResult r = inbetween(clip, keys, options), between = inbetween(clip, keys, interp);
    double moved = 0.0, off_interp = 0.0;
    REQUIRE(r.gaps.size() == 2);
    for (const Gap& g : r.gaps)
      for (int f = g.start_key + 1; f < g.target; ++f) {
        moved = std::max(moved, turn_angle(r.clip.local.rotation(f, j), clip.local.rotation(0, j)));
        off_interp = std::max(off_interp, turn_angle(r.clip.local.rotation(f, follows), between.clip.local.rotation(f, follows)));
      }
    CHECK(moved < 1e-6);
    CHECK(off_interp > 0.02);  // the model's, not interpolation's
  }
}

TEST_CASE("a LaFAN1 excerpt of 10 frames: a short gap is filled, no context before the clip needed") {
  const std::string text = test::read_text(test::shared_data("lafan1-excerpts/dance1_subject2__frames0-9.bvh"));
  const Clip clip = parse_bvh(text, "dance1_subject2__frames0-9.bvh");
  REQUIRE(clip.frames() == 10);
  InbetweenOptions options;
  options.model = shipped_model();
  for (const std::vector<int>& keys : {std::vector<int>{0, 9}, std::vector<int>{0, 1, 2, 5, 9}, std::vector<int>{6, 9}}) {
    INFO("keys " << keys.front() << " .. " << keys.back() << " (" << keys.size() << ")");
    // The core fills these, the context before frame 0 repeating frame 0; a refusal fails
    // here, and would have to be a silk::Error of one line.
    InbetweenResult result;
    try {
      result = inbetween(clip, keys, options);
    } catch (const Error& e) {
      FAIL_CHECK("refused: " << e.what());
      CHECK(std::string(e.what()).find('\n') == std::string::npos);
      continue;
    }
    const std::vector<std::string> before = test::motion_lines(text),
                                   after = test::motion_lines(write_bvh_over(text, result.clip, result.filled));
    REQUIRE(after.size() == before.size());
    for (int f = 0; f < clip.frames(); ++f) {
      const bool gap = result.filled[static_cast<std::size_t>(f)];
      CHECK(gap == (f > keys.front() && f < keys.back() && std::find(keys.begin(), keys.end(), f) == keys.end()));
      if (!gap) CHECK(after[static_cast<std::size_t>(f)] == before[static_cast<std::size_t>(f)]);
      for (int j = 0; j < clip.skeleton.size(); ++j) {
        const dquat& q = result.clip.local.rotation(f, j);
        REQUIRE(std::isfinite(q.w + q.x + q.y + q.z));
      }
    }
  }
  // Below 10 frames the mapping skips its test for twist joints (bones in line in every
  // frame), and the clip still maps and runs.
  Clip nine = clip;
  nine.local = clip.local.slice(0, 9);
  CHECK_NOTHROW(map_skeleton(nine));
  CHECK_NOTHROW(inbetween(nine, {0, 8}, options));
}

// The rigs' added joints (a second spine joint, a twist bone halfway along each forearm) take
// half the turn about their bone of the joint below them. Between the keys they share the turn
// the model puts there as the rig would have: the rig built from SILK's in-between of the
// Bandai Namco clip is the answer (met to 1e-4 degrees). Interpolating them instead is 2.5-6.3
// degrees off.
TEST_CASE("joints between two mapped ones share the model's turn between them") {
  for (const Take& take : takes()) {
    const BodyMapping own = map_skeleton(take.clip);
    InbetweenOptions reference_options;
    reference_options.model = shipped_model();
    reference_options.mapping = &own;
    const InbetweenResult reference = inbetween(take.clip, keys_of(take), reference_options);
    for (const char* kind : {"second-spine", "twist"}) {
      INFO("rig " << kind << ", " << keys_line(take));
      const test::SyntheticRig rig = test::make_synthetic_rig(take.clip, rig_kind(kind));
      const test::SyntheticRig expected = test::make_synthetic_rig(reference.clip, rig_kind(kind));
      const BodyMapping mapping = mapping_from_json(test::expected_mapping_json(rig, own), kind, rig.clip);
      InbetweenOptions options;
      options.model = shipped_model();
      options.mapping = &mapping;
      const InbetweenResult silk = inbetween(rig.clip, rig_keys(rig, take), options);
      options.method = InbetweenMethod::Interp;
      const InbetweenResult interp = inbetween(rig.clip, rig_keys(rig, take), options);
      double shared = 0.0, interpolated = 0.0;
      int count = 0;
      for (int j = 0; j < rig.clip.skeleton.size(); ++j) {
        const std::string& name = rig.clip.skeleton.joints[j].name;
        if (name.find("SpineMid") == std::string::npos && name.find("ForeArmTwist") == std::string::npos) continue;
        for (int f = 0; f < rig.clip.frames(); ++f) {
          if (!silk.filled[static_cast<std::size_t>(f)]) continue;
          const dquat& want = expected.clip.local.rotation(f, j);
          shared += turn_angle(silk.clip.local.rotation(f, j), want) * 180.0 / 3.14159265358979;
          interpolated += turn_angle(interp.clip.local.rotation(f, j), want) * 180.0 / 3.14159265358979;
          ++count;
        }
      }
      REQUIRE(count > 20);
      INFO("shared " << shared / count << " degrees, interpolated " << interpolated / count << " degrees off, mean");
      CHECK(shared / count < 0.01);
      CHECK(shared < 0.01 * interpolated);
    }
  }
}

// LaFAN1's Spine1 lies between the joints standing for the model's Spine and Chest and bends
// with them: the model's turn from Spine to Spine2 beyond the interpolation's, D, is split into
// two equal turns, one for Spine1 and one for Spine2, and the frames next to the keys move no
// more than the capture does.
TEST_CASE("an extra spine joint of a real rig takes an even share of the spine's bend") {
  const Clip clip = read_bvh_file(test::shared_data("lafan1-excerpts/walk1_subject1__frames0-1799.bvh"));
  const std::vector<int> keys = parse_keys("0-40,70,110", clip.frames());
  InbetweenOptions options;
  options.model = shipped_model();
  const InbetweenResult silk = inbetween(clip, keys, options);
  options.method = InbetweenMethod::Interp;
  const InbetweenResult interp = inbetween(clip, keys, options);
  const int spine = clip.skeleton.find("Spine"), mid = clip.skeleton.find("Spine1"), chest = clip.skeleton.find("Spine2");
  REQUIRE(clip.skeleton.joints[mid].parent == spine);
  REQUIRE(clip.skeleton.joints[chest].parent == mid);
  const Poses& out = silk.clip.local;
  const Poses& base = interp.clip.local;
  double largest = 0.0, bend = 0.0;
  int count = 0;
  for (int f = keys[40] + 1; f < keys.back(); ++f) {
    if (f == keys[41]) continue;
    const dquat d = out.rotation(f, mid) * out.rotation(f, chest) * glm::conjugate(base.rotation(f, mid) * base.rotation(f, chest));
    const double own = turn_angle(base.rotation(f, mid), out.rotation(f, mid));
    CHECK(own == Approx(turn_angle(dquat(1, 0, 0, 0), d) / 2.0).margin(1e-9));
    largest = std::max(largest, turn_angle(out.rotation(f - 1, mid), out.rotation(f, mid)));
    bend += own;
    ++count;
  }
  INFO("mean share " << bend / count * 180.0 / 3.14159265358979 << " degrees");
  CHECK(bend / count > 0.1 * 3.14159265358979 / 180.0);  // the model bends the spine (0.4 degrees): Spine1 follows
  double capture = 0.0;
  for (int f = 1; f < clip.frames(); ++f) capture = std::max(capture, turn_angle(clip.local.rotation(f - 1, mid), clip.local.rotation(f, mid)));
  CHECK(largest < 1.5 * capture);
}
