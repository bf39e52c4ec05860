// Skeleton mapping: which joints of any humanoid skeleton are the body parts the model knows
// (hips, spine, neck, head, and per side clavicle, arm, leg and toe), found from the hierarchy,
// the bone lengths and the clip's motion, never from names alone (docs/retargeting.md).
#pragma once
#include <string>
#include <string_view>
#include <vector>

#include "silk/clip.hpp"

namespace silk {

/// Per side of the body: joint indices, -1 where absent (only clavicle and toe may be).
struct LimbJoints {
  int clavicle = -1, upper_arm = -1, forearm = -1, hand = -1;
  int thigh = -1, shin = -1, foot = -1, toe = -1;
};

struct BodyMapping {
  int hips = -1;
  std::vector<int> spine;  // from the hips' side up; spine.back() is the chest
  int neck = -1, head = -1;
  LimbJoints left, right;
  dvec3 up{0.0, 1.0, 0.0};     // the world's up axis in the clip
  dvec3 forward{0.0};          // the hips' local axis that points where the character faces
  struct Part {
    std::string name;    // "hips", "spine 1", "left thigh", ...
    int joint = -1;
    std::string reason;  // one line: how it was found
  };
  std::vector<Part> parts;  // every mapped part, for silk info and the npm package

  int chest() const { return spine.empty() ? -1 : spine.back(); }
  const LimbJoints& side(int s) const { return s == 0 ? left : right; }
};

/// The mapping of the clip's skeleton, found from its hierarchy, bone lengths and motion (a
/// clip of one frame is read as that pose). Throws silk::Error with one sentence naming what
/// is missing ("no left leg: ...") when the skeleton is not a humanoid.
BodyMapping map_skeleton(const Clip& clip);

/// The same from global poses of the skeleton (a model's mean pose, or samples of a clip).
BodyMapping map_skeleton(const Skeleton& skeleton, const Poses& global);

/// A mapping given as JSON text:
///   {"hips": "Hips", "spine": ["Spine", "Chest"], "neck": "Neck", "head": "Head",
///    "left":  {"clavicle": "...", "upper_arm": "...", "forearm": "...", "hand": "...",
///              "thigh": "...", "shin": "...", "foot": "...", "toe": "..."},
///    "right": {...}, "up": "y"}
/// clavicle, toe and up ("x", "y", "z", "-x", ...) are optional; the rest of the mapping
/// (forward) is measured from the clip. Throws silk::Error naming `source`, the field and
/// what was expected: an unknown joint, a chain that is not a parent chain.
BodyMapping mapping_from_json(std::string_view text, const std::string& source, const Clip& clip);

/// The mapping as that JSON text (one line per part is the caller's to print from `parts`).
std::string mapping_to_json(const BodyMapping& mapping, const Skeleton& skeleton);

/// +1 for a name marked left ("LeftUpLeg", "thigh_l", "lShin", "L_Hand"), −1 for right, 0
/// for neither (words are cut at separators and case changes; namespaces are ignored).
int name_side(const std::string& name);

}  // namespace silk
