// The skeleton mapping (mapping.hpp, docs/retargeting.md): on synthetic rigs whose answer is
// known (synthetic_rig.hpp), on the real LaFAN1 and CMU clips, through JSON, and its refusals.
#include <catch2/catch.hpp>

#include <map>
#include <string>
#include <tuple>
#include <vector>

#include <nlohmann/json.hpp>

#include "silk/bvh.hpp"
#include "silk/error.hpp"
#include "silk/kinematics.hpp"
#include "silk/mapping.hpp"
#include "synthetic_rig.hpp"
#include "test_support.hpp"

using namespace silk;

namespace {

Clip bandai_walk() { return read_bvh_file(test::source_path("samples/bandai/dataset-2_walk_normal_001.bvh")); }

// The parts that differ between what map_skeleton found and what was expected, one per line.
std::string differences(const std::map<std::string, std::string>& found, const std::map<std::string, std::string>& expected) {
  std::string out;
  for (const auto& [part, joint] : expected) {
    const auto f = found.find(part);
    if (f == found.end()) out += part + ": expected " + joint + ", found nothing\n";
    else if (f->second != joint) out += part + ": expected " + joint + ", found " + f->second + "\n";
  }
  for (const auto& [part, joint] : found)
    if (!expected.count(part)) out += part + ": found " + joint + ", expected nothing\n";
  return out;
}

// map_skeleton on the rig: "" when it finds exactly the expected parts and up axis, else what
// differs (or the refusal).
std::string mapping_problem(const test::SyntheticRig& rig, const BodyMapping& bandai_mapping) {
  try {
    const BodyMapping m = map_skeleton(rig.clip);
    std::string problem = differences(test::parts_by_name(m, rig.clip.skeleton), test::expected_parts(rig, bandai_mapping));
    const dvec3 up = rig.spec.z_up ? dvec3(0, 0, 1) : dvec3(0, 1, 0);
    if (m.up != up) problem += "up: expected " + std::string(rig.spec.z_up ? "+Z" : "+Y") + ", found another axis\n";
    return problem;
  } catch (const Error& e) {
    return std::string("refused: ") + e.what();
  }
}

bool one_sentence(const std::string& message) {
  return !message.empty() && message.find('\n') == std::string::npos && message.find(". ") == std::string::npos;
}

std::string refusal(const Clip& clip) {
  try {
    map_skeleton(clip);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

// The clip without the joint `name` and everything below it.
Clip without(const Clip& clip, const std::string& name) {
  const int cut = clip.skeleton.find(name);
  std::vector<int> keep, index(clip.skeleton.joints.size(), -1);
  for (int j = 0; j < clip.skeleton.size(); ++j)
    if (!clip.skeleton.is_ancestor(cut, j)) index[j] = static_cast<int>(keep.size()), keep.push_back(j);
  Clip out;
  out.frame_time = clip.frame_time;
  out.local = Poses(clip.frames(), static_cast<int>(keep.size()));
  for (std::size_t k = 0; k < keep.size(); ++k) {
    Joint joint = clip.skeleton.joints[keep[k]];
    if (joint.parent >= 0) joint.parent = index[joint.parent];
    out.skeleton.joints.push_back(joint);
    for (int f = 0; f < clip.frames(); ++f) {
      out.local.rotation(f, static_cast<int>(k)) = clip.local.rotation(f, keep[k]);
      out.local.position(f, static_cast<int>(k)) = clip.local.position(f, keep[k]);
    }
  }
  for (Joint& j : out.skeleton.joints) j.has_end_site = true;
  for (const Joint& j : out.skeleton.joints)
    if (j.parent >= 0) out.skeleton.joints[j.parent].has_end_site = false;
  return out;
}

// What a mapping says, as joint indices, for comparing two mappings of one skeleton.
std::vector<int> joints_of(const BodyMapping& m) {
  std::vector<int> out = {m.hips, m.neck, m.head};
  out.insert(out.end(), m.spine.begin(), m.spine.end());
  for (const LimbJoints* l : {&m.left, &m.right})
    out.insert(out.end(), {l->clavicle, l->upper_arm, l->forearm, l->hand, l->thigh, l->shin, l->foot, l->toe});
  return out;
}

// A mapping's JSON with one change made to it.
std::string edited(const BodyMapping& m, const Skeleton& s, void (*edit)(nlohmann::json&)) {
  nlohmann::json j = nlohmann::json::parse(mapping_to_json(m, s));
  edit(j);
  return j.dump();
}

// The rigs map_skeleton does not map as the original yet (each has its own test case below).
bool known_to_differ(const test::RigSpec& spec) { return spec.twist || spec.z_up; }

}  // namespace

TEST_CASE("on every synthetic rig the mapping finds the Bandai Namco original's parts") {
  const Clip bandai = bandai_walk();
  const BodyMapping original = map_skeleton(bandai);
  REQUIRE(original.parts.size() == 21);  // every part, clavicles and toes included
  int rigs = 0;
  for (const test::RigSpec& spec : test::synthetic_rig_kinds()) {
    if (known_to_differ(spec)) continue;
    INFO("rig " << spec.kind);
    const test::SyntheticRig rig = test::make_synthetic_rig(bandai, spec);
    CHECK(mapping_problem(rig, original) == "");
    ++rigs;
  }
  CHECK(rigs >= 20);
}

TEST_CASE("each convention's names tell left from right and are known for every part") {
  const Clip bandai = bandai_walk();
  int rigs = 0;
  for (const test::RigSpec& spec : test::synthetic_rig_kinds()) {
    if (spec.names == test::RigNames::Numbered || spec.names == test::RigNames::Misleading) continue;
    // A game rig's upper arm is the twist joint under it, which carries the bone.
    if (spec.game_helpers) continue;
    INFO("rig " << spec.kind);
    ++rigs;
    for (const BodyMapping::Part& part : map_skeleton(test::make_synthetic_rig(bandai, spec).clip).parts) {
      INFO(part.name << ": " << part.reason);
      if (part.name == "left thigh" || part.name == "left clavicle") CHECK_THAT(part.reason, Catch::Contains("from the names"));
      // The limbs' parts; a convention's spine, neck and head may use its own words (Rigify's
      // neck is "DEF-spine.004").
      const bool limb = part.name.rfind("left ", 0) == 0 || part.name.rfind("right ", 0) == 0;
      // SMPL calls its toe "Foot" (and its foot "Ankle").
      const bool smpl_toe = spec.names == test::RigNames::Smpl && part.name.find("toe") != std::string::npos;
      if (limb && !smpl_toe) CHECK_THAT(part.reason, Catch::Contains("a usual one"));
    }
  }
  CHECK(rigs >= 30);
}

TEST_CASE("a rig without usable names is mapped from its motion, and misleading names are overruled") {
  const Clip bandai = bandai_walk();
  for (const char* kind : {"numbered", "misleading"}) {
    INFO("rig " << kind);
    test::RigSpec spec;
    for (const test::RigSpec& s : test::synthetic_rig_kinds())
      if (s.kind == kind) spec = s;
    const test::SyntheticRig rig = test::make_synthetic_rig(bandai, spec);
    const BodyMapping m = map_skeleton(rig.clip);
    for (const BodyMapping::Part& part : m.parts) {
      INFO(part.name << ": " << part.reason);
      if (spec.names == test::RigNames::Numbered) {
        CHECK_THAT(part.reason, Catch::Contains("not a known one"));
        if (part.name == "left thigh") CHECK_THAT(part.reason, Catch::Contains("from the motion"));
      }
      // The hips are called "Spine", the left foot "LeftToe".
      if (spec.names == test::RigNames::Misleading && part.name == "hips")
        CHECK_THAT(part.reason, Catch::Contains("named like a spine, which the structure overrules"));
      if (spec.names == test::RigNames::Misleading && part.name == "left foot")
        CHECK_THAT(part.reason, Catch::Contains("named like a toe, which the structure overrules"));
    }
  }
}

// The hand is the joint at the end of the forearm's segment (its two halves in line), not the
// twist joint halfway along it (which was taken once: "left hand: expected Hand_L, found
// ForeArmTwist_L").
TEST_CASE("a twist joint halfway along each forearm is not taken for the hand") {
  const Clip bandai = bandai_walk();
  const BodyMapping original = map_skeleton(bandai);
  for (const test::RigSpec& spec : test::synthetic_rig_kinds()) {
    if (!spec.twist || spec.z_up) continue;
    INFO("rig " << spec.kind);
    CHECK(mapping_problem(test::make_synthetic_rig(bandai, spec), original) == "");
  }
}

// The tallest axis is up, pointing to the side the body stands on. A body's chain ends (two
// feet at the bottom, two hands at the hips' height, one head at the top) lie below its
// middle, so pointing up toward them read the Z-up walk as -Z up and refused it.
TEST_CASE("a Z-up rig is read with +Z up and the original's parts") {
  const Clip bandai = bandai_walk();
  const BodyMapping original = map_skeleton(bandai);
  for (const test::RigSpec& spec : test::synthetic_rig_kinds()) {
    if (!spec.z_up) continue;
    INFO("rig " << spec.kind);
    CHECK(mapping_problem(test::make_synthetic_rig(bandai, spec), original) == "");
  }
}

// The Bandai Namco walk with both upper arms turned out level in every frame, as a T-pose
// holds them: arms as wide as the body is tall.
Clip arms_out(Clip clip) {
  const Skeleton& s = clip.skeleton;
  const Poses g = forward_kinematics(s, clip.local);
  for (int f = 0; f < clip.frames(); ++f) {
    const dvec3 left = glm::normalize(g.position(f, s.find("UpperArm_L")) - g.position(f, s.find("UpperArm_R")));
    for (const auto& [upper, lower, side] : {std::tuple<const char*, const char*, double>{"UpperArm_L", "LowerArm_L", 1.0},
                                             {"UpperArm_R", "LowerArm_R", -1.0}}) {
      const int u = s.find(upper), parent = s.joints[u].parent;
      const dvec3 bone = glm::normalize(g.position(f, s.find(lower)) - g.position(f, u));
      const dquat raised = shortest_arc(bone, side * left) * g.rotation(f, u);
      clip.local.rotation(f, u) = glm::normalize(glm::conjugate(g.rotation(f, parent)) * raised);
    }
  }
  return clip;
}

// Read Z-up with its arms out, the walk is wider along X than deep along Y and not 1.5 times
// taller along Z than wide: the tallest-axis rule reads X as up, and no body stands that way.
// Read along the other axes, it stands on +Z.
TEST_CASE("a Z-up rig holding its arms out as wide as it is tall is read with +Z up") {
  const Clip bandai = arms_out(bandai_walk());
  const BodyMapping original = map_skeleton(bandai);
  test::RigSpec spec;
  spec.kind = "z-up-arms-out";
  spec.names = test::RigNames::Mixamo;
  spec.z_up = true;
  const test::SyntheticRig rig = test::make_synthetic_rig(bandai, spec);
  REQUIRE(mapping_problem(rig, original) == "");
  // A mapping given without its up axis stands on the same one.
  const BodyMapping m = map_skeleton(rig.clip);
  const BodyMapping given = mapping_from_json(edited(m, rig.clip.skeleton, [](nlohmann::json& j) { j.erase("up"); }), "m.json", rig.clip);
  CHECK(given.up == dvec3(0, 0, 1));
}

// map_skeleton gives the spine every joint from the hips to the chest, five on a rig like the
// Unreal mannequin's spine_01 .. spine_05, and `silk inbetween --mapping` takes back what
// `silk info` prints. Found by fuzz_mapping
// (tests/data/fuzz-regressions/fuzz_mapping/spine_of_five_joints.bin), when the JSON allowed 4.
TEST_CASE("a rig with five spine joints: its mapping reads back from its JSON") {
  const Clip bandai = bandai_walk();
  test::RigSpec spec;
  spec.kind = "five-spine-joints";
  spec.names = test::RigNames::Unreal;
  spec.extra_spine = 3;
  const test::SyntheticRig rig = test::make_synthetic_rig(bandai, spec);
  REQUIRE(mapping_problem(rig, map_skeleton(bandai)) == "");
  const BodyMapping m = map_skeleton(rig.clip);
  CHECK(m.spine.size() == 5);
  const BodyMapping back = mapping_from_json(mapping_to_json(m, rig.clip.skeleton), "mapping.json", rig.clip);
  CHECK(joints_of(back) == joints_of(m));
}

// A clip that stands still in its zero pose (here a T-pose, legs and arms straight) for 10
// frames or more: with the knee straight in every frame, the thigh and the shin are in line
// like a bone and its twist joint, which left the leg one long bone and refused the clip
// ("no foot: ..."); such a limb is read again without joining. Found by fuzz_mapping.
namespace {

// `frames` frames of the clip's zero pose: every rotation zero, every bone at its offset, the
// root where the clip's first frame has it.
Clip standing_still(const Clip& clip, int frames) {
  Clip still = clip;
  still.local = clip.local.slice(0, frames);
  for (int f = 0; f < still.frames(); ++f)
    for (int j = 0; j < still.skeleton.size(); ++j) {
      still.local.rotation(f, j) = dquat(1, 0, 0, 0);
      if (j > 0) still.local.position(f, j) = still.skeleton.joints[j].offset;
    }
  return still;
}

}  // namespace

TEST_CASE("a rig standing still in a T-pose with straight knees and elbows maps") {
  const Clip bandai = bandai_walk();
  test::RigSpec spec;
  spec.kind = "still-t-pose";
  spec.zero_pose = test::ZeroPose::TPose;
  const test::SyntheticRig rig = test::make_synthetic_rig(bandai, spec);
  const Clip still = standing_still(rig.clip, 20);
  Clip one = still;
  one.local = still.local.slice(0, 1);
  CHECK_NOTHROW(map_skeleton(one));
  CHECK_NOTHROW(map_skeleton(still));
}

// Standing still, a twist joint inside a limb bone cannot show that it only twists: Daz's
// lShldrTwist, lForearmTwist and lThighTwist are known by their names. Read as bones of their
// own, they once made the forearm the upper arm and a finger the hand.
TEST_CASE("a Daz rig standing still in its T-pose maps its limbs past the twist joints") {
  const Clip bandai = bandai_walk();
  test::RigSpec spec;
  spec.kind = "still-daz";
  spec.names = test::RigNames::Daz;
  spec.zero_pose = test::ZeroPose::TPose;
  spec.fingers = true;
  const test::SyntheticRig rig = test::make_synthetic_rig(bandai, spec);
  const Clip still = standing_still(rig.clip, 3);
  const auto parts = test::parts_by_name(map_skeleton(still), still.skeleton);
  for (const auto& [part, joint] : std::map<std::string, std::string>{
           {"left clavicle", "lCollar"}, {"left upper arm", "lShldrBend"}, {"left forearm", "lForearmBend"},
           {"left hand", "lHand"}, {"left thigh", "lThighBend"}, {"left shin", "lShin"}, {"right upper arm", "rShldrBend"},
           {"right forearm", "rForearmBend"}, {"right hand", "rHand"}, {"right thigh", "rThighBend"}, {"head", "head"}}) {
    INFO(part);
    CHECK(parts.at(part) == joint);
  }
}

// A staff held down to the ground: its tip is the body's lowest chain end, and it meets each
// foot at the hips; once the lowest end was a foot by fiat, and the staff was a leg.
TEST_CASE("a staff held down past the feet is no leg") {
  const Clip bandai = bandai_walk();
  test::RigSpec spec;
  spec.kind = "staff";
  spec.names = test::RigNames::Xsens;
  spec.prop = true;
  test::SyntheticRig rig = test::make_synthetic_rig(bandai, spec);
  const int tip = rig.clip.skeleton.find("SwordTip");
  REQUIRE(tip >= 0);
  rig.clip.skeleton.joints[tip].offset *= 4.0;  // 280 cm on and 120 cm down from the grip
  for (int f = 0; f < rig.clip.frames(); ++f) rig.clip.local.position(f, tip) = rig.clip.skeleton.joints[tip].offset;
  const Poses g = forward_kinematics(rig.clip.skeleton, rig.clip.local);
  CHECK(g.position(0, tip).y < g.position(0, rig.clip.skeleton.find("LeftToe")).y);
  CHECK(mapping_problem(rig, map_skeleton(bandai)) == "");
}

TEST_CASE("LaFAN1 excerpts map onto their usual joints") {
  const std::map<std::string, std::string> expected = {
      {"hips", "Hips"},         {"spine 1", "Spine"},          {"spine 2", "Spine1"},         {"spine 3", "Spine2"},
      {"neck", "Neck"},         {"head", "Head"},              {"left clavicle", "LeftShoulder"}, {"left upper arm", "LeftArm"},
      {"left forearm", "LeftForeArm"}, {"left hand", "LeftHand"}, {"left thigh", "LeftUpLeg"}, {"left shin", "LeftLeg"},
      {"left foot", "LeftFoot"}, {"left toe", "LeftToe"},      {"right clavicle", "RightShoulder"}, {"right upper arm", "RightArm"},
      {"right forearm", "RightForeArm"}, {"right hand", "RightHand"}, {"right thigh", "RightUpLeg"}, {"right shin", "RightLeg"},
      {"right foot", "RightFoot"}, {"right toe", "RightToe"}};
  const std::vector<std::string> files = test::list_files(test::shared_data("lafan1-excerpts"), ".bvh");
  REQUIRE(files.size() >= 6);
  for (const std::string& file : files) {
    INFO(file);
    const Clip clip = read_bvh_file(file);
    const BodyMapping m = map_skeleton(clip);
    CHECK(differences(test::parts_by_name(m, clip.skeleton), expected) == "");
    CHECK(m.up == dvec3(0, 1, 0));
  }
}

TEST_CASE("CMU 131 maps LeftHip, LeftKnee, LeftAnkle, LeftCollar, LeftShoulder, LeftElbow, LeftWrist") {
  const std::map<std::string, std::string> expected = {
      {"hips", "Hips"},          {"spine 1", "lowerback"},       {"spine 2", "Chest"},          {"spine 3", "Chest2"},
      {"neck", "lowerneck"},     {"head", "Head"},               {"left clavicle", "LeftCollar"}, {"left upper arm", "LeftShoulder"},
      {"left forearm", "LeftElbow"}, {"left hand", "LeftWrist"}, {"left thigh", "LeftHip"},     {"left shin", "LeftKnee"},
      {"left foot", "LeftAnkle"}, {"left toe", "LeftToe"},       {"right clavicle", "RightCollar"}, {"right upper arm", "RightShoulder"},
      {"right forearm", "RightElbow"}, {"right hand", "RightWrist"}, {"right thigh", "RightHip"}, {"right shin", "RightKnee"},
      {"right foot", "RightAnkle"}, {"right toe", "RightToe"}};
  for (const char* name : {"cmu/131_01.bvh", "cmu/131_02.bvh", "cmu/131_03.bvh"}) {
    INFO(name);
    const Clip clip = read_bvh_file(test::shared_data(name));
    const BodyMapping m = map_skeleton(clip);
    CHECK(differences(test::parts_by_name(m, clip.skeleton), expected) == "");
    CHECK(m.up == dvec3(0, 1, 0));
  }
}

TEST_CASE("assimp's Boxing_Toes maps its LeftShoulder as the upper arm and its End-Site-tipped wrists as hands") {
  // Debian's assimp-testmodels (scripts/install-deps): Ab, Chest, LeftCollar, LeftShoulder,
  // LeftElbow, LeftWrist, the wrist a leaf whose End Site is as long as a hand (15 cm), so the
  // arm's chain has four long bones and the last of them ends at no joint.
  const std::map<std::string, std::string> expected = {
      {"hips", "Hips"}, {"spine 1", "Ab"}, {"spine 2", "Chest"}, {"neck", "Neck"}, {"head", "Head"},
      {"left clavicle", "LeftCollar"}, {"left upper arm", "LeftShoulder"}, {"left forearm", "LeftElbow"},
      {"left hand", "LeftWrist"}, {"left thigh", "LeftHip"}, {"left shin", "LeftKnee"}, {"left foot", "LeftAnkle"},
      {"left toe", "LeftToes"}, {"right clavicle", "RightCollar"}, {"right upper arm", "RightShoulder"},
      {"right forearm", "RightElbow"}, {"right hand", "RightWrist"}, {"right thigh", "RightHip"},
      {"right shin", "RightKnee"}, {"right foot", "RightAnkle"}, {"right toe", "RightToes"}};
  const Clip clip = read_bvh_file("/usr/share/assimp/models/BVH/Boxing_Toes.bvh");
  CHECK(clip.frames() == 3070);  // its Frames: line says 3069
  const BodyMapping m = map_skeleton(clip);
  CHECK(differences(test::parts_by_name(m, clip.skeleton), expected) == "");
  CHECK(m.up == dvec3(0, 1, 0));
  for (const BodyMapping::Part& part : m.parts)
    if (part.name == "spine 1") CHECK_THAT(part.reason, Catch::Contains("its name is a usual one for it"));
}

TEST_CASE("joints at one place: the hand is the joint that turns and the one its fingers start from") {
  // CMU 131's LeftWrist carries a still lhand at its own place, and the fingers hang from that;
  // Debian's CMU 01_01 and 01_03 start both LeftFingerBase and LThumb at LeftHand's place, and
  // LeftFingerBase turns. The hand is LeftWrist and LeftHand: the wrist is not split in two.
  const std::vector<std::pair<std::string, std::string>> clips = {
      {test::shared_data("cmu/131_01.bvh"), "Wrist"},
      {"/usr/share/assimp/models/BVH/01_01.bvh", "Hand"},
      {"/usr/share/assimp/models/BVH/01_03.bvh", "Hand"}};
  for (const auto& [path, hand] : clips) {
    INFO(path);
    const Clip clip = read_bvh_file(path);
    const std::map<std::string, std::string> parts = test::parts_by_name(map_skeleton(clip), clip.skeleton);
    CHECK(parts.at("left hand") == "Left" + hand);
    CHECK(parts.at("right hand") == "Right" + hand);
  }
}

TEST_CASE("a clip without position channels maps as it does with them and stands up") {
  // CMU's root is its hips, at the origin when nothing moves it: the feet and most chain ends
  // lie below the origin, which reads as a body upside down by where the ground would be.
  for (const std::string& file : {test::source_path("samples/bandai/dataset-2_walk_normal_001.bvh"),
                                  test::shared_data("lafan1-excerpts/walk1_subject1__frames0-1799.bvh"),
                                  test::shared_data("cmu/131_01.bvh"), test::shared_data("cmu/131_03.bvh")}) {
    INFO(file);
    const Clip clip = read_bvh_file(file);
    const Clip still = test::rotations_only(clip);
    const BodyMapping m = map_skeleton(clip);
    const BodyMapping s = map_skeleton(still);
    CHECK(joints_of(s) == joints_of(m));
    CHECK(s.up == m.up);
    // A mapping given without its up axis stands the given head above the given feet.
    const BodyMapping given = mapping_from_json(edited(m, clip.skeleton, [](nlohmann::json& j) { j.erase("up"); }), "m.json", still);
    CHECK(given.up == m.up);
  }
}

TEST_CASE("a mapping written as JSON reads back as the same joints") {
  std::vector<Clip> clips = {bandai_walk(), read_bvh_file(test::shared_data("lafan1-excerpts/walk1_subject1__frames0-1799.bvh")),
                             read_bvh_file(test::shared_data("cmu/131_02.bvh"))};
  for (const test::RigSpec& spec : test::synthetic_rig_kinds())
    if (!known_to_differ(spec)) clips.push_back(test::make_synthetic_rig(clips[0], spec).clip);
  for (const Clip& clip : clips) {
    INFO(clip.skeleton.joints[1].name << " (" << clip.skeleton.size() << " joints)");
    const BodyMapping m = map_skeleton(clip);
    const std::string text = mapping_to_json(m, clip.skeleton);
    const BodyMapping back = mapping_from_json(text, "mapping.json", clip);
    CHECK(joints_of(back) == joints_of(m));
    CHECK(back.up == m.up);
    CHECK(glm::length(back.forward - m.forward) < 1e-9);
    CHECK(mapping_to_json(back, clip.skeleton) == text);
    CHECK(back.parts.size() == m.parts.size());
  }
  // The up axis given in the file wins over the one measured.
  const Clip& bandai = clips[0];
  const BodyMapping m = map_skeleton(bandai);
  const BodyMapping z = mapping_from_json(edited(m, bandai.skeleton, [](nlohmann::json& j) { j["up"] = "-z"; }), "m.json", bandai);
  CHECK(z.up == dvec3(0, 0, -1));
  // clavicle, toe and up may be left out.
  const BodyMapping bare = mapping_from_json(edited(m, bandai.skeleton, [](nlohmann::json& j) {
                                               j.erase("up");
                                               j["left"].erase("clavicle"), j["left"].erase("toe");
                                             }),
                                             "m.json", bandai);
  CHECK(bare.left.clavicle == -1);
  CHECK(bare.left.toe == -1);
  CHECK(bare.up == dvec3(0, 1, 0));
}

TEST_CASE("a JSON mapping's errors name the file and the field") {
  const Clip bandai = bandai_walk();
  const BodyMapping m = map_skeleton(bandai);
  const Skeleton& s = bandai.skeleton;
  const auto message = [&](const std::string& text) {
    try {
      mapping_from_json(text, "rig.json", bandai);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  const struct {
    std::string text;
    std::vector<std::string> says;
  } bad[] = {
      {edited(m, s, [](nlohmann::json& j) { j["hips"] = "Pelvis"; }), {"\"hips\"", "'Pelvis'", "not a joint of the clip"}},
      {edited(m, s, [](nlohmann::json& j) { j["left"]["hand"] = "Hand"; }), {"\"left.hand\"", "'Hand'", "not a joint"}},
      {edited(m, s, [](nlohmann::json& j) { j["spine"][1] = "Chestt"; }), {"\"spine\"[1]", "'Chestt'"}},
      {edited(m, s, [](nlohmann::json& j) { std::swap(j["left"]["thigh"], j["left"]["shin"]); }),
       {"left leg", "'UpperLeg_L' does not hang below 'LowerLeg_L'"}},
      {edited(m, s, [](nlohmann::json& j) { j["right"]["upper_arm"] = "UpperArm_L"; }), {"right arm", "does not hang below"}},
      {edited(m, s, [](nlohmann::json& j) { j["spine"] = {"Chest", "Spine"}; }), {"spine", "'Spine' does not hang below 'Chest'"}},
      {edited(m, s, [](nlohmann::json& j) { j["left"].erase("hand"); }), {"\"left.hand\" is missing"}},
      {edited(m, s, [](nlohmann::json& j) { j.erase("neck"); }), {"\"neck\" is missing"}},
      {edited(m, s, [](nlohmann::json& j) { j.erase("right"); }), {"\"right\" must be an object"}},
      {edited(m, s, [](nlohmann::json& j) { j["spine"] = nlohmann::json::array(); }), {"\"spine\" must be a list of joint names"}},
      {edited(m, s, [](nlohmann::json& j) { j["head"] = 5; }), {"\"head\" must be a joint name"}},
      {edited(m, s, [](nlohmann::json& j) { j["up"] = "w"; }), {"\"up\" must be one of x, y, z, -x, -y, -z"}},
      {edited(m, s, [](nlohmann::json& j) { j["up"] = 1; }), {"\"up\" must be one of"}},
      {"{\"hips\": ", {"expected a JSON object"}},
      {"[1, 2]", {"expected a JSON object"}},
  };
  for (const auto& b : bad) {
    INFO(b.text);
    const std::string said = message(b.text);
    CHECK_THAT(said, Catch::StartsWith("rig.json: "));
    for (const std::string& part : b.says) CHECK_THAT(said, Catch::Contains(part));
    CHECK(one_sentence(said));
  }
}

TEST_CASE("a skeleton that is no humanoid is refused in one sentence naming what is missing") {
  // Three joints in a chain.
  const Clip chain = parse_bvh(
      "HIERARCHY\nROOT a\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
      " JOINT b\n {\n  OFFSET 0 10 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n"
      "  JOINT c\n  {\n   OFFSET 0 10 0\n   CHANNELS 3 Zrotation Xrotation Yrotation\n"
      "   End Site\n   {\n    OFFSET 0 10 0\n   }\n  }\n }\n}\n"
      "MOTION\nFrames: 2\nFrame Time: 0.0333333\n0 0 0 0 0 0 0 0 0 0 0 0\n1 0 0 5 0 0 5 0 0 5 0 0\n",
      "chain.bvh");
  const Clip bandai = bandai_walk();
  const Clip one_leg = without(bandai, "UpperLeg_R");
  const Clip no_head = without(bandai, "Neck");
  const Clip one_arm = without(bandai, "Shoulder_R");
  const struct {
    const char* what;
    const Clip* clip;
    std::vector<std::string> says;
  } cases[] = {
      {"a chain of three joints", &chain, {"not a humanoid", "1 chain end,", "head, two hands, two feet"}},
      {"one leg", &one_leg, {"not a humanoid", "4 chain ends", "two feet"}},
      {"no neck and head", &no_head, {"not a humanoid", "4 chain ends", "head"}},
      {"one arm", &one_arm, {"not a humanoid", "4 chain ends", "two hands"}},
  };
  for (const auto& c : cases) {
    INFO(c.what);
    const std::string said = refusal(*c.clip);
    INFO("refusal: " << said);
    REQUIRE(!said.empty());
    for (const std::string& part : c.says) CHECK_THAT(said, Catch::Contains(part));
    CHECK(one_sentence(said));
  }
  Clip empty = chain;
  empty.local = Poses(0, chain.skeleton.size());
  CHECK_THAT(refusal(empty), Catch::Contains("no frames"));
}

// `clip` with a joint called `name` between `child` and its parent, at the parent's place and
// turning with it (MoDi's zero-length Hips_LeftUpLeg), and `child`'s subtree cut at `cut`
// with an End Site where `cut` was.
Clip reduced(const Clip& clip, const std::string& child, const std::string& name, const std::string& cut) {
  const Joint& cut_joint = clip.skeleton.joints[clip.skeleton.find(cut)];
  Clip out = without(clip, cut);
  out.skeleton.joints[out.skeleton.find(clip.skeleton.joints[cut_joint.parent].name)].end_site = cut_joint.offset;
  const int c = out.skeleton.find(child);
  Joint added;
  added.name = name;
  added.parent = out.skeleton.joints[c].parent;
  added.channels = {{Channel::Kind::Rotation, Axis::Z}, {Channel::Kind::Rotation, Axis::X}, {Channel::Kind::Rotation, Axis::Y}};
  Clip result = out;
  result.skeleton.joints.insert(result.skeleton.joints.begin() + c, added);
  for (std::size_t j = 0; j < result.skeleton.joints.size(); ++j)
    if (static_cast<int>(j) != c && result.skeleton.joints[j].parent >= c) ++result.skeleton.joints[j].parent;
  result.skeleton.joints[c + 1].parent = c;
  result.local = Poses(out.frames(), result.skeleton.size());
  for (int f = 0; f < out.frames(); ++f)
    for (int j = 0; j < result.skeleton.size(); ++j) {
      const int from = j < c ? j : j == c ? -1 : j - 1;
      result.local.rotation(f, j) = from < 0 ? dquat(1, 0, 0, 0) : out.local.rotation(f, from);
      result.local.position(f, j) = from < 0 ? dvec3(0.0) : out.local.position(f, from);
    }
  return parse_bvh(write_bvh(result), "reduced.bvh");
}

// An elbow held straight in every frame (as in a short window of a benchmark) puts the forearm
// in line with the upper arm, so the two join like a bone and its twist joint: the clavicle and
// that joined bone were read as upper arm and forearm. They are no human's, so the arm is read
// again without joining.
TEST_CASE("an arm held straight through the clip maps its upper arm and not its clavicle") {
  Clip clip = bandai_walk();
  const int elbow = clip.skeleton.find("LowerArm_R");
  for (int f = 0; f < clip.frames(); ++f) clip.local.rotation(f, elbow) = dquat(1, 0, 0, 0);
  const std::map<std::string, std::string> parts = test::parts_by_name(map_skeleton(clip), clip.skeleton);
  CHECK(parts.at("right clavicle") == "Shoulder_R");
  CHECK(parts.at("right upper arm") == "UpperArm_R");
  CHECK(parts.at("right forearm") == "LowerArm_R");
  CHECK(parts.at("right hand") == "Hand_R");
}

// MoDi's reduced skeleton ends each leg at an End Site below the knee, under a zero-length joint
// at the hips: its 7 cm hip bone and 41 cm thigh were read as a thigh and a shin, both thighs at
// the hips ("no sides: the two thighs coincide in every frame"). It has no foot.
TEST_CASE("legs that end below the knee under a zero-length hip joint are refused for their feet") {
  Clip clip = bandai_walk();
  for (const char* side : {"L", "R"})
    clip = reduced(clip, std::string("UpperLeg_") + side, std::string("Hips_UpperLeg_") + side, std::string("Foot_") + side);
  const std::string said = refusal(clip);
  CHECK_THAT(said, Catch::StartsWith("no foot: the leg ending at 'LowerLeg_"));
  CHECK(one_sentence(said));
}

// With fingers the one-legged body has chain ends enough: the lowest other chain end whose
// chain meets the foot well above it is a fingertip, and the refusal once blamed the spine
// ("no spine: no chain with a head and two arms rises from where the legs meet").
TEST_CASE("a one-legged skeleton with fingers is refused for its missing leg") {
  const Clip bandai = bandai_walk();
  test::RigSpec fingers;
  fingers.kind = "fingers";
  fingers.fingers = true;
  const std::string said = refusal(without(test::make_synthetic_rig(bandai, fingers).clip, "UpperLeg_R"));
  CHECK_THAT(said, Catch::StartsWith("no legs") || Catch::StartsWith("no foot"));
  CHECK(one_sentence(said));
}

TEST_CASE("name_side reads the conventions' side marks") {
  for (const char* left : {"LeftUpLeg", "mixamorig:LeftArm", "thigh_l", "L_Hand", "lShin", "LHipJoint", "DEF-thigh.L", "Hand_L"})
    CHECK(name_side(left) == 1);
  for (const char* right : {"RightUpLeg", "mixamorig7:RightHand", "calf_r", "R_Foot", "rThigh", "RThumb", "Toes_R"})
    CHECK(name_side(right) == -1);
  for (const char* neither : {"Hips", "spine_01", "LeftRight", "j12", "Lower", "Root"}) CHECK(name_side(neither) == 0);
}
