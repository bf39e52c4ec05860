// Mirroring (mirror.hpp). With P the reflection through a vertical plane, a mirrored pose puts
// joint s(j) where P puts joint j: p'_{s(j)} = P p_j. Its axes are j's, reflected, then carried
// onto s(j)'s own convention by a fixed improper rotation: G'_{s(j)} = P G_j Q_j. The local
// rotations follow as L'_{s(j)} = Q_{p(j)}ᵀ L_j Q_j, each a proper rotation.
//
// Q_j is a property of the rig, not the pose. A BVH zero pose need not be symmetric (Bandai
// Namco's lays the left arm along +X and the right one along −X, and its hips and chest have
// their lateral axes on different local axes), so Q_j is measured: the bones decide what they
// can (fit_bones), the motion the rest (mirror_rig), and a result near a signed permutation
// of the axes is taken as that permutation, exact for rigs whose joint axes follow the
// skeleton's own.
#include "silk/mirror.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "common.hpp"
#include "silk/error.hpp"
#include "silk/kinematics.hpp"
#include "silk/rotation.hpp"

namespace silk {
namespace {

// Axis permutations lie 90 degrees apart, so one within 30 is the nearest by far. The motion's
// estimate carries the take's own asymmetry: a hand's mean pose is not its partner's mirror.
constexpr double kSnap = 30.0 * 3.14159265358979323846 / 180.0;
constexpr double kBoneMatch = 0.02;  // about a degree between unit bone directions

dmat3 reflection(const dvec3& n) { return dmat3(1.0) - 2.0 * glm::outerProduct(n, n); }

// The nearest signed permutation of a proper rotation, when it lies within kSnap.
dmat3 snapped(const dmat3& r) {
  dmat3 s(0.0);
  for (int c = 0; c < 3; ++c)
    for (int k = 0; k < 3; ++k) s[c][k] = std::round(r[c][k]);
  const bool permutation = std::abs(glm::determinant(s) - 1.0) < 1e-9 &&
                           glm::length(s[0]) == 1.0 && glm::length(s[1]) == 1.0 && glm::length(s[2]) == 1.0;
  if (!permutation) return r;
  const dmat3 d = glm::transpose(s) * r;
  const double angle = std::acos(std::clamp((d[0][0] + d[1][1] + d[2][2] - 1.0) / 2.0, -1.0, 1.0));
  return angle < kSnap ? s : r;
}

// Q_j must carry the bones of s(j)'s children onto those of j's (Q_j ô_{s(c)} = ô_c): two
// bones that are not in line decide it; one decides all but the turn about it, which the
// motion's estimate gives; a joint without bones (a hand, a head) has the motion's alone.
dmat3 fit_bones(const Skeleton& skeleton, const std::vector<int>& partner, int j, const dmat3& motion) {
  const int s = partner[static_cast<std::size_t>(j)];
  std::vector<std::pair<dvec3, dvec3>> bones;  // (ô_{s(c)} in s's axes, ô_c in j's)
  for (int c = 0; c < skeleton.size(); ++c) {
    const Joint& child = skeleton.joints[static_cast<std::size_t>(c)];
    const Joint& mate = skeleton.joints[static_cast<std::size_t>(partner[static_cast<std::size_t>(c)])];
    if (child.parent != j || mate.parent != s || glm::length(child.offset) < 1e-6 || glm::length(mate.offset) < 1e-6) continue;
    bones.emplace_back(glm::normalize(mate.offset), glm::normalize(child.offset));
  }
  const auto fitted = [&]() -> dmat3 {
    if (bones.empty()) return motion;
    const auto [u1, v1] = bones.front();
    for (const auto& [u2, v2] : bones) {
      if (glm::length(glm::cross(u1, u2)) < 0.2 || glm::length(glm::cross(v1, v2)) < 0.2) continue;
      // Orthonormal triads of both pairs; an improper map sends u1 × u2 to −(v1 × v2).
      const dvec3 a = glm::normalize(glm::cross(u1, u2)), b = glm::normalize(glm::cross(v1, v2));
      const dmat3 from(u1, glm::cross(a, u1), a), to(v1, glm::cross(b, v1), -b);
      return to * glm::transpose(from);
    }
    // One bone: turn the motion's estimate by the shortest arc that lays its bone on j's.
    return quat_to_mat(shortest_arc(motion * u1, v1)) * motion;
  }();
  // Snapped to the nearest axis permutation where that still lays every bone on its partner's.
  const dmat3 snap = -snapped(-fitted);
  for (const auto& [u, v] : bones)
    if (glm::length(snap * u - v) > kBoneMatch) return fitted;
  return snap;
}

std::vector<int> pair_joints(const Skeleton& skeleton, const BodyMapping& mapping) {
  const int J = skeleton.size();
  std::vector<int> partner(static_cast<std::size_t>(J), -1);
  const auto name = [&](int j) { return "'" + skeleton.joints[static_cast<std::size_t>(j)].name + "'"; };
  const auto pair = [&](int a, int b) {
    partner[static_cast<std::size_t>(a)] = b;
    partner[static_cast<std::size_t>(b)] = a;
  };
  for (int j = 0; j < J; ++j)  // the root's path to the hips lies on the midline
    if (skeleton.is_ancestor(j, mapping.hips)) pair(j, j);
  for (int j : mapping.spine) pair(j, j);
  for (int j : {mapping.neck, mapping.head})
    if (j >= 0) pair(j, j);
  const auto part = [&](int LimbJoints::*field, const char* what) {
    const int l = mapping.left.*field, r = mapping.right.*field;
    if (l >= 0 && r >= 0) pair(l, r);
    else if (l >= 0 || r >= 0)
      throw Error(std::string("cannot mirror: the ") + (l >= 0 ? "left " : "right ") + what + " " + name(l >= 0 ? l : r) +
                  " has no partner on the other side");
  };
  part(&LimbJoints::clavicle, "clavicle");
  part(&LimbJoints::upper_arm, "upper arm");
  part(&LimbJoints::forearm, "forearm");
  part(&LimbJoints::hand, "hand");
  part(&LimbJoints::thigh, "thigh");
  part(&LimbJoints::shin, "shin");
  part(&LimbJoints::foot, "foot");
  part(&LimbJoints::toe, "toe");

  // Unmapped joints (fingers, twist bones, extra spine), parents first as BVH orders them.
  const auto unpaired_children = [&](int p) {
    std::vector<int> out;
    for (int c = 0; c < J; ++c)
      if (skeleton.joints[static_cast<std::size_t>(c)].parent == p && partner[static_cast<std::size_t>(c)] < 0) out.push_back(c);
    return out;
  };
  for (int j = 0; j < J; ++j) {
    if (partner[static_cast<std::size_t>(j)] >= 0) continue;
    const int p = skeleton.joints[static_cast<std::size_t>(j)].parent;
    if (p < 0) throw Error("cannot mirror: " + name(j) + " is a second root");
    const int q = partner[static_cast<std::size_t>(p)];
    const std::vector<int> mine = unpaired_children(p);
    if (q != p) {  // under a side joint: the k-th of its free children is the k-th of its partner's
      const std::vector<int> theirs = unpaired_children(q);
      if (theirs.size() != mine.size())
        throw Error("cannot mirror: " + name(p) + " has " + std::to_string(mine.size()) + " unmapped children and " +
                    name(q) + " has " + std::to_string(theirs.size()));
      for (std::size_t k = 0; k < mine.size(); ++k) pair(mine[k], theirs[k]);
      continue;
    }
    // Under a midline joint: the name's side decides; a sided joint takes the sibling of the
    // other side at its own rank among its side's siblings.
    const int side = name_side(skeleton.joints[static_cast<std::size_t>(j)].name);
    if (side == 0) {
      pair(j, j);
      continue;
    }
    std::vector<int> same, other;
    for (int c : mine) {
      const int s = name_side(skeleton.joints[static_cast<std::size_t>(c)].name);
      if (s == side) same.push_back(c);
      else if (s == -side) other.push_back(c);
    }
    std::size_t rank = 0;
    while (same[rank] != j) ++rank;
    if (rank >= other.size())
      throw Error("cannot mirror: " + name(j) + " has no joint of the other side under " + name(p));
    pair(j, other[rank]);
  }
  // A mirror is an involution of the hierarchy: partners of partners, hung from partners.
  for (int j = 0; j < J; ++j) {
    const int s = partner[static_cast<std::size_t>(j)];
    const int p = skeleton.joints[static_cast<std::size_t>(j)].parent, q = skeleton.joints[static_cast<std::size_t>(s)].parent;
    if (partner[static_cast<std::size_t>(s)] != j)
      throw Error("cannot mirror: " + name(j) + " is paired with " + name(s) + ", which is paired with another joint");
    if ((p < 0) != (q < 0) || (p >= 0 && partner[static_cast<std::size_t>(p)] != q))
      throw Error("cannot mirror: " + name(j) + " and its partner " + name(s) + " hang from joints that are not partners");
  }
  return partner;
}

// A midline joint's Q_j mirrors it onto itself, so it must be its own inverse: a reflection
// through a plane (−Q a half turn about the plane's normal n, Q = I − 2nnᵀ), or −I.
dmat3 involution(const dmat3& q) {
  const dmat3 r = -q;
  if (r[0][0] + r[1][1] + r[2][2] > 1.0) return dmat3(-1.0);
  const dmat3 nn = 0.5 * (r + dmat3(1.0));  // n nᵀ for a half turn
  dvec3 n = nn[0];
  for (int c = 1; c < 3; ++c)
    if (glm::length(nn[c]) > glm::length(n)) n = nn[c];
  return reflection(glm::normalize(n));
}

}  // namespace

MirrorRig mirror_rig(const std::vector<Clip>& clips, const BodyMapping& mapping) {
  require(!clips.empty(), "cannot measure a mirror without a clip");
  const Skeleton& skeleton = clips.front().skeleton;
  const int J = skeleton.size();
  MirrorRig rig;
  rig.partner = pair_joints(skeleton, mapping);
  rig.hips = mapping.hips;
  const dvec3 up = glm::normalize(mapping.up);
  const dvec3 e = std::abs(up.x) < 0.9 ? dvec3(1, 0, 0) : dvec3(0, 0, 1);
  rig.normal = glm::normalize(glm::cross(up, glm::cross(e, up)));  // horizontal

  // The motion's estimate of each Q_j. Below the root: the mean pose is symmetric even where
  // no single pose is (a run's legs and arms swing in opposite phase), so with L̄ the mean
  // local rotations, L̄_{s(j)} = Q_pᵀ L̄_j Q_j gives Q_j = L̄_jᵀ Q_p L̄_{s(j)}. The root has no
  // parent: there each frame is compared with its own reflection through the sagittal plane
  // P_f (normal: the pelvis' width), Q ≈ G_jᵀ P_f G_j. Quaternion sums, signs aligned.
  std::vector<dquat> local(static_cast<std::size_t>(J), dquat(0, 0, 0, 0));
  std::vector<dquat> root(static_cast<std::size_t>(J), dquat(0, 0, 0, 0));  // of −G_jᵀ P_f G_j
  const auto add = [](dquat& total, dquat q) { total += glm::dot(q, total) < 0 ? -q : q; };
  for (const Clip& clip : clips) {
    require(clip.frames() > 0, "cannot mirror a clip without frames");
    require(clip.skeleton.names() == skeleton.names() && clip.skeleton.parents() == skeleton.parents(),
            "the clips measured for one mirror must share their skeleton");
    const Poses global = sampled_global(clip, 240);
    for (int f = 0; f < global.frames; ++f) {
      const dvec3 width = global.position(f, mapping.left.thigh) - global.position(f, mapping.right.thigh);
      require(glm::length(width) > 1e-9, "cannot mirror: the thighs start at one point");
      const dmat3 plane = reflection(glm::normalize(width));
      for (int j = 0; j < J; ++j)
        if (skeleton.joints[static_cast<std::size_t>(j)].parent < 0) {
          const dmat3 g = quat_to_mat(global.rotation(f, j));
          add(root[static_cast<std::size_t>(j)], mat_to_quat(-(glm::transpose(g) * plane * g)));
        }
    }
    for (int f = 0; f < clip.frames(); ++f)
      for (int j = 0; j < J; ++j) add(local[static_cast<std::size_t>(j)], clip.local.rotation(f, j));
  }
  rig.axes.resize(static_cast<std::size_t>(J));
  for (int j = 0; j < J; ++j) {  // parents first
    const int p = skeleton.joints[static_cast<std::size_t>(j)].parent, s = rig.partner[static_cast<std::size_t>(j)];
    if (s < j) {  // mirroring twice is the identity: Q_{s(j)} = Q_jᵀ
      rig.axes[static_cast<std::size_t>(j)] = glm::transpose(rig.axes[static_cast<std::size_t>(s)]);
      continue;
    }
    // Rotations that cancel out (a joint turned half round and back) have no mean.
    const auto mean = [&](const dquat& sum, int k) {
      if (!(glm::length(sum) > 1e-9))
        throw Error("cannot mirror: the rotations of '" + skeleton.joints[static_cast<std::size_t>(k)].name + "' have no mean");
      return quat_to_mat(glm::normalize(sum));
    };
    const dmat3 motion = p < 0 ? -mean(root[static_cast<std::size_t>(j)], j)
                               : glm::transpose(mean(local[static_cast<std::size_t>(j)], j)) * rig.axes[static_cast<std::size_t>(p)] *
                                     mean(local[static_cast<std::size_t>(s)], s);
    const dmat3 q = fit_bones(skeleton, rig.partner, j, motion);
    rig.axes[static_cast<std::size_t>(j)] = s == j ? involution(q) : q;
  }
  return rig;
}

Poses mirror_poses(const Skeleton& skeleton, const Poses& local, const MirrorRig& rig) {
  const int J = skeleton.size();
  require(static_cast<int>(rig.partner.size()) == J && static_cast<int>(rig.axes.size()) == J,
          "the mirror rig was measured on another skeleton");
  const dmat3 P = reflection(rig.normal);
  // P G Q_j with both improper: (−P) G (−Q_j), two proper turns, so in quaternions p g q_j with
  // p the half turn about the plane's normal.
  const dquat p(0.0, rig.normal.x, rig.normal.y, rig.normal.z);
  std::vector<dquat> q(static_cast<std::size_t>(J));
  for (int j = 0; j < J; ++j) q[static_cast<std::size_t>(j)] = mat_to_quat(-rig.axes[static_cast<std::size_t>(j)]);
  const Poses global = forward_kinematics(skeleton, local);
  Poses mirrored(local.frames, J);
  for (int f = 0; f < local.frames; ++f)
    for (int j = 0; j < J; ++j) {
      const int s = rig.partner[static_cast<std::size_t>(j)];
      mirrored.rotation(f, s) = p * global.rotation(f, j) * q[static_cast<std::size_t>(j)];
      mirrored.position(f, s) = P * global.position(f, j);
    }
  Poses out = global_to_local(skeleton, mirrored);
  // Bone offsets stay the skeleton's own (a captured skeleton is not exactly symmetric); only
  // the joints that carry the hips' translation take the reflected one.
  for (int f = 0; f < local.frames; ++f)
    for (int j = 0; j < J; ++j)
      if (!skeleton.is_ancestor(j, rig.hips)) out.position(f, j) = local.position(f, j);
  make_rotations_continuous(out);
  return out;
}

Clip mirror_clip(const Clip& clip, const MirrorRig& rig) {
  return Clip{clip.skeleton, clip.frame_time, mirror_poses(clip.skeleton, clip.local, rig)};
}

}  // namespace silk
