// Skeleton profiles: which joint is the hip and which of its local axes points forward.
//
// The built-in profiles are data (core/profiles/*.json, compiled in) and are matched by
// joint names. A skeleton that matches none gets a profile from the across-hips heuristic,
// with known = false: no model was trained on it, and SILK reaches it through the mapping and
// the retargeting (mapping.hpp, retarget.hpp).
#pragma once
#include <string>
#include <vector>

#include "silk/clip.hpp"

namespace silk {

struct SkeletonProfile {
  std::string name;      // "lafan1", "bandai-namco", ... or "heuristic"
  bool known = false;    // true for a built-in profile
  int hip = -1;          // joint index of the hip (the trajectory joint's source)
  dvec3 forward{0.0};    // the hip's local axis that points where the character faces
  std::string message;   // for a heuristic profile: why no model fits and how it was guessed
};

/// The built-in profile whose joint names equal the skeleton's (same order), else the
/// heuristic one: the hip is the highest joint (preferring one with position channels) that
/// has a left and a right leg below it (names marked Left/L/l and Right/R/r), and forward =
/// (left hip − right hip) × up in the rest pose, up pointing along the hip's spine (+Y when it
/// has none). Throws silk::Error when even that cannot be found.
SkeletonProfile match_profile(const Skeleton& skeleton);

/// The built-in profile called `name`, resolved against `skeleton` (names must match).
SkeletonProfile builtin_profile(const std::string& name, const Skeleton& skeleton);

/// Names of every built-in profile.
std::vector<std::string> builtin_profile_names();

/// The height the built-in profile's ankles stand at ("ankle_height", measured once on the
/// takes of its skeleton), 0 for a profile without it: the retargeting sets a clip's feet on
/// a model's ground with it. A clip's own standing heights are estimated from the clip
/// (ik.hpp standing_height).
double builtin_ankle_height(const std::string& name);

}  // namespace silk
