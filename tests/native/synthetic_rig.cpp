// Synthetic rigs (synthetic_rig.hpp): the Bandai Namco clip's global motion is carried onto
// the rig joint by joint, each transformation below changes that motion or the joints, and
// only the last step turns globals into a skeleton and local poses.
#include "synthetic_rig.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <functional>
#include <set>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "silk/bvh.hpp"
#include "silk/kinematics.hpp"
#include "silk/rotation.hpp"

namespace silk::test {
namespace {

constexpr double kPi = 3.14159265358979323846;
double radians(double degrees) { return degrees * kPi / 180.0; }

// Where a joint's bone points in a T-pose facing +Z, left being +X.
enum class Region { Up, Left, Right, Down, Forward };

// One joint of the rig being built. Its motion is global, in the Bandai Namco clip's world,
// and in that clip's joint axes until the zero pose turns them.
struct RigJoint {
  std::string name;
  int source = -1;  // the Bandai Namco joint it stands for, -1 for an added one
  int parent = -1;
  int side = 0;     // +1 left, -1 right, 0 the middle
  Region region = Region::Up;
  double order = 0.0;  // among its siblings in the file
  dvec3 end_site{0.0};
  std::vector<dquat> rotation;  // per frame
  std::vector<dvec3> position;
};

struct Rig {
  double frame_time = 1.0 / 30.0;
  std::vector<RigJoint> joints;  // parents may come after children until depth_first()

