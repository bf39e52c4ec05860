// Skeleton mapping (mapping.hpp; docs/retargeting.md): structure from the hierarchy and the
// motion, bones from their lengths, sides from names or the motion.
#include "silk/mapping.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <functional>
#include <limits>
#include <map>

#include <nlohmann/json.hpp>

#include "silk/error.hpp"
#include "silk/kinematics.hpp"

namespace silk {
namespace {

// --- Names ---------------------------------------------------------------------------------

// A name cut into lowercase words at separators and case changes, its namespace dropped
// ("mixamorig:LeftUpLeg" -> left up leg, "UpperLeg_L" -> upper leg l, "LHipJoint" -> l hip joint).
std::vector<std::string> name_words(const std::string& full_name) {
  const std::size_t colon = full_name.find_last_of(":|");
  const std::string name = colon == std::string::npos ? full_name : full_name.substr(colon + 1);
  std::vector<std::string> words(1);
  for (std::size_t i = 0; i < name.size(); ++i) {
    const unsigned char c = static_cast<unsigned char>(name[i]);
    if (!std::isalnum(c)) {
      if (!words.back().empty()) words.emplace_back();
      continue;
    }
    const bool upper = std::isupper(c);
    const bool after_lower = i > 0 && std::islower(static_cast<unsigned char>(name[i - 1]));
    const bool before_lower = i + 1 < name.size() && std::islower(static_cast<unsigned char>(name[i + 1])) && i > 0 &&
                              std::isupper(static_cast<unsigned char>(name[i - 1]));
    const bool digit_edge = i > 0 && (std::isdigit(c) != 0) != (std::isdigit(static_cast<unsigned char>(name[i - 1])) != 0);
    if ((upper && (after_lower || before_lower)) || digit_edge) {
      if (!words.back().empty()) words.emplace_back();
    }
    words.back() += static_cast<char>(std::tolower(c));
  }
  if (words.back().empty()) words.pop_back();
  return words;
}

// The name without side marks, prefixes and digits: "mixamorig7:LeftUpLeg" -> "upleg",
// "thigh_l" -> "thigh", "CC_Base_L_Thigh" -> "thigh", "DEF-thigh.L" -> "thigh".
std::string neutral_name(const std::string& name) {
  static const std::vector<std::string> prefixes = {"cc", "base", "def", "bip", "mixamorig", "b", "j", "jnt", "bn"};
  std::string out;
  bool leading = true;
  for (const std::string& w : name_words(name)) {
    if (w == "left" || w == "right" || w == "l" || w == "r") continue;
    if (std::all_of(w.begin(), w.end(), [](unsigned char c) { return std::isdigit(c); })) continue;
    if (leading && std::find(prefixes.begin(), prefixes.end(), w) != prefixes.end()) continue;
    leading = false;
    out += w;
  }
  // Daz and others glue the side to the word: "lThigh" -> "lthigh", "rShin" -> "rshin".
  return out;
}

// Usual names of each part, side marks removed, across the conventions of Bandai Namco, LaFAN1,
// CMU (its BVH conversions and its ASF skeletons' bone names), Mixamo, Xsens MVN, Perception
// Neuron, OptiTrack Motive, the Unreal mannequin, Daz, Rigify, Character Creator and SMPL
// (whose toe is "Foot": its reason names the foot). Names
// confirm and explain: a part's reason says whether its name follows one of them or names
// another part.
const std::map<std::string, std::vector<std::string>>& usual_names() {
  static const std::map<std::string, std::vector<std::string>> names = {
      {"hips", {"hips", "hip", "pelvis"}},
      {"spine", {"spine", "chest", "upperchest", "abdomen", "abdomenlower", "abdomenupper", "chestlower",
                 "chestupper", "lowerback", "upperback", "thorax", "torso", "waist", "stomach", "ab"}},
      {"neck", {"neck", "lowerneck", "upperneck", "neckup", "necklower", "neckupper"}},
      {"head", {"head"}},
      {"clavicle", {"shoulder", "clavicle", "collar", "collarbone"}},
      {"upper arm", {"arm", "upperarm", "uparm", "uarm", "humerus", "shldr", "shldrbend", "shoulder"}},
      {"forearm", {"forearm", "lowerarm", "elbow", "forearmbend", "lowarm", "farm", "radius"}},
      {"hand", {"hand", "wrist"}},
      {"thigh", {"upleg", "upperleg", "thigh", "thighbend", "femur", "hip", "leg"}},
      {"shin", {"leg", "lowerleg", "shin", "calf", "knee", "lowleg", "tibia"}},
      {"foot", {"foot", "ankle"}},
      {"toe", {"toe", "toes", "toebase", "ball", "metatarsals"}},
  };
  return names;
}

bool is_usual_name(const std::string& part, const std::string& joint_name) {
  std::string n = neutral_name(joint_name);
  const auto& list = usual_names().at(part);
  if (std::find(list.begin(), list.end(), n) != list.end()) return true;
  // Daz's glued side: "lthigh" is "thigh".
  if (n.size() > 1 && (n[0] == 'l' || n[0] == 'r')) return std::find(list.begin(), list.end(), n.substr(1)) != list.end();
  return false;
}

// What a part's name says: agreement with the usual names, or the part it usually names.
std::string name_note(const std::string& part, const std::string& joint_name) {
  if (is_usual_name(part, joint_name)) return "its name is a usual one for it";
  for (const auto& [other, list] : usual_names()) {
    (void)list;
    if (other != part && is_usual_name(other, joint_name)) return "named like a " + other + ", which the structure overrules";
  }
  return "its name is not a known one";
}

bool is_end_marker(const std::string& name) {
  for (const std::string& w : name_words(name))
    if (w == "end" || w == "top" || w == "nub" || w == "tip" || w == "site") return true;
  return false;
}

// --- Structure -----------------------------------------------------------------------------

struct Tree {
  const Skeleton& s;
  std::vector<std::vector<int>> children;
  std::vector<int> depth;
  std::vector<double> length_from_root;  // sum of bone lengths from the root

