// Synthetic rigs with a known answer, for the mapping and retargeting tests: a Bandai Namco
// clip (the model's own skeleton) written onto another skeleton that moves exactly as it
// does. Each transformation changes one thing a real rig may do differently, and none moves a
// joint that stands for a Bandai Namco joint:
//   names       Mixamo, CMU (its BVH conversions' names and its ASF bones'), Unreal mannequin,
//               Daz, Character Creator, Rigify, Xsens MVN, Perception Neuron, OptiTrack
//               Motive, 3ds Max Biped (names with spaces), SMPL (the body model's joints, as
//               pose estimators and motion generators write them), misleading ones, or none
//               (j0, j1, ...), each with the joints
//               its convention adds (helper and twist bones, a pelvis apart from the hip, face
//               bones, fingers) and without those it lacks (Neuron's toes);
//   zero pose   each joint's axes turned by a constant C_j: the globals become G_j C_j and the
//               offsets C_parent⁻¹ offset (a T-pose, every bone along +X, arms up);
//   layout      rotation orders, position channels on every joint, metres or inches;
//   time        24, 60, 120 or 240 fps, the 30 fps clip resampled by slerp;
//   extra       fingers (moving or still), a twist joint halfway along each forearm that turns
//               only about the bone, more spine joints, the world turned to Z up, a game
//               rig's helpers (twist joints at a joint's own place, a scapula bone), a heel
//               under each foot.
// The rig is written with silk::write_bvh and read back with silk::parse_bvh, so the tests
// run the whole path a user's file takes. docs/retargeting.md describes what the core does
// with such rigs.
#pragma once
#include <map>
#include <string>
#include <vector>

#include "silk/clip.hpp"
#include "silk/mapping.hpp"

namespace silk::test {

enum class RigNames {
  Bandai, Mixamo, Cmu, CmuAsf, Unreal, Daz, CharacterCreator, Rigify, Xsens, Neuron, OptiTrack, Biped, Smpl, Misleading,
  Numbered
};
enum class ZeroPose { Bandai, TPose, AlongX, ArmsUp };
// Bandai: Bandai Namco's Z X Y; Mixed: each joint another of the six orders.
enum class RigOrders { Bandai, Zyx, Xyz, Yxz, Mixed };

struct RigSpec {
  std::string kind;  // names the rig in messages and its file
  RigNames names = RigNames::Bandai;
  ZeroPose zero_pose = ZeroPose::Bandai;
  RigOrders orders = RigOrders::Zyx;
  bool six_channels = false;  // position channels on every joint, as Bandai Namco has them
  double unit = 1.0;          // file units per centimetre
  double fps = 30.0;
  bool fingers = false;       // index and middle fingers that curl, a thumb that holds still
  bool twist = false;         // a joint halfway along each forearm, turning about the bone
  int extra_spine = 0;        // joints splitting the bone from Spine to Chest in equal parts
  bool z_up = false;          // the whole world turned so that up is +Z
  bool prop = false;          // a sword held in the right hand: two bones past it, 80 cm on
  bool heels = false;         // a still heel joint under each foot, at the back of the sole
  bool long_end_sites = false;  // the hands' End Sites as long as a hand (Xsens's, assimp's Boxing_Toes)
  // A game rig's helpers: twist joints at the upper arms' and the ankles' own places, the arms'
  // carrying the bone, and a short scapula bone between each clavicle and upper arm.
  bool game_helpers = false;
  // The root joint carries the hips' ground track and heading (a game export's root motion),
  // or, with hips_on_root, all of their motion: the hips then have no position channels, and
  // their rotation channels hold still.
  bool root_motion = false;
  bool hips_on_root = false;
};

/// The Bandai Namco clip itself (6 channels, Z X Y, cm, 30 fps), then one rig per
/// transformation, then one with all of them at once.
std::vector<RigSpec> synthetic_rig_kinds();

struct SyntheticRig {
  RigSpec spec;
  std::string bvh;          // the rig's clip as write_bvh wrote it
  Clip clip;                // parse_bvh of `bvh`
  std::vector<int> source;  // per joint of `clip`: the Bandai Namco joint it stands for, or -1

  /// The joint of `clip` that stands for Bandai Namco joint `bandai_joint`, or -1.
  int joint_for(int bandai_joint) const;
  /// The frame of `clip` at the time of the Bandai Namco clip's frame `bandai_frame`, or -1
  /// when none falls on it.
  int frame_at(int bandai_frame) const;
  /// A position in the rig's world, back in the Bandai Namco clip's (centimetres, +Y up).
  dvec3 to_bandai_world(const dvec3& p) const;
};

/// Writes the Bandai Namco clip `bandai` onto the rig `spec` describes.
SyntheticRig make_synthetic_rig(const Clip& bandai, const RigSpec& spec);

/// Any clip as an exporter writes it "in place": its position channels dropped, so every joint
/// stays at its offset and a root that is the hips never leaves the origin (the feet hang
/// below it). Written with write_bvh and read back, as the rigs are.
Clip rotations_only(const Clip& clip);

/// Part name ("hips", "spine 1", "left thigh", ...) -> joint name, as BodyMapping::parts has them.
std::map<std::string, std::string> parts_by_name(const BodyMapping& mapping, const Skeleton& skeleton);

/// The parts map_skeleton should find on the rig: those of the Bandai Namco clip's mapping,
/// each on the joint that stands for it; the spine is every joint from the hips to the chest.
std::map<std::string, std::string> expected_parts(const SyntheticRig& rig, const BodyMapping& bandai_mapping);

/// The expected parts as a JSON mapping (mapping_from_json's format), "up" included, for
/// measuring the retargeting on a rig whatever map_skeleton finds on it.
std::string expected_mapping_json(const SyntheticRig& rig, const BodyMapping& bandai_mapping);

/// The motion lines of BVH text (every line after "Frame Time:"), each with its line ending.
std::vector<std::string> motion_lines(const std::string& bvh);

}  // namespace silk::test