  int frames() const { return joints.empty() ? 0 : static_cast<int>(joints[0].rotation.size()); }
  int find_source(const std::string& bandai_name, const Skeleton& bandai) const {
    const int b = bandai.find(bandai_name);
    for (std::size_t j = 0; j < joints.size(); ++j)
      if (b >= 0 && joints[j].source == b) return static_cast<int>(j);
    throw std::logic_error("synthetic rig: no joint stands for " + bandai_name);
  }
  std::vector<int> children(int j) const {
    std::vector<int> out;
    for (std::size_t c = 0; c < joints.size(); ++c)
      if (joints[c].parent == j) out.push_back(static_cast<int>(c));
    std::sort(out.begin(), out.end(), [&](int a, int b) { return joints[a].order < joints[b].order; });
    return out;
  }
};

// The shortest turn taking direction a onto direction b (half a turn about a perpendicular
// when they are opposite).
dquat arc(dvec3 a, dvec3 b) {
  a = glm::normalize(a), b = glm::normalize(b);
  const double c = glm::dot(a, b);
  if (c < -1.0 + 1e-12) {
    const dvec3 axis = glm::cross(a, std::abs(a.x) < 0.6 ? dvec3(1, 0, 0) : dvec3(0, 1, 0));
    return glm::angleAxis(kPi, glm::normalize(axis));
  }
  return glm::normalize(dquat(1.0 + c, glm::cross(a, b)));
}

// --- Time ------------------------------------------------------------------------------------

// The clip at `fps`: each new frame the slerp of the two frames around its time. The clip's
// rate is taken as the whole number its frame time rounds to: Bandai Namco files say 0.033333,
// which is 30 fps, not 30.0003.
Clip resample(const Clip& clip, double fps) {
  const double ratio = std::round(1.0 / clip.frame_time) / fps;  // source frames per new frame
  Clip out = clip;
  out.frame_time = 1.0 / fps;
  if (ratio == 1.0) return out;
  const int frames = static_cast<int>(std::floor((clip.frames() - 1) / ratio + 1e-9)) + 1;
  out.local = Poses(frames, clip.local.joints);
  for (int f = 0; f < frames; ++f) {
    const double u = f * ratio;
    const int k = std::min(static_cast<int>(std::floor(u + 1e-9)), clip.frames() - 1);
    const double w = std::max(0.0, u - k);
    for (int j = 0; j < clip.local.joints; ++j) {
      const int k2 = std::min(k + 1, clip.frames() - 1);
      out.local.rotation(f, j) = w < 1e-9 ? clip.local.rotation(k, j)
                                          : slerp_shorter_arc(clip.local.rotation(k, j), clip.local.rotation(k2, j), w);
      out.local.position(f, j) = clip.local.position(k, j) + w * (clip.local.position(k2, j) - clip.local.position(k, j));
    }
  }
  return out;
}

// --- The Bandai Namco joints -------------------------------------------------------------------

int bandai_side(const std::string& name) {
  if (name.size() > 2 && name.compare(name.size() - 2, 2, "_L") == 0) return 1;
  if (name.size() > 2 && name.compare(name.size() - 2, 2, "_R") == 0) return -1;
  return 0;
}

Region bandai_region(const std::string& name) {
  const auto starts = [&](const char* prefix) { return name.rfind(prefix, 0) == 0; };
  if (starts("Shoulder") || starts("UpperArm") || starts("LowerArm") || starts("Hand"))
    return bandai_side(name) > 0 ? Region::Left : Region::Right;
  if (starts("UpperLeg") || starts("LowerLeg")) return Region::Down;
  if (starts("Foot") || starts("Toes")) return Region::Forward;
  return Region::Up;
}

Rig rig_of(const Clip& clip) {
  const Poses g = forward_kinematics(clip.skeleton, clip.local);
  Rig rig;
  rig.frame_time = clip.frame_time;
  for (int j = 0; j < clip.skeleton.size(); ++j) {
    const Joint& joint = clip.skeleton.joints[j];
    RigJoint r;
    r.name = joint.name;
    r.source = j;
    r.parent = joint.parent;
    r.side = bandai_side(joint.name);
    r.region = bandai_region(joint.name);
    r.order = j;
    r.end_site = joint.end_site;
    for (int f = 0; f < g.frames; ++f) r.rotation.push_back(g.rotation(f, j)), r.position.push_back(g.position(f, j));
    rig.joints.push_back(std::move(r));
  }
  return rig;
}

// --- Added joints ------------------------------------------------------------------------------

// Each hand's End Site 18 cm on along its bone (Bandai Namco's are at the joint): the arm's
// chain then ends in a bone as long as half its forearm, which the mapping must not take for it.
void extend_hands(Rig& rig, const Skeleton& bandai) {
  for (RigJoint& j : rig.joints)
    if (j.source >= 0 && (j.name == "Hand_L" || j.name == "Hand_R"))
      j.end_site = 18.0 * glm::normalize(bandai.joints[static_cast<std::size_t>(j.source)].offset);
}

// A new last child of `parent` at `offset` in its axes, turned by local(f) in frame f.
int add_child(Rig& rig, int parent, const std::string& name, const dvec3& offset, const std::function<dquat(int)>& local,
              const dvec3& end_site) {
  RigJoint r;
  r.name = name;
  r.parent = parent;
  r.side = rig.joints[parent].side;
  r.region = rig.joints[parent].region;
  r.order = 1000.0 + static_cast<double>(rig.joints.size());
  r.end_site = end_site;
  for (int f = 0; f < rig.frames(); ++f) {
    const dquat& g = rig.joints[parent].rotation[f];
    r.rotation.push_back(glm::normalize(g * local(f)));
    r.position.push_back(rig.joints[parent].position[f] + g * offset);
  }
  rig.joints.push_back(std::move(r));
  return static_cast<int>(rig.joints.size()) - 1;
}

// A new joint between `child` and its parent, at `fraction` of the bone from the parent,
// turned from the parent only about the bone, by `share` of the child's own turn about it:
// so the child keeps its place and its global rotation.
int split_bone(Rig& rig, int child, const std::string& name, double fraction, double share) {
  const int parent = rig.joints[child].parent;
  RigJoint r;
  r.name = name;
  r.parent = parent;
  r.side = rig.joints[child].side;
  r.region = rig.joints[child].region;
  r.order = rig.joints[child].order - 0.5;
  const RigJoint &a = rig.joints[parent], &b = rig.joints[child];
  const dvec3 bone = glm::conjugate(a.rotation[0]) * (b.position[0] - a.position[0]);
  const dvec3 axis = glm::length(bone) > 1e-9 ? glm::normalize(bone) : dvec3(1, 0, 0);
  for (int f = 0; f < rig.frames(); ++f) {
    const dquat local = glm::conjugate(a.rotation[f]) * b.rotation[f];
    const double angle = 2.0 * std::atan2(glm::dot(dvec3(local.x, local.y, local.z), axis), local.w);
    r.rotation.push_back(glm::normalize(a.rotation[f] * glm::angleAxis(share * angle, axis)));
    r.position.push_back(a.position[f] + fraction * (b.position[f] - a.position[f]));
  }
  rig.joints.push_back(std::move(r));
  const int added = static_cast<int>(rig.joints.size()) - 1;
  rig.joints[child].parent = added;
  return added;
}

// A joint at the parent's place with the parent's rotation, above `child` (CMU's LHipJoint).
int add_zero_length(Rig& rig, int child, const std::string& name) { return split_bone(rig, child, name, 0.0, 0.0); }

// The root above the hips (Bandai Namco's joint_Root, still on the floor) carries the hips'
// place on the ground and their heading, as a game engine's root motion does: the hips' own
// channels then move only against it. With `all`, it carries the hips' whole motion, 5 cm
// below them in their axes: the hips hold still against it. It no longer stands for the still
// joint_Root.
void carry_root_motion(Rig& rig, const Skeleton& bandai, bool all) {
  RigJoint& root = rig.joints[rig.find_source("joint_Root", bandai)];
  root.source = -1;
  root.name = "root";
  const RigJoint& hips = rig.joints[rig.find_source("Hips", bandai)];
  const dvec3 forward0 = hips.rotation[0] * dvec3(0, 0, 1);
  const double yaw0 = std::atan2(forward0.x, forward0.z);
  for (int f = 0; f < rig.frames(); ++f) {
    const dvec3 forward = hips.rotation[f] * dvec3(0, 0, 1);
    root.rotation[f] = all ? hips.rotation[f] : glm::angleAxis(std::atan2(forward.x, forward.z) - yaw0, dvec3(0, 1, 0));
    root.position[f] = all ? hips.position[f] - hips.rotation[f] * dvec3(0.0, 5.0, 0.0)
                           : dvec3(hips.position[f].x, 0.0, hips.position[f].z);
  }
}

// --- Names -------------------------------------------------------------------------------------

const char* const kBandaiJoints[] = {"joint_Root", "Hips",       "Spine",      "Chest",      "Neck",       "Head",
                                     "Shoulder_L", "UpperArm_L", "LowerArm_L", "Hand_L",     "Shoulder_R", "UpperArm_R",
                                     "LowerArm_R", "Hand_R",     "UpperLeg_L", "LowerLeg_L", "Foot_L",     "Toes_L",
                                     "UpperLeg_R", "LowerLeg_R", "Foot_R",     "Toes_R"};

// The rig's name of each Bandai Namco joint, in kBandaiJoints' order; "" drops the joint.
std::vector<std::string> convention_names(RigNames names) {
  switch (names) {
    case RigNames::Mixamo:
      return {"",
              "mixamorig:Hips",         "mixamorig:Spine",         "mixamorig:Spine1",       "mixamorig:Neck",
              "mixamorig:Head",         "mixamorig:LeftShoulder",  "mixamorig:LeftArm",      "mixamorig:LeftForeArm",
              "mixamorig:LeftHand",     "mixamorig:RightShoulder", "mixamorig:RightArm",     "mixamorig:RightForeArm",
              "mixamorig:RightHand",    "mixamorig:LeftUpLeg",     "mixamorig:LeftLeg",      "mixamorig:LeftFoot",
              "mixamorig:LeftToeBase",  "mixamorig:RightUpLeg",    "mixamorig:RightLeg",     "mixamorig:RightFoot",
              "mixamorig:RightToeBase"};
    case RigNames::Cmu:
      return {"",          "Hips",       "Spine",        "Spine1",    "Neck",        "Head",
              "LeftShoulder", "LeftArm", "LeftForeArm",  "LeftHand",  "RightShoulder", "RightArm",
              "RightForeArm", "RightHand", "LeftUpLeg",  "LeftLeg",   "LeftFoot",    "LeftToeBase",
              "RightUpLeg", "RightLeg",  "RightFoot",    "RightToeBase"};
    case RigNames::CmuAsf:  // the ASF skeleton's bones: the side glued in lowercase, the root is the hips
      return {"",          "root",      "lowerback", "thorax",    "lowerneck", "head",
              "lclavicle", "lhumerus",  "lradius",   "lwrist",    "rclavicle", "rhumerus",
              "rradius",   "rwrist",    "lfemur",    "ltibia",    "lfoot",     "ltoes",
              "rfemur",    "rtibia",    "rfoot",     "rtoes"};
    case RigNames::OptiTrack:  // Motive's skeleton: a capital side glued to a short word
      return {"",          "Hip",   "Ab",    "Chest",     "Neck",   "Head",  "LShoulder", "LUArm",
              "LFArm",     "LHand", "RShoulder", "RUArm", "RFArm",  "RHand", "LThigh",    "LShin",
              "LFoot",     "LToe",  "RThigh",    "RShin", "RFoot",  "RToe"};
    case RigNames::Unreal:
      return {"root",        "pelvis",     "spine_01",   "spine_02", "neck_01",     "head",
              "clavicle_l",  "upperarm_l", "lowerarm_l", "hand_l",   "clavicle_r",  "upperarm_r",
              "lowerarm_r",  "hand_r",     "thigh_l",    "calf_l",   "foot_l",      "ball_l",
              "thigh_r",     "calf_r",     "foot_r",     "ball_r"};
    case RigNames::Daz:  // Genesis: the side glued to the word; the twist joints are added
      return {"",           "hip",          "abdomenLower", "chestUpper", "neckLower",    "head",
              "lCollar",    "lShldrBend",   "lForearmBend", "lHand",      "rCollar",      "rShldrBend",
              "rForearmBend", "rHand",      "lThighBend",   "lShin",      "lFoot",        "lMetatarsals",
              "rThighBend", "rShin",        "rFoot",        "rMetatarsals"};
    case RigNames::CharacterCreator:
      return {"CC_Base_BoneRoot",  "CC_Base_Hip",        "CC_Base_Waist",      "CC_Base_Spine02",   "CC_Base_NeckTwist01",
              "CC_Base_Head",      "CC_Base_L_Clavicle", "CC_Base_L_Upperarm", "CC_Base_L_Forearm", "CC_Base_L_Hand",
              "CC_Base_R_Clavicle", "CC_Base_R_Upperarm", "CC_Base_R_Forearm", "CC_Base_R_Hand",   "CC_Base_L_Thigh",
              "CC_Base_L_Calf",    "CC_Base_L_Foot",     "CC_Base_L_ToeBase",  "CC_Base_R_Thigh",   "CC_Base_R_Calf",
              "CC_Base_R_Foot",    "CC_Base_R_ToeBase"};
    case RigNames::Rigify:  // the deform bones alone, each limb bone in two segments
      return {"",               "DEF-spine",       "DEF-spine.001",   "DEF-spine.003", "DEF-spine.004",  "DEF-spine.006",
              "DEF-shoulder.L", "DEF-upper_arm.L", "DEF-forearm.L",   "DEF-hand.L",    "DEF-shoulder.R", "DEF-upper_arm.R",
              "DEF-forearm.R",  "DEF-hand.R",      "DEF-thigh.L",     "DEF-shin.L",    "DEF-foot.L",     "DEF-toe.L",
              "DEF-thigh.R",    "DEF-shin.R",      "DEF-foot.R",      "DEF-toe.R"};
    case RigNames::Xsens:  // MVN's segments: the clavicle is "Shoulder", the spine its vertebrae
      return {"",              "Pelvis",        "L5",           "T8",           "Neck",          "Head",
              "LeftShoulder",  "LeftUpperArm",  "LeftForeArm",  "LeftHand",     "RightShoulder", "RightUpperArm",
              "RightForeArm",  "RightHand",     "LeftUpperLeg", "LeftLowerLeg", "LeftFoot",      "LeftToe",
              "RightUpperLeg", "RightLowerLeg", "RightFoot",    "RightToe"};
    case RigNames::Neuron:  // Perception Neuron: no toes, fingers from InHand joints
      return {"",              "Hips",       "Spine",        "Spine2",      "Neck",          "Head",
              "LeftShoulder",  "LeftArm",    "LeftForeArm",  "LeftHand",    "RightShoulder", "RightArm",
              "RightForeArm",  "RightHand",  "LeftUpLeg",    "LeftLeg",     "LeftFoot",      "",
              "RightUpLeg",    "RightLeg",   "RightFoot",    ""};
    case RigNames::Biped:  // 3ds Max: names with spaces
      return {"Bip01",            "Bip01 Pelvis",     "Bip01 Spine",      "Bip01 Spine1",   "Bip01 Neck",       "Bip01 Head",
              "Bip01 L Clavicle", "Bip01 L UpperArm", "Bip01 L Forearm",  "Bip01 L Hand",   "Bip01 R Clavicle", "Bip01 R UpperArm",
              "Bip01 R Forearm",  "Bip01 R Hand",     "Bip01 L Thigh",    "Bip01 L Calf",   "Bip01 L Foot",     "Bip01 L Toe0",
              "Bip01 R Thigh",    "Bip01 R Calf",     "Bip01 R Foot",     "Bip01 R Toe0"};
    case RigNames::Smpl:  // the body model's 24 joints: three spine joints, the toe called Foot
      return {"",         "Pelvis",     "Spine1",  "Spine3",  "Neck",     "Head",    "L_Collar", "L_Shoulder",
              "L_Elbow",  "L_Wrist",    "R_Collar", "R_Shoulder", "R_Elbow", "R_Wrist", "L_Hip",    "L_Knee",
              "L_Ankle",  "L_Foot",     "R_Hip",   "R_Knee",  "R_Ankle",  "R_Foot"};
    case RigNames::Misleading:  // each name a usual one for another part
      return {"Hips",         "Spine",        "Chest",       "Neck",         "Head",      "Jaw",
              "LeftChest",    "LeftShoulder", "LeftArm",     "LeftForeArm",  "RightChest", "RightShoulder",
              "RightArm",     "RightForeArm", "LeftLeg",     "LeftFoot",     "LeftToe",   "LeftBall",
              "RightLeg",     "RightFoot",    "RightToe",    "RightBall"};
    case RigNames::Bandai:
    case RigNames::Numbered:  // numbered once the joints are in file order
      return {std::begin(kBandaiJoints), std::end(kBandaiJoints)};
  }
  return {};
}

std::string snake_case(const std::string& name) {
  std::string out;
  for (std::size_t i = 0; i < name.size(); ++i) {
    const unsigned char c = static_cast<unsigned char>(name[i]);
    if (i > 0 && std::isupper(c)) out += '_';
    out += static_cast<char>(std::tolower(c));
  }
  return out;
}

// An added joint's name in the convention: `base` ("HandIndex1", "ForeArmTwist") on `side`.
std::string added_name(RigNames names, const std::string& base, int side) {
  const std::string word = side > 0 ? "Left" : side < 0 ? "Right" : "";
  switch (names) {
    case RigNames::Mixamo: return "mixamorig:" + word + base;
    case RigNames::Cmu:
    case RigNames::Xsens:
    case RigNames::Neuron:
    case RigNames::Misleading: return word + base;
    case RigNames::Daz: return (side > 0 ? "l" : side < 0 ? "r" : "") + base;
    case RigNames::CmuAsf: return (side > 0 ? "l" : side < 0 ? "r" : "") + snake_case(base);
    case RigNames::OptiTrack: return (side > 0 ? "L" : side < 0 ? "R" : "") + base;
    case RigNames::Smpl: return (side > 0 ? "L_" : side < 0 ? "R_" : "") + base;
    case RigNames::Biped: return "Bip01 " + std::string(side > 0 ? "L " : side < 0 ? "R " : "") + base;
    case RigNames::CharacterCreator: return "CC_Base_" + std::string(side > 0 ? "L_" : side < 0 ? "R_" : "") + base;
    case RigNames::Rigify: return "DEF-" + snake_case(base) + (side > 0 ? ".L" : side < 0 ? ".R" : "");
    case RigNames::Unreal: return snake_case(base) + (side > 0 ? "_l" : side < 0 ? "_r" : "");
    case RigNames::Bandai:
    case RigNames::Numbered: return base + (side > 0 ? "_L" : side < 0 ? "_R" : "");
  }
  return base;
}

// A joint that holds still under `parent`, `offset` and its End Site `end_site` given in the
// world at frame 0, relative to the parent.
int add_still(Rig& rig, int parent, const std::string& name, const dvec3& offset, const dvec3& end_site) {
  const dquat inv = glm::conjugate(rig.joints[parent].rotation[0]);
  return add_child(rig, parent, name, inv * offset, [](int) { return dquat(1, 0, 0, 0); }, inv * end_site);
}

// A helper joint under `parent` that moves as `followed` does in the world (Unreal's IK bones).
int add_following(Rig& rig, int parent, const std::string& name, int followed) {
  RigJoint r;
  r.name = name;
  r.parent = parent;
  r.region = rig.joints[followed].region;
  r.order = 1000.0 + static_cast<double>(rig.joints.size());
  r.rotation = rig.joints[followed].rotation;
  r.position = rig.joints[followed].position;
  rig.joints.push_back(std::move(r));
  return static_cast<int>(rig.joints.size()) - 1;
}

// A zero-length joint under the hips that both thighs hang from (Daz's and Character
// Creator's pelvis, apart from the hip the spine rises from).
void add_pelvis(Rig& rig, const Skeleton& bandai, const std::string& name) {
  const int pelvis = add_zero_length(rig, rig.find_source("UpperLeg_L", bandai), name);
  rig.joints[rig.find_source("UpperLeg_R", bandai)].parent = pelvis;
}

// Still leaves about the head: eyes to each side above it and a jaw below (no End Site on the
// head then: its chain ends in the face).
void add_face(Rig& rig, const Skeleton& bandai, int head, const std::string& eye_l, const std::string& eye_r,
              const std::string& jaw) {
  const dvec3 lateral = glm::normalize(rig.joints[rig.find_source("Shoulder_L", bandai)].position[0] -
                                       rig.joints[rig.find_source("Shoulder_R", bandai)].position[0]);
  const dvec3 up(0, 1, 0);
  add_still(rig, head, eye_l, 7.0 * up + 3.0 * lateral, 1.0 * lateral);
  add_still(rig, head, eye_r, 7.0 * up - 3.0 * lateral, -1.0 * lateral);
  add_still(rig, head, jaw, -1.0 * up, -4.0 * up);
}

// Still leaves halfway along each upper arm, forearm, thigh and shin (Unreal's and Character
// Creator's twist bones, which hang beside the limb rather than in it), named name(k, side)
// for those four bones in that order.
void add_twist_leaves(Rig& rig, const Skeleton& bandai, const std::function<std::string(int, int)>& name) {
  static const char* const bones[4][2] = {{"UpperArm", "LowerArm"}, {"LowerArm", "Hand"}, {"UpperLeg", "LowerLeg"}, {"LowerLeg", "Foot"}};
  for (int side : {1, -1})
    for (int k = 0; k < 4; ++k) {
      const std::string mark = side > 0 ? "_L" : "_R";
      const int joint = rig.find_source(bones[k][0] + mark, bandai), child = rig.find_source(bones[k][1] + mark, bandai);
      const dvec3 half = 0.5 * (rig.joints[child].position[0] - rig.joints[joint].position[0]);
      add_still(rig, joint, name(k, side), half, 0.2 * half);
    }
}

// Joints a convention has that Bandai Namco does not: Mixamo's end joints; CMU's zero-length
// hip and lower-back joints, second neck joint and still fingers; Unreal's IK helper bones,
// which follow the feet and hands from the root, and its twist leaves; Daz's pelvis, twist
// joints inside each limb bone, toes and face; Character Creator's pelvis, twist leaves and
// face; Rigify's limb bones in two segments and its pelvis and breast leaves; the extra spine
// and neck joints of each.
void add_convention_joints(Rig& rig, const Skeleton& bandai, RigNames names) {
  const auto still = [](int) { return dquat(1, 0, 0, 0); };
  const auto source = [&](const char* name) { return rig.find_source(name, bandai); };
  const auto sided = [](int side, const char* left, const char* right) { return side > 0 ? left : right; };
  const auto split_spine = [&](const std::vector<std::string>& added) {  // between Spine and Chest, from Spine up
    for (std::size_t k = 0; k < added.size(); ++k)
      split_bone(rig, source("Chest"), added[k], 1.0 / static_cast<double>(added.size() + 1 - k), 0.5);
  };
  if (names == RigNames::Unreal) {
    const int root = source("joint_Root");
    const int feet = add_still(rig, root, "ik_foot_root", dvec3(0.0), dvec3(0.0));
    add_following(rig, feet, "ik_foot_l", source("Foot_L"));
    add_following(rig, feet, "ik_foot_r", source("Foot_R"));
    const int hands = add_still(rig, root, "ik_hand_root", dvec3(0.0), dvec3(0.0));
    const int gun = add_following(rig, hands, "ik_hand_gun", source("Hand_R"));
    add_following(rig, gun, "ik_hand_l", source("Hand_L"));
    add_following(rig, gun, "ik_hand_r", source("Hand_R"));
    add_twist_leaves(rig, bandai, [](int k, int side) {
      static const char* const names[] = {"upperarm", "lowerarm", "thigh", "calf"};
      return std::string(names[k]) + "_twist_01" + (side > 0 ? "_l" : "_r");
    });
  }
  if (names == RigNames::Daz) {
    add_pelvis(rig, bandai, "pelvis");
    split_spine({"abdomenUpper", "chestLower"});
    split_bone(rig, source("Head"), "neckUpper", 0.5, 0.5);
    add_face(rig, bandai, source("Head"), "lEye", "rEye", "lowerJaw");
    for (int side : {1, -1}) {
      const std::string s = side > 0 ? "l" : "r";
      split_bone(rig, source(sided(side, "LowerArm_L", "LowerArm_R")), s + "ShldrTwist", 0.5, 0.5);
      split_bone(rig, source(sided(side, "Hand_L", "Hand_R")), s + "ForearmTwist", 0.5, 0.5);
      split_bone(rig, source(sided(side, "LowerLeg_L", "LowerLeg_R")), s + "ThighTwist", 0.5, 0.5);
      const int toes = source(sided(side, "Toes_L", "Toes_R")), foot = source(sided(side, "Foot_L", "Foot_R"));
      const dvec3 along = rig.joints[toes].position[0] - rig.joints[foot].position[0];
      add_still(rig, toes, s + "Toe", 0.4 * along, 0.2 * along);
    }
  }
  if (names == RigNames::CharacterCreator) {
    add_pelvis(rig, bandai, "CC_Base_Pelvis");
    split_spine({"CC_Base_Spine01"});
    split_bone(rig, source("Head"), "CC_Base_NeckTwist02", 0.5, 0.5);
    const int face = add_still(rig, source("Head"), "CC_Base_FacialBone", dvec3(0.0, 3.0, 0.0), dvec3(0.0));
    add_face(rig, bandai, face, "CC_Base_L_Eye", "CC_Base_R_Eye", "CC_Base_JawRoot");
    add_twist_leaves(rig, bandai, [](int k, int side) {
      static const char* const names[] = {"Upperarm", "Forearm", "Thigh", "Calf"};
      return std::string(side > 0 ? "CC_Base_L_" : "CC_Base_R_") + names[k] + "Twist01";
    });
  }
  if (names == RigNames::Rigify) {
    split_spine({"DEF-spine.002"});
    split_bone(rig, source("Head"), "DEF-spine.005", 0.5, 0.5);
    for (int side : {1, -1}) {
      const std::string s = side > 0 ? ".L" : ".R";
      split_bone(rig, source(sided(side, "LowerArm_L", "LowerArm_R")), "DEF-upper_arm" + s + ".001", 0.5, 0.5);
      split_bone(rig, source(sided(side, "Hand_L", "Hand_R")), "DEF-forearm" + s + ".001", 0.5, 0.5);
      split_bone(rig, source(sided(side, "LowerLeg_L", "LowerLeg_R")), "DEF-thigh" + s + ".001", 0.5, 0.5);
      split_bone(rig, source(sided(side, "Foot_L", "Foot_R")), "DEF-shin" + s + ".001", 0.5, 0.5);
      const int thigh = source(sided(side, "UpperLeg_L", "UpperLeg_R")), hips = source("Hips");
      const dvec3 out = rig.joints[thigh].position[0] - rig.joints[hips].position[0];
      add_still(rig, hips, "DEF-pelvis" + s, 0.5 * out, dvec3(0.0, -6.0, 0.0) + 0.3 * out);
      const int shoulder = source(sided(side, "Shoulder_L", "Shoulder_R")), chest = source("Chest");
      add_still(rig, chest, "DEF-breast" + s, 0.5 * (rig.joints[shoulder].position[0] - rig.joints[chest].position[0]) - dvec3(0.0, 8.0, 0.0),
                dvec3(0.0, 0.0, 0.0));
    }
  }
  if (names == RigNames::Xsens) split_spine({"L3", "T12"});
  if (names == RigNames::Smpl) {
    split_spine({"Spine2"});
    for (int side : {1, -1}) {  // L_Hand: a still leaf a palm past the wrist, where the fingers would start
      const int hand = source(sided(side, "Hand_L", "Hand_R"));
      const dvec3 along = glm::normalize(rig.joints[hand].position[0] - rig.joints[rig.joints[hand].parent].position[0]);
      add_still(rig, hand, side > 0 ? "L_Hand" : "R_Hand", 8.0 * along, dvec3(0.0));
    }
  }
  if (names == RigNames::Biped) {
    const int head = source("Head");
    add_still(rig, head, "Bip01 HeadNub", dvec3(0.0, 15.0, 0.0), dvec3(0.0));
    for (int side : {1, -1}) {
      const int toe = source(sided(side, "Toes_L", "Toes_R"));
      add_still(rig, toe, side > 0 ? "Bip01 L Toe0Nub" : "Bip01 R Toe0Nub", 0.3 * (rig.joints[toe].position[0] - rig.joints[source(sided(side, "Foot_L", "Foot_R"))].position[0]), dvec3(0.0));
    }
  }
  if (names == RigNames::Neuron) {
    split_spine({"Spine1"});
    split_bone(rig, source("Head"), "Neck1", 0.5, 0.5);
  }
  if (names == RigNames::Mixamo) {
    add_child(rig, rig.find_source("Head", bandai), "mixamorig:HeadTop_End", {15.0, 0.0, 0.0}, still, dvec3(0.0));
    for (int side : {1, -1}) {
      const int toe = rig.find_source(side > 0 ? "Toes_L" : "Toes_R", bandai);
      add_child(rig, toe, added_name(names, "Toe_End", side), {side * 6.0, 0.0, 0.0}, still, dvec3(0.0));
    }
  }
  if (names == RigNames::Cmu || names == RigNames::CmuAsf) {
    // The ASF skeleton's bones and its BVH conversions' names for them: zero-length hip joints,
    // the neck in two, a hand past the wrist with its fingers, and a thumb.
    const bool asf = names == RigNames::CmuAsf;
    const auto named = [&](int side, const char* bone, const char* converted) {
      return asf ? std::string(side > 0 ? "l" : "r") + bone : added_name(names, converted, side);
    };
    for (int side : {1, -1}) add_zero_length(rig, rig.find_source(side > 0 ? "UpperLeg_L" : "UpperLeg_R", bandai),
                                             asf ? named(side, "hipjoint", "") : side > 0 ? "LHipJoint" : "RHipJoint");
    if (!asf) add_zero_length(rig, rig.find_source("Spine", bandai), "LowerBack");
    split_bone(rig, rig.find_source("Head", bandai), asf ? "upperneck" : "Neck1", 0.5, 0.5);
    for (int side : {1, -1}) {
      const int hand = rig.find_source(side > 0 ? "Hand_L" : "Hand_R", bandai);
      const double s = side;
      const int base = add_child(rig, hand, named(side, "hand", "FingerBase"), {s * 3.0, 0.0, 0.0}, still, dvec3(0.0));
      add_child(rig, base, named(side, "fingers", "HandIndex1"), {s * 3.0, 0.0, 0.0}, still, {s * 2.5, 0.0, 0.0});
      add_child(rig, hand, asf ? named(side, "thumb", "") : side > 0 ? "LThumb" : "RThumb", {s * 2.0, 0.0, 2.5}, still,
                {s * 2.5, 0.0, 0.0});
    }
  }
}

// --- Extra joints ------------------------------------------------------------------------------

// Index and middle fingers curling back and forth, each joint with its own phase, and a thumb
// held at a constant angle.
void add_fingers(Rig& rig, const Skeleton& bandai, RigNames names) {
  for (int side : {1, -1}) {
    const int hand = rig.find_source(side > 0 ? "Hand_L" : "Hand_R", bandai);
    const double s = side, dt = rig.frame_time;
    const auto curl = [dt](double phase) {
      return [dt, phase](int f) {
        return glm::angleAxis(radians(30.0 + 25.0 * std::sin(2.0 * kPi * f * dt / 1.7 + phase)), dvec3(0, 0, 1));
      };
    };
    for (const auto& [finger, first] : {std::pair<const char*, dvec3>{"Index", {s * 9.0, 0.3, 2.0}},
                                        std::pair<const char*, dvec3>{"Middle", {s * 9.3, 0.3, 0.0}}}) {
      int j = hand;
      const dvec3 offsets[] = {first, {s * 4.0, 0.0, 0.0}, {s * 2.7, 0.0, 0.0}};
      for (int k = 0; k < 3; ++k)
        j = add_child(rig, j, added_name(names, std::string("Hand") + finger + std::to_string(k + 1), side), offsets[k],
                      curl(0.6 * k + (finger[0] == 'I' ? 0.0 : 1.1)), k == 2 ? dvec3(s * 2.1, 0.0, 0.0) : dvec3(0.0));
    }
    const auto held = [](int) { return glm::angleAxis(radians(20.0), dvec3(0, 1, 0)); };
    const int thumb = add_child(rig, hand, added_name(names, "HandThumb1", side), {s * 2.5, -1.0, 3.0}, held, dvec3(0.0));
    add_child(rig, thumb, added_name(names, "HandThumb2", side), {s * 3.5, 0.0, 0.0}, held, {s * 2.8, 0.0, 0.0});
  }
}

// A sword in the right hand, held out forward and down: a grip 4 cm past the hand and a blade
// of 80 cm, both moving with the hand.
void add_prop(Rig& rig, const Skeleton& bandai, RigNames names) {
  const int hand = rig.find_source("Hand_R", bandai);
  const RigJoint& h = rig.joints[hand];
  const dvec3 along = glm::normalize(h.position[0] - rig.joints[h.parent].position[0]);
  const dvec3 lateral = glm::normalize(rig.joints[rig.find_source("Shoulder_L", bandai)].position[0] -
                                       rig.joints[rig.find_source("Shoulder_R", bandai)].position[0]);
  const dvec3 forward = glm::normalize(glm::cross(lateral, dvec3(0, 1, 0)));
  const int grip = add_still(rig, hand, added_name(names, "HandProp", -1), 4.0 * along, dvec3(0.0));
  const int blade = add_still(rig, grip, added_name(names, "Sword", 0), 10.0 * forward, dvec3(0.0));
  add_still(rig, blade, added_name(names, "SwordTip", 0), 70.0 * forward - 30.0 * dvec3(0, 1, 0), 5.0 * forward);
}

void add_forearm_twist(Rig& rig, const Skeleton& bandai, RigNames names) {
  for (int side : {1, -1})
    split_bone(rig, rig.find_source(side > 0 ? "Hand_L" : "Hand_R", bandai), added_name(names, "ForeArmTwist", side), 0.5, 0.5);
}

// A game rig's helpers. Each upper arm is two joints at one place: the first named as the upper
// arm, turned halfway from the scapula, and under it a twist joint that carries the bone. Each
// foot hangs from a twist joint at the ankle, turned halfway from the shin. And a scapula bone
// bends, still, between each clavicle and upper arm, 3 cm off the clavicle's line.
void add_game_helpers(Rig& rig, const Skeleton& bandai, RigNames names) {
  const auto halfway = [&](int child, const std::string& name) {  // at the child's place, above it
    RigJoint r;
    r.name = name;
    r.parent = rig.joints[child].parent;
    r.side = rig.joints[child].side;
    r.region = rig.joints[child].region;
    r.order = rig.joints[child].order - 0.5;
    for (int f = 0; f < rig.frames(); ++f) {
      r.rotation.push_back(slerp_shorter_arc(rig.joints[r.parent].rotation[f], rig.joints[child].rotation[f], 0.5));
      r.position.push_back(rig.joints[child].position[f]);
    }
    rig.joints.push_back(std::move(r));
    rig.joints[child].parent = static_cast<int>(rig.joints.size()) - 1;
  };
  for (int side : {1, -1}) {
    const int upper = rig.find_source(side > 0 ? "UpperArm_L" : "UpperArm_R", bandai);
    const int clavicle = rig.joints[upper].parent;
    const dquat axes = rig.joints[clavicle].rotation[0];
    const dvec3 bone = glm::conjugate(axes) * (rig.joints[upper].position[0] - rig.joints[clavicle].position[0]);
    const dvec3 off = glm::normalize(glm::cross(bone, glm::conjugate(axes) * dvec3(0, 1, 0)));
    const int scapula = add_child(rig, clavicle, added_name(names, "Scapula", side), 0.7 * bone + 3.0 * off,
                                  [](int) { return dquat(1, 0, 0, 0); }, dvec3(0.0));
    rig.joints[upper].parent = scapula;
    halfway(upper, rig.joints[upper].name);
    rig.joints[upper].name = added_name(names, "ArmTwist", side);
    halfway(rig.find_source(side > 0 ? "Foot_L" : "Foot_R", bandai), added_name(names, "FootTwist", side));
  }
}

// A heel under each foot: a still leaf beside the toe, at the back of the sole, the lowest joint
// of the foot. Placed where the foot stands flat (its lowest frame): 6 cm behind the ankle and
// 3 cm below the toe joint.
void add_heels(Rig& rig, const Skeleton& bandai, RigNames names) {
  for (int side : {1, -1}) {
    const int foot = rig.find_source(side > 0 ? "Foot_L" : "Foot_R", bandai), toe = rig.find_source(side > 0 ? "Toes_L" : "Toes_R", bandai);
    const RigJoint& f = rig.joints[foot];
    int flat = 0;
    for (int k = 1; k < rig.frames(); ++k)
      if (f.position[k].y < f.position[flat].y) flat = k;
    const dvec3 ankle = f.position[flat], ball = rig.joints[toe].position[flat];
    dvec3 forward = ball - ankle;
    forward.y = 0.0;
    const dvec3 heel = dvec3(ankle.x, ball.y - 3.0, ankle.z) - 6.0 * glm::normalize(forward);
    const dvec3 local = glm::conjugate(f.rotation[flat]) * (heel - ankle);
    add_still(rig, foot, added_name(names, "Heel", side), f.rotation[0] * local, dvec3(0.0));
  }
}

// `count` joints splitting the bone from Spine to Chest in equal parts, from Spine up.
void add_spine_joints(Rig& rig, const Skeleton& bandai, RigNames names, int count) {
  const int chest = rig.find_source("Chest", bandai);
  for (int k = 1; k <= count; ++k)
    split_bone(rig, chest, added_name(names, count == 1 ? "SpineMid" : "SpineMid" + std::to_string(k), 0),
               1.0 / (count + 2 - k), 0.5);
}

void rename(Rig& rig, const Skeleton& bandai, RigNames names) {
  const std::vector<std::string> table = convention_names(names);
  for (RigJoint& j : rig.joints) {
    if (j.source < 0) continue;
    const std::string& bandai_name = bandai.joints[j.source].name;
    for (std::size_t k = 0; k < table.size(); ++k)
      if (bandai_name == kBandaiJoints[k]) j.name = table[k];
  }
  // A dropped joint's children hang from its parent (their globals do not change); a dropped
  // leaf leaves its parent an End Site where it was (Neuron's feet end where the toes were).
  for (std::size_t d = 0; d < rig.joints.size(); ++d) {
    if (!rig.joints[d].name.empty()) continue;
    const int parent = rig.joints[d].parent;
    if (rig.children(static_cast<int>(d)).empty() && parent >= 0 && rig.children(parent).size() == 1)
      rig.joints[parent].end_site = glm::conjugate(rig.joints[parent].rotation[0]) *
                                    (rig.joints[d].position[0] - rig.joints[parent].position[0]);
    for (RigJoint& j : rig.joints) {
      if (j.parent == static_cast<int>(d)) j.parent = rig.joints[d].parent;
      if (j.parent > static_cast<int>(d)) --j.parent;
    }
    rig.joints.erase(rig.joints.begin() + static_cast<std::ptrdiff_t>(d));
    --d;
  }
}

// --- Zero pose, world and units ----------------------------------------------------------------

dvec3 zero_pose_direction(ZeroPose pose, Region region) {
  if (pose == ZeroPose::AlongX) return {1, 0, 0};
  switch (region) {
    case Region::Up: return {0, 1, 0};
    case Region::Left: return pose == ZeroPose::ArmsUp ? dvec3(0, 1, 0) : dvec3(1, 0, 0);
    case Region::Right: return pose == ZeroPose::ArmsUp ? dvec3(0, 1, 0) : dvec3(-1, 0, 0);
    case Region::Down: return {0, -1, 0};
    case Region::Forward: return {0, 0, 1};
  }
  return {0, 1, 0};
}

// C_j: the joint's bone to its first child lies along the pose's direction when every
// rotation is zero, and the axes are turned about it by an angle of their own, so no two
// joints' axes agree with the Bandai Namco clip's; a joint without a bone turns freely.
dquat zero_pose_turn(const Rig& rig, int j, ZeroPose pose) {
  const double spin = radians(std::fmod(37.0 * (j + 1), 360.0));
  const dvec3 target = zero_pose_direction(pose, rig.joints[j].region);
  for (int c : rig.children(j)) {
    const dvec3 bone = glm::conjugate(rig.joints[j].rotation[0]) * (rig.joints[c].position[0] - rig.joints[j].position[0]);
    if (glm::length(bone) > 1e-6) return arc(target, bone) * glm::angleAxis(spin, target);
  }
  return glm::angleAxis(spin, glm::normalize(dvec3(1, 2, 3)));
}

void set_zero_pose(Rig& rig, ZeroPose pose) {
  if (pose == ZeroPose::Bandai) return;
  std::vector<dquat> turn;
  for (std::size_t j = 0; j < rig.joints.size(); ++j) turn.push_back(zero_pose_turn(rig, static_cast<int>(j), pose));
  for (std::size_t j = 0; j < rig.joints.size(); ++j) {
    for (dquat& q : rig.joints[j].rotation) q = glm::normalize(q * turn[j]);
    rig.joints[j].end_site = glm::conjugate(turn[j]) * rig.joints[j].end_site;
  }
}

// The turn of the Bandai Namco world (+Y up) onto the rig's.
dquat world_turn(const RigSpec& spec) { return spec.z_up ? glm::angleAxis(radians(90.0), dvec3(1, 0, 0)) : dquat(1, 0, 0, 0); }

void turn_world(Rig& rig, const dquat& w) {
  for (RigJoint& j : rig.joints) {
    for (dquat& q : j.rotation) q = glm::normalize(w * q);
    for (dvec3& p : j.position) p = w * p;
  }
}

void scale_units(Rig& rig, double unit) {
  for (RigJoint& j : rig.joints) {
    for (dvec3& p : j.position) p *= unit;
    j.end_site *= unit;
  }
}

// --- The file ----------------------------------------------------------------------------------

// The joints in the order a BVH file lists them: each after its parent, its subtree whole.
void depth_first(Rig& rig) {
  std::vector<int> order;
  std::function<void(int)> visit = [&](int j) {
    order.push_back(j);
    for (int c : rig.children(j)) visit(c);
  };
  for (int root : rig.children(-1)) visit(root);
  if (order.size() != rig.joints.size()) throw std::logic_error("synthetic rig: the joints do not form one tree");
  std::vector<int> index(rig.joints.size());
  for (std::size_t k = 0; k < order.size(); ++k) index[static_cast<std::size_t>(order[k])] = static_cast<int>(k);
  std::vector<RigJoint> sorted;
  for (int j : order) {
    sorted.push_back(rig.joints[static_cast<std::size_t>(j)]);
    if (sorted.back().parent >= 0) sorted.back().parent = index[static_cast<std::size_t>(sorted.back().parent)];
  }
  rig.joints = std::move(sorted);
}

void number_names(Rig& rig) {
  for (std::size_t j = 0; j < rig.joints.size(); ++j) rig.joints[j].name = "j" + std::to_string(j);
}

EulerOrder rotation_order(RigOrders orders, int joint) {
  static const EulerOrder all[] = {{Axis::Z, Axis::Y, Axis::X}, {Axis::X, Axis::Y, Axis::Z}, {Axis::Y, Axis::X, Axis::Z},
                                   {Axis::Z, Axis::X, Axis::Y}, {Axis::Y, Axis::Z, Axis::X}, {Axis::X, Axis::Z, Axis::Y}};
  switch (orders) {
    case RigOrders::Bandai: return {Axis::Z, Axis::X, Axis::Y};
    case RigOrders::Zyx: return all[0];
    case RigOrders::Xyz: return all[1];
    case RigOrders::Yxz: return all[2];
    case RigOrders::Mixed: return all[joint % 6];
  }
  return all[0];
}

// The skeleton and local poses of the rig's global motion. Position channels go on the root,
// on every joint that moves against its parent (the hips under a still root), and on every
// joint when the spec asks for six channels.
Clip clip_of(const Rig& rig, const RigSpec& spec) {
  Clip clip;
  clip.frame_time = rig.frame_time;
  const int J = static_cast<int>(rig.joints.size()), F = rig.frames();
  clip.local = Poses(F, J);
  std::set<std::string> names;
  for (int j = 0; j < J; ++j) {
    const RigJoint& r = rig.joints[j];
    if (!names.insert(r.name).second) throw std::logic_error("synthetic rig: two joints are called " + r.name);
    for (int f = 0; f < F; ++f) {
      const dquat pg = r.parent < 0 ? dquat(1, 0, 0, 0) : rig.joints[r.parent].rotation[f];
      const dvec3 pp = r.parent < 0 ? dvec3(0.0) : rig.joints[r.parent].position[f];
      clip.local.rotation(f, j) = glm::normalize(glm::conjugate(pg) * r.rotation[f]);
      clip.local.position(f, j) = glm::conjugate(pg) * (r.position[f] - pp);
    }
    Joint joint;
    joint.name = r.name;
    joint.parent = r.parent;
    joint.offset = clip.local.position(0, j);
    bool moves = false;
    for (int f = 0; f < F; ++f)
      moves = moves || glm::length(clip.local.position(f, j) - joint.offset) > 1e-6 * (1.0 + glm::length(joint.offset));
    if (moves || r.parent < 0 || spec.six_channels)
      for (Axis a : {Axis::X, Axis::Y, Axis::Z}) joint.channels.push_back({Channel::Kind::Position, a});
    else
      for (int f = 0; f < F; ++f) clip.local.position(f, j) = joint.offset;
    for (Axis a : rotation_order(spec.orders, j)) joint.channels.push_back({Channel::Kind::Rotation, a});
    clip.skeleton.joints.push_back(joint);
  }
  for (int j = 0; j < J; ++j) {
    bool leaf = true;
    for (const Joint& other : clip.skeleton.joints) leaf = leaf && other.parent != j;
    clip.skeleton.joints[j].has_end_site = leaf;
    clip.skeleton.joints[j].end_site = leaf ? rig.joints[j].end_site : dvec3(0.0);
  }
  return clip;
}

}  // namespace

std::vector<RigSpec> synthetic_rig_kinds() {
  std::vector<RigSpec> kinds;
  const auto add = [&](const std::string& kind, const std::function<void(RigSpec&)>& change) {
    RigSpec spec;
    spec.kind = kind;
    change(spec);
    kinds.push_back(spec);
  };
  add("bandai", [](RigSpec& s) { s.orders = RigOrders::Bandai, s.six_channels = true; });
  add("mixamo", [](RigSpec& s) { s.names = RigNames::Mixamo; });
  add("cmu", [](RigSpec& s) { s.names = RigNames::Cmu; });
  add("cmu-asf", [](RigSpec& s) { s.names = RigNames::CmuAsf, s.zero_pose = ZeroPose::TPose, s.orders = RigOrders::Xyz; });
  add("unreal", [](RigSpec& s) { s.names = RigNames::Unreal, s.orders = RigOrders::Xyz; });
  add("daz", [](RigSpec& s) { s.names = RigNames::Daz, s.zero_pose = ZeroPose::TPose, s.fingers = true; });
  add("character-creator", [](RigSpec& s) { s.names = RigNames::CharacterCreator, s.zero_pose = ZeroPose::TPose; });
  add("rigify", [](RigSpec& s) { s.names = RigNames::Rigify, s.zero_pose = ZeroPose::AlongX, s.unit = 0.01; });
  add("xsens", [](RigSpec& s) { s.names = RigNames::Xsens, s.zero_pose = ZeroPose::TPose, s.long_end_sites = true; });
  add("neuron", [](RigSpec& s) {
    s.names = RigNames::Neuron, s.zero_pose = ZeroPose::TPose, s.orders = RigOrders::Yxz, s.six_channels = true;
    s.fingers = true;
  });
  add("optitrack", [](RigSpec& s) { s.names = RigNames::OptiTrack, s.zero_pose = ZeroPose::TPose, s.unit = 0.01; });
  add("smpl", [](RigSpec& s) { s.names = RigNames::Smpl, s.zero_pose = ZeroPose::TPose, s.orders = RigOrders::Xyz, s.unit = 0.01; });
  add("biped", [](RigSpec& s) { s.names = RigNames::Biped, s.zero_pose = ZeroPose::TPose, s.fingers = true; });
  add("misleading", [](RigSpec& s) { s.names = RigNames::Misleading; });
  add("numbered", [](RigSpec& s) { s.names = RigNames::Numbered; });
  add("t-pose", [](RigSpec& s) { s.zero_pose = ZeroPose::TPose; });
  add("along-x", [](RigSpec& s) { s.zero_pose = ZeroPose::AlongX; });
  add("arms-up", [](RigSpec& s) { s.zero_pose = ZeroPose::ArmsUp; });
  add("xyz", [](RigSpec& s) { s.orders = RigOrders::Xyz; });
  add("yxz-six-channels", [](RigSpec& s) { s.orders = RigOrders::Yxz, s.six_channels = true; });
  add("mixed-orders", [](RigSpec& s) { s.orders = RigOrders::Mixed; });
  add("metres", [](RigSpec& s) { s.unit = 0.01; });
  add("inches", [](RigSpec& s) { s.unit = 1.0 / 2.54; });
  for (double fps : {24.0, 60.0, 120.0, 240.0})
    add(std::to_string(static_cast<int>(fps)) + "fps", [fps](RigSpec& s) { s.fps = fps; });
  add("fingers", [](RigSpec& s) { s.fingers = true; });
  add("twist", [](RigSpec& s) { s.twist = true; });
  add("prop", [](RigSpec& s) { s.names = RigNames::Xsens, s.prop = s.fingers = true; });
  add("heels", [](RigSpec& s) { s.names = RigNames::Cmu, s.heels = true; });
  add("second-spine", [](RigSpec& s) { s.extra_spine = 1; });
  add("z-up", [](RigSpec& s) { s.z_up = true; });
  add("long-end-sites", [](RigSpec& s) { s.long_end_sites = true; });
  add("root-motion", [](RigSpec& s) { s.names = RigNames::Unreal, s.root_motion = true; });
  add("game-helpers", [](RigSpec& s) { s.names = RigNames::Mixamo, s.game_helpers = true; });
  add("hips-on-root", [](RigSpec& s) { s.names = RigNames::Mixamo, s.root_motion = s.hips_on_root = true; });
  add("everything-daz", [](RigSpec& s) {
    s.names = RigNames::Daz, s.zero_pose = ZeroPose::ArmsUp, s.orders = RigOrders::Mixed, s.unit = 1.0 / 2.54;
    s.fps = 120.0, s.fingers = s.z_up = true;
  });
  add("everything-neuron", [](RigSpec& s) {
    s.names = RigNames::Neuron, s.zero_pose = ZeroPose::AlongX, s.orders = RigOrders::Yxz, s.six_channels = true;
    s.unit = 0.01, s.fps = 60.0, s.fingers = s.root_motion = true;
  });
  add("everything", [](RigSpec& s) {
    s.names = RigNames::Mixamo, s.zero_pose = ZeroPose::TPose, s.orders = RigOrders::Mixed, s.six_channels = true;
    s.unit = 0.01, s.fps = 60.0, s.fingers = s.twist = s.z_up = true, s.extra_spine = 1;
  });
  return kinds;
}

Clip rotations_only(const Clip& clip) {
  Clip out = clip;
  for (int j = 0; j < out.skeleton.size(); ++j) {
    std::vector<Channel>& channels = out.skeleton.joints[j].channels;
    channels.erase(std::remove_if(channels.begin(), channels.end(), [](const Channel& c) { return c.kind == Channel::Kind::Position; }),
                   channels.end());
    for (int f = 0; f < out.frames(); ++f) out.local.position(f, j) = out.skeleton.joints[j].offset;
  }
  return parse_bvh(write_bvh(out), "rotations-only.bvh");
}

SyntheticRig make_synthetic_rig(const Clip& bandai, const RigSpec& spec) {
  Rig rig = rig_of(resample(bandai, spec.fps));
  if (spec.long_end_sites) extend_hands(rig, bandai.skeleton);
  add_convention_joints(rig, bandai.skeleton, spec.names);
  if (spec.root_motion) carry_root_motion(rig, bandai.skeleton, spec.hips_on_root);
  if (spec.extra_spine > 0) add_spine_joints(rig, bandai.skeleton, spec.names, spec.extra_spine);
  if (spec.twist) add_forearm_twist(rig, bandai.skeleton, spec.names);
  if (spec.fingers) add_fingers(rig, bandai.skeleton, spec.names);
  if (spec.prop) add_prop(rig, bandai.skeleton, spec.names);
  if (spec.heels) add_heels(rig, bandai.skeleton, spec.names);
  rename(rig, bandai.skeleton, spec.names);
  if (spec.game_helpers) add_game_helpers(rig, bandai.skeleton, spec.names);
  set_zero_pose(rig, spec.zero_pose);
  turn_world(rig, world_turn(spec));
  scale_units(rig, spec.unit);
  depth_first(rig);
  if (spec.names == RigNames::Numbered) number_names(rig);

  SyntheticRig out;
  out.spec = spec;
  out.bvh = write_bvh(clip_of(rig, spec));
  out.clip = parse_bvh(out.bvh, spec.kind + ".bvh");
  for (const RigJoint& j : rig.joints) out.source.push_back(j.source);
  return out;
}

int SyntheticRig::joint_for(int bandai_joint) const {
  for (std::size_t j = 0; j < source.size(); ++j)
    if (source[j] == bandai_joint && bandai_joint >= 0) return static_cast<int>(j);
  return -1;
}

int SyntheticRig::frame_at(int bandai_frame) const {
  const double f = bandai_frame * spec.fps / 30.0;
  const double rounded = std::round(f);
  if (std::abs(f - rounded) > 1e-9 || rounded >= clip.frames()) return -1;
  return static_cast<int>(rounded);
}

dvec3 SyntheticRig::to_bandai_world(const dvec3& p) const { return glm::conjugate(world_turn(spec)) * p / spec.unit; }

std::map<std::string, std::string> parts_by_name(const BodyMapping& mapping, const Skeleton& skeleton) {
  std::map<std::string, std::string> out;
  for (const BodyMapping::Part& part : mapping.parts) out[part.name] = skeleton.joints[part.joint].name;
  return out;
}

std::map<std::string, std::string> expected_parts(const SyntheticRig& rig, const BodyMapping& bandai_mapping) {
  const Skeleton& s = rig.clip.skeleton;
  std::map<std::string, std::string> out;
  for (const BodyMapping::Part& part : bandai_mapping.parts) {
    if (part.name.rfind("spine ", 0) == 0) continue;
    const int j = rig.joint_for(part.joint);
    const bool optional = part.name.find("toe") != std::string::npos || part.name.find("clavicle") != std::string::npos;
    if (j < 0 && optional) continue;  // a convention without it (Neuron's toes)
    if (j < 0) throw std::logic_error("synthetic rig: no joint stands for the part " + part.name);
    out[part.name] = s.joints[j].name;
  }
  const int hips = rig.joint_for(bandai_mapping.hips), chest = rig.joint_for(bandai_mapping.chest());
  std::vector<int> spine;
  for (int j = chest; j >= 0 && j != hips; j = s.joints[j].parent) spine.push_back(j);
  std::reverse(spine.begin(), spine.end());
  for (std::size_t i = 0; i < spine.size(); ++i) out["spine " + std::to_string(i + 1)] = s.joints[spine[i]].name;
  return out;
}

std::string expected_mapping_json(const SyntheticRig& rig, const BodyMapping& bandai_mapping) {
  const std::map<std::string, std::string> parts = expected_parts(rig, bandai_mapping);
  nlohmann::json j;
  j["hips"] = parts.at("hips");
  j["spine"] = nlohmann::json::array();
  for (int i = 1; parts.count("spine " + std::to_string(i)); ++i) j["spine"].push_back(parts.at("spine " + std::to_string(i)));
  j["neck"] = parts.at("neck");
  j["head"] = parts.at("head");
  for (const char* side : {"left", "right"}) {
    const std::string sd = std::string(side) + " ";
    nlohmann::json limb;
    for (const auto& [field, part] : {std::pair<const char*, const char*>{"clavicle", "clavicle"}, {"upper_arm", "upper arm"},
                                      {"forearm", "forearm"}, {"hand", "hand"}, {"thigh", "thigh"}, {"shin", "shin"},
                                      {"foot", "foot"}, {"toe", "toe"}})
      if (parts.count(sd + part)) limb[field] = parts.at(sd + part);
    j[side] = limb;
  }
  j["up"] = rig.spec.z_up ? "z" : "y";
  return j.dump();
}

std::vector<std::string> motion_lines(const std::string& bvh) {
  std::vector<std::string> lines;
  std::size_t pos = bvh.find("Frame Time:");
  if (pos == std::string::npos) return lines;
  pos = bvh.find('\n', pos);
  while (pos != std::string::npos && pos + 1 < bvh.size()) {
    const std::size_t end = bvh.find('\n', pos + 1);
    lines.push_back(bvh.substr(pos + 1, end == std::string::npos ? std::string::npos : end - pos));
    pos = end;
  }
  return lines;
}

}  // namespace silk::test