  explicit Tree(const Skeleton& skeleton) : s(skeleton), children(skeleton.joints.size()), depth(skeleton.joints.size(), 0),
                                             length_from_root(skeleton.joints.size(), 0.0) {
    for (int j = 0; j < s.size(); ++j) {
      const int p = s.joints[j].parent;
      if (p >= 0) {
        children[p].push_back(j);
        depth[j] = depth[p] + 1;
        length_from_root[j] = length_from_root[p] + glm::length(s.joints[j].offset);
      }
    }
  }
  int lca(int a, int b) const {
    while (a != b) {
      if (depth[a] >= depth[b]) a = s.joints[a].parent;
      else b = s.joints[b].parent;
      if (a < 0 || b < 0) return -1;
    }
    return a;
  }
  // Joints from `from` (exclusive) down to `to` (inclusive); `from` must be an ancestor.
  std::vector<int> path(int from, int to) const {
    std::vector<int> out;
    for (int j = to; j >= 0 && j != from; j = s.joints[j].parent) out.push_back(j);
    std::reverse(out.begin(), out.end());
    return out;
  }
  bool leaf(int j) const { return children[j].empty(); }
  // The deepest joint that every chain end of j's subtree hangs from (j's only leaf, if one).
  int lca_of_leaves(int j) const {
    int out = -1;
    for (int d = 0; d < s.size(); ++d)
      if (leaf(d) && s.is_ancestor(j, d)) out = out < 0 ? d : lca(out, d);
    return out;
  }
};

// Global positions averaged over the samples, and the tips of leaves (their End Site).
struct MeanPose {
  std::vector<dvec3> joint, tip;  // relative to each frame's centroid of the chain ends
  dvec3 centre{0.0};              // that centroid, averaged: where the body is in the world
};

// Relative to each frame's centroid of the chain ends, so that a clip that travels (or a
// static node left at the origin) does not stretch the mean pose.
MeanPose mean_pose(const Skeleton& s, const Poses& g) {
  MeanPose m{std::vector<dvec3>(s.joints.size(), dvec3(0.0)), std::vector<dvec3>(s.joints.size(), dvec3(0.0))};
  std::vector<bool> leaf(s.joints.size(), true);
  for (const Joint& j : s.joints)
    if (j.parent >= 0) leaf[j.parent] = false;
  for (int f = 0; f < g.frames; ++f) {
    dvec3 centre(0.0);
    int n = 0;
    for (int j = 0; j < s.size(); ++j)
      if (leaf[j]) centre += g.position(f, j), ++n;
    centre /= double(std::max(1, n));
    m.centre += centre / double(std::max(1, g.frames));
    for (int j = 0; j < s.size(); ++j) {
      m.joint[j] += g.position(f, j) - centre;
      m.tip[j] += g.position(f, j) + g.rotation(f, j) * s.joints[j].end_site - centre;
    }
  }
  for (int j = 0; j < s.size(); ++j) {
    m.joint[j] /= double(std::max(1, g.frames));
    m.tip[j] /= double(std::max(1, g.frames));
  }
  for (int j = 0; j < s.size(); ++j)
    if (!leaf[j]) m.tip[j] = m.joint[j];
  return m;
}

// The size of the box around the mean pose's chain ends, along each axis.
dvec3 tip_extent(const MeanPose& m, const Skeleton& s) {
  std::vector<bool> leaf(s.joints.size(), true);
  for (const Joint& j : s.joints)
    if (j.parent >= 0) leaf[j.parent] = false;
  dvec3 lo(1e300), hi(-1e300);
  for (int j = 0; j < s.size(); ++j)
    if (leaf[j]) lo = glm::min(lo, m.tip[j]), hi = glm::max(hi, m.tip[j]);
  return hi - lo;
}

// The world's up axis: the coordinate axis along which the mean pose is tallest, pointing to
// the side the body stands on (a character is above its ground, so the chain ends' centroid
// lies on the positive side). +Y unless another axis is clearly taller: BVH files are Y-up
// almost always.
dvec3 find_up(const MeanPose& m, const Skeleton& s) {
  const dvec3 extent = tip_extent(m, s);
  int axis = 1;
  for (int a : {0, 2})
    if (extent[a] > 1.5 * extent[axis]) axis = a;
  dvec3 up(0.0);
  up[axis] = m.centre[axis] < -0.1 * extent[axis] ? -1.0 : 1.0;
  return up;
}

// The two long bones of a limb's chain (joints from the branch point down to a leaf): indices
// into the chain of the joint that starts each and of the joint where the lower one ends (the
// foot, the hand). Bone i runs from chain[i] to chain[i + 1] (the last to the leaf's End Site).
struct LongBones {
  int upper = -1, lower = -1, end = -1;
  double upper_length = 0.0, lower_length = 0.0;
  bool like_other = false;  // read as the bones nearest the other side's
  // A human upper arm and forearm, or thigh and shin, are within a factor of two of each other.
  bool plausible() const { return end >= 0 && lower_length <= 2.0 * upper_length && upper_length <= 2.0 * lower_length; }
};

// Joints whose bone never bends against the previous one (twist joints: in line in every
// sampled frame) join that bone when `merge_twists`, and zero-length bones (CMU's LHipJoint)
// are skipped. The lower bone is the last long one that ends at a joint (what follows, a foot
// or a hand and its toes or fingers, is short): then a long clavicle that starts at the
// sternum is no arm. With `like` (the other side's limb), the two consecutive bones nearest
// its lengths instead: a prop held in one hand (a sword's bones past the hand) is no forearm.
LongBones long_bones(const std::vector<int>& chain, const Skeleton& s, const Poses& g, bool merge_twists,
                     const LongBones* like = nullptr) {
  const int n = static_cast<int>(chain.size());
  std::vector<double> len(static_cast<std::size_t>(n), 0.0);
  for (int i = 0; i + 1 < n; ++i) len[i] = glm::length(s.joints[chain[i + 1]].offset);
  if (n > 0) len[n - 1] = glm::length(s.joints[chain[n - 1]].end_site);
  const auto in_line = [&](int i, int previous) {  // bone i continues bone `previous` in every frame
    if (!merge_twists || i + 1 >= n) return false;
    // A joint named a twist (Daz's lShldrTwist, lForearmTwist) joins the bone that ends at it
    // in a clip too short or too still to show that it only twists. One at its parent's place
    // (a game rig's upper arm, then its twist joint carrying the bone) ends no bone to join.
    const std::vector<std::string> words = name_words(s.joints[chain[i]].name);
    if (previous == i - 1 && std::find(words.begin(), words.end(), "twist") != words.end()) return true;
    if (g.frames < 10) return false;
    for (int f = 0; f < g.frames; ++f) {
      const dvec3 a = glm::normalize(g.position(f, chain[previous + 1]) - g.position(f, chain[previous]));
      const dvec3 b = glm::normalize(g.position(f, chain[i + 1]) - g.position(f, chain[i]));
      if (glm::dot(a, b) < std::cos(0.25 * 3.14159265358979 / 180.0)) return false;
    }
    return true;
  };
  struct Segment {
    int first, last;  // bone indices
    double length;
  };
  std::vector<Segment> seg;
  for (int i = 0; i < n; ++i) {
    if (len[i] <= 0.0) continue;
    if (!seg.empty() && in_line(i, seg.back().last)) {
      seg.back().last = i, seg.back().length += len[i];
      continue;
    }
    seg.push_back({i, i, len[i]});
  }
  double longest = 0.0;
  for (const Segment& sg : seg) longest = std::max(longest, sg.length);
  // The lower bone must end at a joint (the hand, the foot): the leaf's End Site is no
  // candidate, however long (the 15 cm hands of assimp's Boxing_Toes.bvh, whose arm chain
  // LeftCollar, LeftShoulder, LeftElbow, LeftWrist has four long bones).
  int best = -1;
  double nearest = std::numeric_limits<double>::infinity();
  for (std::size_t k = 1; k < seg.size(); ++k) {
    if (seg[k].last + 1 >= n) continue;
    if (like) {
      const double off = std::abs(std::log(seg[k - 1].length / like->upper_length)) +
                         std::abs(std::log(seg[k].length / like->lower_length));
      if (off < nearest) nearest = off, best = static_cast<int>(k) - 1;
    } else if (seg[k].length >= 0.5 * longest) {
      best = static_cast<int>(k) - 1;
    }
  }
  if (best < 0) return {};
  // A joint split in two at one place (a zero-length bone to its only child): the part is the
  // last of them that turns against the one before, as the bone after them turns with it. A
  // game rig's foot under a twist joint at the ankle is the foot; CMU's LeftWrist, not the
  // still lhand under it, is the hand. In a still clip, the first of them. A hand whose fingers
  // and thumb start at its own place (CMU's LeftFingerBase and LThumb) is not split.
  const auto moves = [&](int i) {
    const int a = chain[i - 1], b = chain[i];
    const dquat first = glm::conjugate(g.rotation(0, a)) * g.rotation(0, b);
    for (int f = 1; f < g.frames; ++f)
      if (std::abs(glm::dot(first, glm::conjugate(g.rotation(f, a)) * g.rotation(f, b))) < std::cos(0.5 * 0.01 * 3.14159265358979 / 180.0))
        return true;
    return false;
  };
  std::vector<int> children(static_cast<std::size_t>(s.size()), 0);
  for (const Joint& joint : s.joints)
    if (joint.parent >= 0) ++children[static_cast<std::size_t>(joint.parent)];
  const auto split = [&](int i) { return len[i] <= 0.0 && children[static_cast<std::size_t>(chain[i])] == 1; };
  const auto at_place = [&](int i) {
    int first = i, last = i;
    while (first > 0 && split(first - 1)) --first;
    while (last + 1 < n && split(last)) ++last;
    for (int k = last; k > first; --k)
      if (moves(k)) return k;
    return first;
  };
  return {at_place(seg[best].first), at_place(seg[best + 1].first), at_place(seg[best + 1].last + 1), seg[best].length,
          seg[best + 1].length};
}

// Twist joints merged where that leaves two long bones; a limb that never bends in the clip
// (a still T-pose) looks like one long twisted bone, so it is read again unmerged.
// So is a limb whose merged bones are no human's: an elbow held straight through a short clip
// joins the forearm to the upper arm, and the clavicle would be read as the upper arm.
LongBones limb_bones(const std::vector<int>& chain, const Skeleton& s, const Poses& g, const LongBones* like = nullptr) {
  const LongBones merged = long_bones(chain, s, g, true, like);
  if (merged.end >= 0 && merged.plausible()) return merged;
  const LongBones unmerged = long_bones(chain, s, g, false, like);
  return merged.end < 0 || unmerged.plausible() ? unmerged : merged;
}

// Both limbs of a pair: a limb whose two bones are no human's (a prop's bones past a hand)
// while the other's are is read again as the bones nearest the other's.
std::array<LongBones, 2> limb_pair(const std::array<std::vector<int>, 2>& chains, const Skeleton& s, const Poses& g) {
  std::array<LongBones, 2> out = {limb_bones(chains[0], s, g), limb_bones(chains[1], s, g)};
  for (int k = 0; k < 2; ++k)
    if (!out[k].plausible() && out[1 - k].plausible()) {
      out[k] = limb_bones(chains[k], s, g, &out[1 - k]);
      out[k].like_other = true;
    }
  return out;
}

std::string side_name(int s) { return s == 0 ? "left" : "right"; }

// The hips' forward axis in their own frame: (left thigh − right thigh) × up per frame, made
// horizontal, averaged. Throws, starting with `who`, when the thighs coincide in every frame.
dvec3 hips_forward(const BodyMapping& m, const Poses& g, const std::string& who) {
  dvec3 forward(0.0);
  for (int f = 0; f < g.frames; ++f) {
    dvec3 lat = g.position(f, m.left.thigh) - g.position(f, m.right.thigh);
    lat -= glm::dot(lat, m.up) * m.up;
    const double n = glm::length(lat);
    if (n > 0.0) forward += glm::conjugate(g.rotation(f, m.hips)) * glm::cross(lat / n, m.up);
  }
  if (!(glm::length(forward) > 0.0)) throw Error(who + ": the two thighs coincide in every frame");
  return glm::normalize(forward);
}

}  // namespace

int name_side(const std::string& name) {
  int side = 0;
  for (const std::string& w : name_words(name)) {
    if (w == "left" || w == "l") side = side == -1 ? 2 : 1;
    if (w == "right" || w == "r") side = side == 1 ? 2 : -1;
  }
  if (side == 0) {
    // Daz glues the side to the first word: "lThigh", "rShin" (a lowercase l/r, then a capital).
    const std::size_t colon = name.find_last_of(":|");
    const std::string n = colon == std::string::npos ? name : name.substr(colon + 1);
    if (n.size() > 2 && (n[0] == 'l' || n[0] == 'r') && std::isupper(static_cast<unsigned char>(n[1])) &&
        std::islower(static_cast<unsigned char>(n[2])))
      side = n[0] == 'l' ? 1 : -1;
    // CMU's ASF bones glue it to a lowercase name: "lfemur", "rhumerus" (a usual name after the l/r).
    const bool lowercase = std::none_of(n.begin(), n.end(), [](char c) { return std::isupper(static_cast<unsigned char>(c)); });
    if (side == 0 && lowercase && n.size() > 2 && (n[0] == 'l' || n[0] == 'r')) {
      const std::string rest = neutral_name(n.substr(1));
      for (const auto& [part, names] : usual_names())
        if (std::find(names.begin(), names.end(), rest) != names.end()) side = n[0] == 'l' ? 1 : -1;
    }
  }
  return side == 2 ? 0 : side;
}

namespace {

// The mapping of a body standing along `up`.
BodyMapping map_standing(const Skeleton& s, const Poses& g, const Tree& tree, const MeanPose& mean, const dvec3& up) {
  BodyMapping m;
  m.up = up;
  const auto height = [&](const dvec3& p) { return glm::dot(p, m.up); };

  std::vector<int> leaves;
  for (int j = 0; j < s.size(); ++j)
    if (tree.leaf(j)) leaves.push_back(j);
  if (leaves.size() < 5)
    throw Error("not a humanoid: the skeleton has " + std::to_string(leaves.size()) +
                (leaves.size() == 1 ? " chain end" : " chain ends") + ", and a body needs five (head, two hands, two feet)");
  std::sort(leaves.begin(), leaves.end(), [&](int a, int b) { return height(mean.tip[a]) < height(mean.tip[b]); });
  double top = -1e300, bottom = 1e300;
  for (int j : leaves) top = std::max(top, height(mean.tip[j])), bottom = std::min(bottom, height(mean.tip[j]));
  const double tall = top - bottom;

  // Feet: the lowest pair of leaves whose chains meet well above them and are about as long
  // (legs are alike): two toes of one foot meet at the foot, and a staff held to the ground is
  // longer than a leg.
  const auto chain_length = [&](int from, int leaf) {
    return tree.length_from_root[leaf] - tree.length_from_root[from] + glm::length(s.joints[leaf].end_site);
  };
  int foot1 = -1, foot2 = -1;
  for (std::size_t i = 0; i < leaves.size() && foot2 < 0; ++i)
    for (std::size_t k = i + 1; k < leaves.size() && foot2 < 0; ++k) {
      const int a = tree.lca(leaves[i], leaves[k]);
      if (a < 0 || a == leaves[i] || a == leaves[k] || !(height(mean.joint[a]) - height(mean.tip[leaves[i]]) > 0.3 * tall))
        continue;
      const double l1 = chain_length(a, leaves[i]), l2 = chain_length(a, leaves[k]);
      if (std::abs(l1 - l2) <= 0.2 * std::max(l1, l2)) foot1 = leaves[i], foot2 = leaves[k];
    }
  if (foot2 < 0)
    throw Error("no legs: no two chains of about one length run down from a common joint to the lowest points of the body");
  const int legs = tree.lca(foot1, foot2);

  // Hips: from where the legs meet, up to the first joint another long subtree hangs from.
  std::function<int(int)> leaf_count = [&](int j) {
    int n = tree.leaf(j) ? 1 : 0;
    for (int c : tree.children[j]) n += leaf_count(c);
    return n;
  };
  int hips = -1, upper = -1;
  for (int a = legs, below = -1; a >= 0 && hips < 0; below = a, a = s.joints[a].parent) {
    int best = -1, most = 0;
    for (int c : tree.children[a]) {
      if (c == below || s.is_ancestor(c, foot1) || s.is_ancestor(c, foot2)) continue;
      const int n = leaf_count(c);
      if (n > most) most = n, best = c;
    }
    if (most >= 3) hips = a, upper = best;
  }
  if (hips < 0) {
    // A body with one leg pairs its hands instead (fingers are chain ends enough): what is
    // missing then is a leg, not the spine. Legs reach the ground; hands, even hanging, do not.
    std::vector<int> grounded;
    for (int j : leaves)
      if (height(mean.tip[j]) - bottom < 0.25 * tall) grounded.push_back(j);
    bool one_foot = true;  // every chain end on the ground meets the first near the ground
    for (int j : grounded) {
      const int a = tree.lca(grounded.front(), j);
      one_foot = one_foot && a >= 0 && height(mean.joint[a]) - bottom < 0.3 * tall;
    }
    if (one_foot && !grounded.empty())  // none when the heights are not finite
      throw Error("no legs: one chain alone reaches the ground ('" + s.joints[grounded.front()].name + "'); a body stands on two");
    throw Error("no spine: no chain with a head and two arms rises from where the legs meet");
  }
  m.hips = hips;

  // Hands: the two leaves of the upper body furthest along the bones from the hips whose
  // chains meet near the body (not two fingers of one hand).
  std::vector<int> upper_leaves;
  for (int j : leaves)
    if (s.is_ancestor(upper, j)) upper_leaves.push_back(j);
  std::sort(upper_leaves.begin(), upper_leaves.end(),
            [&](int a, int b) { return tree.length_from_root[a] > tree.length_from_root[b]; });
  int hand1 = -1, hand2 = -1;
  for (std::size_t i = 0; i < upper_leaves.size() && hand2 < 0; ++i)
    for (std::size_t k = i + 1; k < upper_leaves.size() && hand2 < 0; ++k) {
      const int a = tree.lca(upper_leaves[i], upper_leaves[k]);
      const double reach = tree.length_from_root[upper_leaves[k]] - tree.length_from_root[hips];
      if (a >= 0 && tree.length_from_root[a] - tree.length_from_root[hips] < 0.6 * reach)
        hand1 = upper_leaves[i], hand2 = upper_leaves[k];
    }
  if (hand2 < 0) throw Error("no arms: the upper body has no two long chains that branch from one joint");
  const int chest = tree.lca(hand1, hand2);
  // Head: the highest leaf of the upper body outside both arms.
  const auto in_arm = [&](int leaf, int hand) {
    const std::vector<int> p = tree.path(chest, hand);
    return !p.empty() && s.is_ancestor(p.front(), leaf);
  };
  int head_leaf = -1;
  for (int j : upper_leaves) {
    if (in_arm(j, hand1) || in_arm(j, hand2)) continue;
    if (head_leaf < 0 || height(mean.tip[j]) > height(mean.tip[head_leaf])) head_leaf = j;
  }
  if (head_leaf < 0) throw Error("no head: nothing but the arms hangs from the chest");
  if (!s.is_ancestor(chest, head_leaf) || head_leaf == chest)
    throw Error("no neck: the head's chain does not start at the chest the arms hang from ('" + s.joints[chest].name + "')");

  m.spine = tree.path(hips, chest);
  if (m.spine.empty()) throw Error("no spine: the arms hang from the hips themselves");
  std::vector<int> neck = tree.path(chest, head_leaf);
  if (neck.size() >= 2 && is_end_marker(s.joints[neck.back()].name)) neck.pop_back();
  m.neck = neck.front();
  // The head: where the neck's chain reaches every chain end above the neck (a face's eyes and
  // jaw, Daz's and Character Creator's, hang from it; the highest of them is no head), or the
  // joint on the way there named as the head (Character Creator's face bones hang from a
  // CC_Base_FacialBone inside the head).
  std::size_t head_at = neck.size() - 1;
  bool head_named = false;
  const int above = tree.lca_of_leaves(m.neck);
  for (std::size_t i = 1; i < neck.size(); ++i)
    if (neck[i] == above) head_at = i;
  for (std::size_t i = 1; i <= head_at; ++i)
    if (is_usual_name("head", s.joints[neck[i]].name)) m.head = neck[i], head_named = true;
  if (!head_named) m.head = neck[head_at];

  // Legs and arms: the two longest consecutive bones of each chain.
  std::array<LimbJoints, 2> limb;
  const std::array<int, 2> feet = {foot1, foot2}, hands = {hand1, hand2};
  const std::array<std::vector<int>, 2> legs_of = {tree.path(hips, feet[0]), tree.path(hips, feet[1])};
  const std::array<std::vector<int>, 2> arms_of = {tree.path(chest, hands[0]), tree.path(chest, hands[1])};
  const std::array<LongBones, 2> leg_bones = limb_pair(legs_of, s, g), arm_bones = limb_pair(arms_of, s, g);
  for (int k = 0; k < 2; ++k) {
    const std::vector<int>& leg = legs_of[k];
    const LongBones& lb = leg_bones[k];
    // A leg whose last two long bones are no thigh and shin (one more than twice the other)
    // ends in its shin: MoDi's reduced skeleton ends each leg at an End Site below the knee,
    // and its hip bone (9 cm) would be read as the thigh.
    if (lb.end < 0 || !lb.plausible())
      throw Error("no foot: the leg ending at '" + s.joints[feet[k]].name + "' has no joint below its shin");
    limb[k].thigh = leg[lb.upper];
    limb[k].shin = leg[lb.lower];
    limb[k].foot = leg[lb.end];
    // The toe: the next joint past the foot that stands apart from it, toward the chain end
    // below the foot that turns furthest away from the shin's line. A heel beside the toe lies
    // below the ankle, near that line, and may be the leg's lowest end, which the chain followed.
    const auto away_from_shin = [&](int d) {  // the mean over the frames of the angle's cosine, negated
      double sum = 0.0;
      for (int f = 0; f < g.frames; ++f) {
        const dvec3 ankle = g.position(f, limb[k].foot);
        const dvec3 v = g.position(f, d) + g.rotation(f, d) * s.joints[d].end_site - ankle, shin = ankle - g.position(f, limb[k].shin);
        if (glm::length(v) > 0.0 && glm::length(shin) > 0.0) sum -= glm::dot(glm::normalize(v), glm::normalize(shin));
      }
      return sum / std::max(1, g.frames);
    };
    int tip = -1;
    for (int d = 0; d < s.size(); ++d)
      if (tree.leaf(d) && d != limb[k].foot && s.is_ancestor(limb[k].foot, d) && (tip < 0 || away_from_shin(d) > away_from_shin(tip)))
        tip = d;
    if (tip >= 0)
      for (int t : tree.path(limb[k].foot, tip))
        if (limb[k].toe < 0 && glm::length(s.joints[t].offset) > 0.0) limb[k].toe = t;

    const std::vector<int>& arm = arms_of[k];
    const LongBones& ab = arm_bones[k];
    if (ab.end < 0 || !ab.plausible())
      throw Error("no hand: the arm ending at '" + s.joints[hands[k]].name + "' has no joint past its forearm");
    limb[k].upper_arm = arm[ab.upper];
    limb[k].forearm = arm[ab.lower];
    limb[k].hand = arm[ab.end];
    // The clavicle: of the joints between the chest and the upper arm, the one whose bone is
    // the longest. A game rig's scapula bone between the clavicle and the upper arm is short,
    // and so is a joint at the chest's place whose bone only reaches the clavicle's.
    double clavicle_length = 0.0;
    for (int c = 0; c < ab.upper; ++c) {
      const double length = glm::length(s.joints[arm[c + 1]].offset);
      if (length > clavicle_length) clavicle_length = length, limb[k].clavicle = arm[c];
    }
  }

  // Sides: names, when every named limb joint of one chain agrees and the two chains differ.
  const auto named_side = [&](const LimbJoints& l) {
    int sum = 0;
    for (int j : {l.thigh, l.shin, l.foot}) sum += name_side(s.joints[j].name);
    return sum;
  };
  // The motion's forward: the toes point forward on average (else the hands' side is unknown).
  dvec3 fwd(0.0);
  for (int k = 0; k < 2; ++k) {
    const int foot = limb[k].foot, tip = limb[k].toe >= 0 ? limb[k].toe : foot;
    dvec3 d = (tip == foot ? mean.tip[foot] : mean.joint[tip]) - mean.joint[foot];
    fwd += d - glm::dot(d, m.up) * m.up;
  }
  const dvec3 lateral_guess = glm::cross(m.up, fwd);  // left = up × forward
  const auto leftness = [&](const LimbJoints& l) { return glm::dot(mean.joint[l.thigh] - mean.joint[hips], lateral_guess); };
  std::string side_reason;
  const int n0 = named_side(limb[0]), n1 = named_side(limb[1]);
  if (n0 != 0 && n1 != 0 && (n0 > 0) != (n1 > 0)) {
    if (n0 < 0) std::swap(limb[0], limb[1]);
    side_reason = "left and right from the names";
  } else {
    if (glm::length(fwd) < 1e-9) throw Error("no sides: the names mark no left and right, and the feet point nowhere");
    if (leftness(limb[0]) < leftness(limb[1])) std::swap(limb[0], limb[1]);
    side_reason = "left and right from the motion (the toes point forward, left = up x forward)";
  }
  // The arms' sides: the arm on the left leg's side of the body is the left arm.
  {
    const dvec3 lat = mean.joint[limb[0].thigh] - mean.joint[limb[1].thigh];
    const auto arm_side = [&](const LimbJoints& l) {
      return name_side(s.joints[l.upper_arm].name) + name_side(s.joints[l.forearm].name) + name_side(s.joints[l.hand].name);
    };
    const int a0 = arm_side(limb[0]), a1 = arm_side(limb[1]);
    const bool named = a0 != 0 && a1 != 0 && (a0 > 0) != (a1 > 0) && side_reason.find("names") != std::string::npos;
    const bool swap_arms = named ? a0 < 0
                                 : glm::dot(mean.joint[limb[0].upper_arm] - mean.joint[limb[1].upper_arm], lat) < 0.0;
    if (swap_arms) {
      std::swap(limb[0].clavicle, limb[1].clavicle), std::swap(limb[0].upper_arm, limb[1].upper_arm);
      std::swap(limb[0].forearm, limb[1].forearm), std::swap(limb[0].hand, limb[1].hand);
    }
  }
  m.left = limb[0];
  m.right = limb[1];

  m.forward = hips_forward(m, g, "no sides");

  // Parts and reasons.
  const auto add = [&](const std::string& part, const std::string& kind, int joint, const std::string& how) {
    if (joint < 0) return;
    m.parts.push_back({part, joint, how + "; " + name_note(kind, s.joints[joint].name)});
  };
  add("hips", "hips", hips, "where the legs and the spine meet");
  for (std::size_t i = 0; i < m.spine.size(); ++i)
    add("spine " + std::to_string(i + 1), "spine", m.spine[i],
        i + 1 == m.spine.size() ? "the chest: the joint both arms branch from" : "between the hips and the chest");
  add("neck", "neck", m.neck, "first joint from the chest toward the highest chain end");
  add("head", "head", m.head, head_named ? "named as the head, on the neck's chain" : "where the neck's chain reaches the chain ends above it");
  for (int k = 0; k < 2; ++k) {
    const LimbJoints& l = m.side(k);
    const std::string sd = side_name(k) + " ";
    add(sd + "clavicle", "clavicle", l.clavicle, "between the chest and the upper arm; " + side_reason);
    bool like_other = false;  // this side's arm, wherever the sides put it
    for (int a = 0; a < 2; ++a) like_other = like_other || (arm_bones[a].like_other && arms_of[a][arm_bones[a].upper] == l.upper_arm);
    const std::string arm_bones_are = like_other ? "two bones nearest in length to the other arm's" : "two longest bones";
    add(sd + "upper arm", "upper arm", l.upper_arm, "first of the arm's " + arm_bones_are);
    add(sd + "forearm", "forearm", l.forearm, "second of the arm's " + arm_bones_are + " (the elbow is their bend)");
    add(sd + "hand", "hand", l.hand, "where the forearm ends");
    add(sd + "thigh", "thigh", l.thigh, "first of the leg's two longest bones; " + side_reason);
    add(sd + "shin", "shin", l.shin, "second of the leg's two longest bones (the knee is their bend)");
    add(sd + "foot", "foot", l.foot, "where the shin ends");
    add(sd + "toe", "toe", l.toe, "the joint after the foot");
  }
  return m;
}

bool head_above_feet(const BodyMapping& m, const MeanPose& mean) {
  const auto height = [&](int j) { return glm::dot(mean.joint[j], m.up); };
  return height(m.head) > 0.5 * (height(m.left.foot) + height(m.right.foot));
}

// The six ways up in the order they are tried: find_up's, the other way, then the other two
// axes, the one the mean pose is longer along first, each both ways.
std::vector<dvec3> ways_up(const dvec3& up, const MeanPose& mean, const Skeleton& s) {
  const int axis = up.x != 0.0 ? 0 : up.y != 0.0 ? 1 : 2;
  std::array<int, 2> others = {(axis + 1) % 3, (axis + 2) % 3};
  const dvec3 extent = tip_extent(mean, s);
  if (extent[others[1]] > extent[others[0]]) std::swap(others[0], others[1]);
  std::vector<dvec3> ups = {up, -up};
  for (int a : others)
    for (double sign : {1.0, -1.0}) {
      dvec3 other(0.0);
      other[a] = sign;
      ups.push_back(other);
    }
  return ups;
}

// A body read another way up than find_up's: its head above its feet, and each foot below its
// thigh by at least 30 % of the leg (a seated body's feet are half a leg below), so that a body
// read lying on its side, legs level, is none.
bool stands(const BodyMapping& m, const MeanPose& mean) {
  if (!head_above_feet(m, mean)) return false;
  for (const LimbJoints* l : {&m.left, &m.right}) {
    const double leg = glm::length(mean.joint[l->shin] - mean.joint[l->thigh]) + glm::length(mean.joint[l->foot] - mean.joint[l->shin]);
    if (glm::dot(mean.joint[l->thigh] - mean.joint[l->foot], m.up) < 0.3 * leg) return false;
  }
  return true;
}

}  // namespace

BodyMapping map_skeleton(const Skeleton& s, const Poses& g) {
  if (s.size() < 1 || g.frames < 1) throw Error("not a humanoid: the skeleton has no joints or no pose");
  const Tree tree(s);
  const MeanPose mean = mean_pose(s, g);
  const dvec3 up = find_up(mean, s);
  try {
    return map_standing(s, g, tree, mean, up);
  } catch (const Error&) {
    // find_up can mislead both ways. Its sign takes the ground to lie near the origin, but a
    // root without position channels holds the hips there instead, the feet below it and most
    // chain ends too, so the body can read as upside down. Its axis takes the body to be
    // tallest along it, but a Z-up rig in a T-pose is as wide along its arms as it is tall.
    // Read the other way up, then along the other axes (the longer first), a body may stand.
    const std::vector<dvec3> ups = ways_up(up, mean, s);
    for (std::size_t k = 1; k < ups.size(); ++k) {
      const dvec3& other = ups[k];
      try {
        BodyMapping m = map_standing(s, g, tree, mean, other);
        if (stands(m, mean)) return m;
      } catch (const Error&) {
      }
    }
    throw;
  }
}


BodyMapping map_skeleton(const Clip& clip) {
  if (clip.frames() < 1) throw Error("not a humanoid: the clip has no frames");
  return map_skeleton(clip.skeleton, sampled_global(clip, 64));
}

BodyMapping mapping_from_json(std::string_view text, const std::string& source, const Clip& clip) {
  const Skeleton& s = clip.skeleton;
  nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) throw Error(source + ": expected a JSON object mapping body parts to joint names");
  const auto joint = [&](const nlohmann::json& obj, const std::string& key, const std::string& field, bool optional) {
    if (!obj.contains(key) || obj.at(key).is_null()) {
      if (optional) return -1;
      throw Error(source + ": \"" + field + "\" is missing: expected the name of a joint");
    }
    if (!obj.at(key).is_string()) throw Error(source + ": \"" + field + "\" must be a joint name (a string)");
    const std::string name = obj.at(key).get<std::string>();
    const int i = s.find(name);
    if (i < 0) throw Error(source + ": \"" + field + "\" names '" + name + "', which is not a joint of the clip");
    return i;
  };
  BodyMapping m;
  m.hips = joint(j, "hips", "hips", false);
  if (!j.contains("spine") || !j.at("spine").is_array() || j.at("spine").empty())
    throw Error(source + ": \"spine\" must be a list of joint names, from the hips up to the chest");
  for (std::size_t i = 0; i < j.at("spine").size(); ++i) {
    const auto& v = j.at("spine")[i];
    if (!v.is_string()) throw Error(source + ": \"spine\"[" + std::to_string(i) + "] must be a joint name");
    const int k = s.find(v.get<std::string>());
    if (k < 0) throw Error(source + ": \"spine\"[" + std::to_string(i) + "] names '" + v.get<std::string>() + "', which is not a joint of the clip");
    m.spine.push_back(k);
  }
  m.neck = joint(j, "neck", "neck", false);
  m.head = joint(j, "head", "head", false);
  for (int k = 0; k < 2; ++k) {
    const std::string sd = side_name(k);
    if (!j.contains(sd) || !j.at(sd).is_object()) throw Error(source + ": \"" + sd + "\" must be an object of the " + sd + " limbs' joints");
    const auto& o = j.at(sd);
    LimbJoints& l = k == 0 ? m.left : m.right;
    l.clavicle = joint(o, "clavicle", sd + ".clavicle", true);
    l.upper_arm = joint(o, "upper_arm", sd + ".upper_arm", false);
    l.forearm = joint(o, "forearm", sd + ".forearm", false);
    l.hand = joint(o, "hand", sd + ".hand", false);
    l.thigh = joint(o, "thigh", sd + ".thigh", false);
    l.shin = joint(o, "shin", sd + ".shin", false);
    l.foot = joint(o, "foot", sd + ".foot", false);
    l.toe = joint(o, "toe", sd + ".toe", true);
  }
  // Each chain must run down the hierarchy.
  const auto below = [&](int upper_joint, int lower, const std::string& what) {
    if (upper_joint == lower || !s.is_ancestor(upper_joint, lower))
      throw Error(source + ": " + what + ": '" + s.joints[lower].name + "' does not hang below '" + s.joints[upper_joint].name + "'");
  };
  int prev = m.hips;
  for (int k : m.spine) below(prev, k, "spine"), prev = k;
  below(m.chest(), m.neck, "neck");
  if (m.head != m.neck) below(m.neck, m.head, "head");
  for (int k = 0; k < 2; ++k) {
    const LimbJoints& l = m.side(k);
    const std::string sd = side_name(k);
    int top = m.chest();
    if (l.clavicle >= 0) below(top, l.clavicle, sd + " clavicle"), top = l.clavicle;
    below(top, l.upper_arm, sd + " arm"), below(l.upper_arm, l.forearm, sd + " arm"), below(l.forearm, l.hand, sd + " arm");
    below(m.hips, l.thigh, sd + " leg"), below(l.thigh, l.shin, sd + " leg"), below(l.shin, l.foot, sd + " leg");
    if (l.toe >= 0) below(l.foot, l.toe, sd + " toe");
  }
  if (j.contains("up")) {
    const std::string up = j.at("up").is_string() ? j.at("up").get<std::string>() : "";
    const std::map<std::string, dvec3> axes = {{"x", {1, 0, 0}}, {"y", {0, 1, 0}}, {"z", {0, 0, 1}},
                                               {"-x", {-1, 0, 0}}, {"-y", {0, -1, 0}}, {"-z", {0, 0, -1}}};
    if (!axes.count(up)) throw Error(source + ": \"up\" must be one of x, y, z, -x, -y, -z");
    m.up = axes.at(up);
  }
  const Poses g = sampled_global(clip, 64);
  if (!j.contains("up")) {
    // The first way up the given body stands (as map_skeleton tries them), else find_up's
    // axis with the sign that stands the given head above the given feet.
    const MeanPose mean = mean_pose(s, g);
    const std::vector<dvec3> ups = ways_up(find_up(mean, s), mean, s);
    m.up = ups[0];
    if (!head_above_feet(m, mean)) m.up = ups[1];
    for (const dvec3& up : ups) {
      BodyMapping standing = m;
      standing.up = up;
      if (stands(standing, mean)) {
        m.up = up;
        break;
      }
    }
  }
  m.forward = hips_forward(m, g, source);
  const auto add = [&](const std::string& part, int jt) {
    if (jt >= 0) m.parts.push_back({part, jt, "given by " + source});
  };
  add("hips", m.hips);
  for (std::size_t i = 0; i < m.spine.size(); ++i) add("spine " + std::to_string(i + 1), m.spine[i]);
  add("neck", m.neck), add("head", m.head);
  for (int k = 0; k < 2; ++k) {
    const LimbJoints& l = m.side(k);
    const std::string sd = side_name(k) + " ";
    add(sd + "clavicle", l.clavicle), add(sd + "upper arm", l.upper_arm), add(sd + "forearm", l.forearm);
    add(sd + "hand", l.hand), add(sd + "thigh", l.thigh), add(sd + "shin", l.shin), add(sd + "foot", l.foot);
    add(sd + "toe", l.toe);
  }
  return m;
}

std::string mapping_to_json(const BodyMapping& m, const Skeleton& s) {
  const auto name = [&](int j) { return j < 0 ? nlohmann::json(nullptr) : nlohmann::json(s.joints[j].name); };
  nlohmann::json j;
  j["hips"] = name(m.hips);
  j["spine"] = nlohmann::json::array();
  for (int k : m.spine) j["spine"].push_back(name(k));
  j["neck"] = name(m.neck);
  j["head"] = name(m.head);
  for (int k = 0; k < 2; ++k) {
    const LimbJoints& l = m.side(k);
    nlohmann::json o;
    o["clavicle"] = name(l.clavicle), o["upper_arm"] = name(l.upper_arm), o["forearm"] = name(l.forearm);
    o["hand"] = name(l.hand), o["thigh"] = name(l.thigh), o["shin"] = name(l.shin), o["foot"] = name(l.foot);
    o["toe"] = name(l.toe);
    j[side_name(k)] = o;
  }
  const char* axes[] = {"x", "y", "z"};
  for (int a = 0; a < 3; ++a)
    if (std::abs(m.up[a]) > 0.5) j["up"] = std::string(m.up[a] < 0 ? "-" : "") + axes[a];
  return j.dump();
}

}  // namespace silk
