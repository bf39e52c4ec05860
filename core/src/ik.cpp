// Two-bone IK, foot contacts and foot placement, each derivation beside the code that does it.
// The settings and how their values were chosen: docs/ik.md.
#include "silk/ik.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <string_view>

#include "silk/error.hpp"
#include "silk/kinematics.hpp"
#include "silk/rotation.hpp"

#include "rotation_batch.hpp"

namespace silk {

namespace {

using glm::dvec2;

constexpr double kTiny = 1e-9;

// v with its component along the unit vector u removed.
SILK_INLINE dvec3 perpendicular_part(const dvec3& v, const dvec3& u) { return v - glm::dot(v, u) * u; }

bool normalise(dvec3& v, double scale) {
  const double n = glm::length(v);
  if (!(n > kTiny * std::max(1.0, scale))) return false;
  v *= 1.0 / n;  // one division, not three: the IK normalises a few hundred vectors a gap
  return true;
}

// v / |v| where |v| > kTiny max(1, scale) (normalise's test), else `otherwise`: a select, so
// that a loop of solves vectorises (LimbSolves).
SILK_INLINE dvec3 unit_or(const dvec3& v, double scale, const dvec3& otherwise) {
  const double n = glm::length(v);
  const dvec3 u = v * (1.0 / n);
  return n > kTiny * std::max(1.0, scale) ? u : otherwise;
}

// Some unit vector perpendicular to the unit vector u (the coordinate axis least along it).
SILK_INLINE dvec3 any_perpendicular(const dvec3& u) {
  const dvec3 axis = std::abs(u.x) < 0.6 ? dvec3(1, 0, 0) : std::abs(u.y) < 0.6 ? dvec3(0, 1, 0) : dvec3(0, 0, 1);
  return glm::normalize(perpendicular_part(axis, u));
}

// The rotation with R x = x', R m = m' for orthonormal pairs (x, m), (x', m'): the swing S, the
// shortest arc from x to x', then the twist about x' from S m to m' (both ⊥ x'), as the
// shortest arc between them: (1 + cos, sin x'), normalised; half a turn about x' when opposite.
// The same rotation as F' Fᵀ with F = [x, m, x × m], for a third of the work.
SILK_INLINE dquat frame_rotation(const dvec3& x, const dvec3& m, const dvec3& x2, const dvec3& m2) {
  const dquat swing = shortest_arc_select(x, x2);
  const dvec3 turned = swing * m;
  const double cosine = glm::dot(turned, m2);
  const dquat twist = cosine > -1.0 + 1e-12 ? glm::normalize(dquat(1.0 + cosine, glm::cross(turned, m2)))
                                             : dquat(0.0, glm::normalize(x2));
  return twist * swing;
}

// Frame f of local poses to global (the frame alone).
Poses frame_global(const Poses& local, const Skeleton& skeleton, int f) {
  return forward_kinematics(skeleton, local.slice(f, 1));
}

double horizontal_distance(const dvec3& a, const dvec3& b) {
  const double x = a.x - b.x, z = a.z - b.z;
  // Not hypot: a step beyond 1e154 overflows to inf here, a speed that touches no more than
  // hypot's finite one does, and hypot costs several times more.
  return std::sqrt(x * x + z * z);
}


}  // namespace

std::string to_string(IkMode mode) {
  switch (mode) {
    case IkMode::Off: return "off";
    case IkMode::Limbs: return "limbs";
    case IkMode::LimbsFeet: return "limbs+feet";
  }
  return "?";
}

IkMode parse_ik_mode(const std::string& text) {
  for (IkMode m : {IkMode::Off, IkMode::Limbs, IkMode::LimbsFeet})
    if (text == to_string(m)) return m;
  throw Error("unknown IK setting '" + text + "': expected off, limbs or limbs+feet");
}

std::vector<std::string> ik_mode_names() {
  return {to_string(IkMode::Off), to_string(IkMode::Limbs), to_string(IkMode::LimbsFeet)};
}

double standing_height(const Poses& global, int joint) {
  std::vector<double> h;
  for (int f = 0; f < global.frames; ++f) h.push_back(global.position(f, joint).y);
  if (h.empty()) return 0.0;
  std::nth_element(h.begin(), h.begin() + static_cast<long>(h.size() / 20), h.end());
  return h[h.size() / 20];
}

IkRig ik_rig(const Skeleton& skeleton, const BodyMapping& mapping, const Poses& global) {
  IkRig rig;
  const auto chain = [&](int upper, int middle, int end) {
    return upper >= 0 && middle >= 0 && end >= 0 && skeleton.joints[middle].parent == upper &&
           skeleton.joints[end].parent == middle;
  };
  for (const LimbJoints* side : {&mapping.left, &mapping.right}) {
    if (!chain(side->thigh, side->shin, side->foot)) continue;
    rig.limbs.push_back({side->thigh, side->shin, side->foot});
    Foot foot;
    foot.ankle = side->foot;
    foot.ankle_ground = standing_height(global, side->foot);
    if (side->toe >= 0 && skeleton.is_ancestor(side->foot, side->toe)) {  // it moves with the ankle
      foot.toe = side->toe;
      foot.toe_ground = standing_height(global, side->toe);
    }
    foot.limb = static_cast<int>(rig.limbs.size()) - 1;
    rig.feet.push_back(foot);
  }
  for (const LimbJoints* side : {&mapping.left, &mapping.right})
    if (chain(side->upper_arm, side->forearm, side->hand)) rig.limbs.push_back({side->upper_arm, side->forearm, side->hand});
  return rig;
}

namespace {

// Two-bone IK (solve_two_bone). A limb is a chain upper → middle → end (hip → knee → ankle,
// shoulder → elbow → wrist) with global positions a, b, c and bone lengths l1 = |b − a|,
// l2 = |c − b|. For a target t, with u = (t − a)/|t − a| and d = |t − a| clamped to
// [|l1 − l2|, l1 + l2] (an unreachable target straightens the limb toward it), u_old the
// direction of c − a and the bend β = |(b − a) × (c − b)| / (l1 l2) (the sine of the middle
// joint's angle):
//   hinge       m = normalise(w m_own + (1 − w) h), m_own = (b − a) × (c − b) normalised
//               (the limb's own plane), h the hint's part ⊥ u_old normalised, w = 3t² − 2t³
//               with t = clamp(β / 0.3, 0, 1): the limb's own hinge when it is clearly bent,
//               to either side, the hint's when it is straight (its own is then noise).
//               Without a hint m = m_own (any ⊥ u_old if straight). In apply_ik the hinge,
//               seen from the upper joint's parent, turns at most 10° from one frame of the
//               gap to the next (where a limb bent against its hint straightens, the blend
//               passes near zero);
//   swing only  m' = arc(u_old → u) m (the shortest arc), bend side n = u × m';
//   law of cosines at a:  cos α = (l1² + d² − l2²) / (2 l1 d);
//   new middle  b' = a + l1 (cos α u + sin α n),   new end  c' = a + d u.
// Rotations: the upper joint's global rotation is turned by R1 = F' Fᵀ, F = [x, m_x, x × m_x]
// the frame of the upper bone x = (b − a)/l1 and m_x = m made ⊥ x, F' the same for b' and m';
// so the middle joint's hinge axis goes to m' and the limb twists no more than its swing. The
// middle joint is then turned by the shortest arc R2 from R1 (c − b) to c' − b' (an arc about
// m'). The end joint keeps its global rotation (a foot stays as the network turned it). Then
// b and c land on b' and c' exactly. Degenerate cases give no NaN: a zero-length bone turns
// only the other one toward the target (solve_degenerate); a target at a keeps the old
// direction; a straight limb without a usable hint bends in any plane.

// The bend (|(b − a) × (c − b)| / (l1 l2), the sine of the middle joint's angle) from which the
// limb's own plane is trusted fully; below it the hinge blends toward the hint (above).
constexpr double kClearBend = 0.3;  // about 17.5°

// (b − a) × (c − b) / (l1 l2): along the hinge axis m = n_old × u_old, of length the bend.
SILK_INLINE dvec3 bend_vector(const dvec3& a, const dvec3& b, const dvec3& c, double l1, double l2) {
  return glm::cross(b - a, c - b) * (1.0 / (l1 * l2));
}

}  // namespace

namespace {

// The hinge m ⊥ u_old (the limb's line a → c) a limb bends about (above). The hinge of the
// positions alone is the direction of a cross product of nearly parallel bones when the limb
// is nearly straight: rounding and the network's error turn it anywhere. So it fades into the
// hint as the bend vanishes (weight 3t² − 2t³: its rate of turn times the weight stays
// bounded, so no rounding is amplified). Three rules that read the side jumped: forcing the
// hint's sign on the own hinge flipped it where it turns ⊥ the hint (an elbow the network
// swings through there popped 74° in one frame); a weight by the bend toward the hint's side
// took the hint for a limb bent against it, and a folding elbow whose plane the network
// turned past ⊥ the hint was turned about its line at once (the upper arm 86° in a frame on a
// LaFAN1 sprint, 120° with no target to reach); a blend of a limb bent against the hint
// passes near zero, which HingeTrack bounds in apply_ik.
// l1 = |b − a| and l2 = |c − b| are given: the solves measure them once.
SILK_INLINE dvec3 limb_plane(const dvec3& a, const dvec3& b, const dvec3& c, const dvec3& hinge, double l1, double l2) {
  const double scale = std::max({l1, l2, 1.0});
  const dvec3 u_old = unit_or(c - a, scale, (b - a) * (1.0 / l1));
  const dvec3 bent = bend_vector(a, b, c, l1, l2);
  const double bend = glm::length(bent);
  const dvec3 own = bent * (1.0 / bend);
  // The hint's part ⊥ u_old, scaled first so that no length overflows; none if not finite.
  const double largest = std::max({std::abs(hinge.x), std::abs(hinge.y), std::abs(hinge.z)});
  const dvec3 across = perpendicular_part(hinge * (1.0 / largest), u_old);
  const double across_length = glm::length(across);
  const dvec3 hint = across * (1.0 / across_length);
  const bool has_own = bend > kTiny;  // unit_or's test at scale 1
  const bool has_hint = (largest <= std::numeric_limits<double>::max()) & (largest > 0.0) & (across_length > kTiny);
  const double t = std::clamp(bend / kClearBend, 0.0, 1.0), w = t * t * (3.0 - 2.0 * t);
  const dvec3 any = any_perpendicular(u_old);
  const dvec3 m = unit_or(w * own + (1.0 - w) * hint, 1.0, any);
  return has_own && has_hint ? m : has_hint ? hint : has_own ? own : any;
}

// Where a solve puts the end: c' = a + d u, the target's direction u from a and its distance d
// clamped to what the bones span; a target at a keeps the old direction u_old = (c − a)/|c − a|
// (the upper bone's x where c lies at a).
struct EndPlacement {
  dvec3 u;
  double d;
};
SILK_INLINE EndPlacement end_placement(const dvec3& a, const dvec3& target, const dvec3& u_old, double l1, double l2) {
  const double scale = std::max({l1, l2, 1.0});
  double d = glm::length(target - a);
  d = std::clamp(d, std::abs(l1 - l2), l1 + l2);
  d = std::max(d, kTiny * scale);  // l1 = l2 and a target at a: the limb folds onto itself
  return {unit_or(target - a, scale, u_old), d};
}

// Two-bone IK about the hinge m (any vector not along the limb's line; the swing above), the
// bones' lengths l1, l2 given.
SILK_INLINE void solve_about(const dvec3& a, const dvec3& b, const dvec3& c, const dvec3& target, const dvec3& hinge,
                             double l1, double l2, dquat& upper_rotation, dquat& middle_rotation) {
  const double scale = std::max({l1, l2, 1.0});
  const double inv_l1 = 1.0 / l1;
  const dvec3 x = (b - a) * inv_l1;
  const dvec3 u_old = unit_or(c - a, scale, x);
  const dvec3 m = unit_or(perpendicular_part(hinge, u_old), 1.0, any_perpendicular(u_old));
  const auto [u, d] = end_placement(a, target, u_old, l1, l2);

  // Only the swing changes: the hinge is carried by the shortest arc from u_old to u, and the
  // middle joint bends to the side n = u × m' (n_old when u = u_old).
  const dvec3 m2 = unit_or(perpendicular_part(shortest_arc_select(u_old, u) * m, u), 1.0, any_perpendicular(u));
  const dvec3 n = glm::normalize(glm::cross(u, m2));
  // Law of cosines at a: cos α = (l1² + d² − l2²) / (2 l1 d).
  const double cos_a = std::clamp((l1 * l1 + d * d - l2 * l2) / (2.0 * l1 * d), -1.0, 1.0);
  const double sin_a = std::sqrt(std::max(0.0, 1.0 - cos_a * cos_a));
  const dvec3 b2 = a + l1 * (cos_a * u + sin_a * n);
  const dvec3 c2 = a + d * u;

  // R1 = F' Fᵀ takes the upper bone and the hinge (made ⊥ to the bone: a blended hinge of a
  // nearly straight limb is ⊥ to u_old, not quite to it) to theirs; R2 the shortest arc from
  // the turned lower bone to c' − b' (in the new plane: an arc about m').
  const dvec3 mx = unit_or(perpendicular_part(m, x), 1.0, any_perpendicular(x));
  const dquat r1 = frame_rotation(x, mx, (b2 - a) * inv_l1, m2);
  const dquat r2 = shortest_arc_select(r1 * (c - b), c2 - b2);
  upper_rotation = glm::normalize(r1 * upper_rotation);
  middle_rotation = glm::normalize(r2 * r1 * middle_rotation);
}

}  // namespace

namespace {

// A limb with a bone of zero length: only the other can reach, and it turns by the shortest
// arc toward the target. True when the limb was one (both of zero length: nothing to do).
bool solve_degenerate(const dvec3& a, const dvec3& b, const dvec3& c, const dvec3& target, dquat& upper_rotation,
                      dquat& middle_rotation) {
  const double l1 = glm::length(b - a), l2 = glm::length(c - b), scale = std::max({l1, l2, 1.0});
  if (!(l1 > kTiny * scale) && !(l2 > kTiny * scale)) return true;
  if (!(l1 > kTiny * scale)) {
    middle_rotation = shortest_arc(c - b, target - b) * middle_rotation;
    return true;
  }
  if (!(l2 > kTiny * scale)) {
    upper_rotation = shortest_arc(b - a, target - a) * upper_rotation;
    return true;
  }
  return false;
}

// The hinge of one limb over consecutive frames, seen from its upper joint's parent (the
// shoulder or the pelvis, which the IK does not turn): limb_plane's choice, turned from the
// frame before's by at most kHingeStep, so no choice of plane spins the limb in a frame.
constexpr double kHingeStep = 10.0 * 3.14159265358979 / 180.0;
class HingeTrack {
 public:
  dvec3 next(const dvec3& chosen) {
    if (!has_) {
      has_ = true;
      return last_ = chosen;
    }
    // Both are unit vectors: within the step when their cosine is at least the step's.
    static const double cos_step = std::cos(kHingeStep), cos_half = std::cos(kHingeStep / 2), sin_half = std::sin(kHingeStep / 2);
    if (glm::dot(last_, chosen) >= cos_step) return last_ = chosen;
    dvec3 axis = glm::cross(last_, chosen);
    if (!normalise(axis, 1.0)) axis = any_perpendicular(last_);
    return last_ = glm::normalize(dquat(cos_half, sin_half * axis) * last_);
  }

 private:
  dvec3 last_{0.0};
  bool has_ = false;
};

// Two-bone solves of many (limb, frame) pairs, in the order their hinge tracks take them. Each
// entry reads frame gf of global poses g (limbs share no joint and none turns another's
// parent, so one FK of a frame serves every limb of it) and either solves toward a target,
// writing frame `frame` of the local poses, or only follows: its hinge, as the pose stands,
// carried on by the track. limb_plane and solve_about, chains of square roots and divisions,
// run as loops over every entry at once, which vectorise; only the tracks walk entry by entry.
class LimbSolves {
 public:
  explicit LimbSolves(std::size_t entries = 1) {
    entries_.reserve(entries);
    for (auto* v : {&a_, &b_, &c_, &target_, &hint_}) v->reserve(entries);
    for (auto* q : {&gu_, &gm_, &ge_, &gp_}) q->reserve(entries);
  }
  // Returns the entry's index, for retarget and the reads below.
  std::size_t solve(const Poses& g, int gf, const Skeleton& skeleton, const Limb& limb, const dvec3& hinge,
                    const dvec3& target, HingeTrack* track, int frame) {
    add(g, gf, skeleton, limb, hinge, target, {&limb, track, frame, true});
    return entries_.size() - 1;
  }
  void follow(const Poses& g, int gf, const Skeleton& skeleton, const Limb& limb, const dvec3& hinge, HingeTrack& track) {
    add(g, gf, skeleton, limb, hinge, dvec3(0.0), {&limb, &track, -1, false});
  }

  // A solving entry's target, changed before run.
  void retarget(std::size_t k, const dvec3& target) { target_[k] = target; }
  // Where run will put a solving entry's end (its joints below move with it, the end keeping its
  // global rotation), its upper joint's position and its limb's length, as the entry read them.
  dvec3 reached(std::size_t k) const {
    const dvec3 &a = a_[k], &b = b_[k], &c = c_[k];
    const double l1 = glm::length(b - a), l2 = glm::length(c - b), scale = std::max({l1, l2, 1.0});
    const bool upper_bone = l1 > kTiny * scale, lower_bone = l2 > kTiny * scale;
    if (upper_bone && lower_bone) {
      const auto [u, d] = end_placement(a, target_[k], unit_or(c - a, scale, (b - a) * (1.0 / l1)), l1, l2);
      return a + d * u;
    }
    // solve_degenerate: the bone that has a length turns toward the target about its joint.
    if (!upper_bone && !lower_bone) return c;
    const dvec3& pivot = upper_bone ? a : b;
    const double bone = upper_bone ? l1 : l2;
    return pivot + bone * unit_or(target_[k] - pivot, scale, (c - pivot) * (1.0 / bone));
  }
  const dvec3& upper(std::size_t k) const { return a_[k]; }
  double length(std::size_t k) const { return glm::length(b_[k] - a_[k]) + glm::length(c_[k] - b_[k]); }

  // Solves every entry and writes the solving ones into `local`; once per object.
  void run(Poses& local) {
    const std::size_t n = entries_.size();
    std::vector<dvec3> m(n);
    std::vector<double> l1(n), l2(n);
    SILK_INDEPENDENT_ITERATIONS
    for (std::size_t k = 0; k < n; ++k) {
      l1[k] = glm::length(b_[k] - a_[k]), l2[k] = glm::length(c_[k] - b_[k]);
      m[k] = limb_plane(a_[k], b_[k], c_[k], hint_[k], l1[k], l2[k]);
    }
    // The tracks, entry by entry, on each hinge as its upper joint's parent sees it (turned
    // there and back in loops of their own, which vectorise). A limb with a bone of zero
    // length is solved apart (solve_degenerate, from the rotations as they were) and leaves
    // its track as it is.
    std::vector<dvec3> seen(n);
    SILK_INDEPENDENT_ITERATIONS
    for (std::size_t k = 0; k < n; ++k) seen[k] = glm::conjugate(gp_[k]) * m[k];
    std::vector<std::pair<std::size_t, std::array<dquat, 2>>> degenerate;
    for (std::size_t k = 0; k < n; ++k) {
      const Entry& e = entries_[k];
      if (!e.solves) {
        if (l1[k] > kTiny && l2[k] > kTiny) e.track->next(seen[k]);
        continue;
      }
      const double scale = std::max({l1[k], l2[k], 1.0});
      if (!(l1[k] > kTiny * scale) || !(l2[k] > kTiny * scale)) degenerate.push_back({k, {gu_[k], gm_[k]}});
      else if (e.track) seen[k] = e.track->next(seen[k]);
    }
    SILK_INDEPENDENT_ITERATIONS
    for (std::size_t k = 0; k < n; ++k) m[k] = gp_[k] * seen[k];
    // Solved in place: gu_ and gm_ become the solved global rotations of the upper and middle joints.
    SILK_INDEPENDENT_ITERATIONS
    for (std::size_t k = 0; k < n; ++k) solve_about(a_[k], b_[k], c_[k], target_[k], m[k], l1[k], l2[k], gu_[k], gm_[k]);
    for (auto& [k, rotations] : degenerate) {
      gu_[k] = rotations[0], gm_[k] = rotations[1];
      solve_degenerate(a_[k], b_[k], c_[k], target_[k], gu_[k], gm_[k]);
    }
    for (std::size_t k = 0; k < n; ++k) {
      const Entry& e = entries_[k];
      if (!e.solves) continue;
      // Back to local: L_j = G_p(j)⁻¹ G_j; the end keeps its global rotation G_e. Products of
      // unit quaternions (solve_about normalises what it turns), so unit to rounding.
      local.rotation(e.frame, e.limb->upper) = glm::conjugate(gp_[k]) * gu_[k];
      local.rotation(e.frame, e.limb->middle) = glm::conjugate(gu_[k]) * gm_[k];
      local.rotation(e.frame, e.limb->end) = glm::conjugate(gm_[k]) * ge_[k];
    }
  }

 private:
  struct Entry {
    const Limb* limb;
    HingeTrack* track;
    int frame;
    bool solves;
  };

  void add(const Poses& g, int gf, const Skeleton& skeleton, const Limb& limb, const dvec3& hinge, const dvec3& target,
           const Entry& entry) {
    const int parent = skeleton.joints[limb.upper].parent;
    const dquat gu = g.rotation(gf, limb.upper);
    entries_.push_back(entry);
    a_.push_back(g.position(gf, limb.upper)), b_.push_back(g.position(gf, limb.middle)), c_.push_back(g.position(gf, limb.end));
    target_.push_back(target), hint_.push_back(gu * hinge);
    gu_.push_back(gu), gm_.push_back(g.rotation(gf, limb.middle)), ge_.push_back(g.rotation(gf, limb.end));
    gp_.push_back(parent < 0 ? dquat(1, 0, 0, 0) : g.rotation(gf, parent));
  }

  std::vector<Entry> entries_;
  std::vector<dvec3> a_, b_, c_, target_, hint_;
  std::vector<dquat> gu_, gm_, ge_, gp_;
};

}  // namespace

void solve_two_bone(const dvec3& a, const dvec3& b, const dvec3& c, const dvec3& target, const dvec3& hinge,
                    dquat& upper_rotation, dquat& middle_rotation) {
  if (solve_degenerate(a, b, c, target, upper_rotation, middle_rotation)) return;
  const double l1 = glm::length(b - a), l2 = glm::length(c - b);
  solve_about(a, b, c, target, limb_plane(a, b, c, hinge, l1, l2), l1, l2, upper_rotation, middle_rotation);
}

void solve_limb(Poses& local, const Skeleton& skeleton, int frame, const Limb& limb, const dvec3& target,
                const dvec3& hinge) {
  LimbSolves one;
  one.solve(frame_global(local, skeleton, frame), 0, skeleton, limb, hinge, target, nullptr, frame);
  one.run(local);
}

// The hint: the limb's hinge in its upper joint's frame, the mean over every frame of the window
// of gu⁻¹ (b − a) × (c − b) / (l1 l2) (each weighted by its bend and sign-aligned with the most
// bent frame's), turned by the frame's upper global rotation gu. A knee or an elbow is a hinge
// fixed in the upper bone, so the bent frames (the keys and context among them) give it where a
// straight one cannot. In the upper joint's frame the bones are local: gu⁻¹ (b − a) = o_m, the
// middle joint's local position, and gu⁻¹ (c − b) = L_m o_e, the end's turned by the middle
// joint's local rotation; so the hinge needs no FK.
dvec3 limb_hinge(const Poses& local, const Limb& limb) {
  // Per frame the hinge in the upper joint's frame, as long as the bend (zero where a bone has
  // no length), for every frame at once; each frame's sign is then aligned with the most bent
  // frame's (the surest), so that a straight frame's noise, short and of either sign, weighs
  // next to nothing.
  const int F = local.frames;
  std::vector<dvec3> axes(static_cast<std::size_t>(F));
  for (int f = 0; f < F; ++f) {
    const dvec3 upper = local.position(f, limb.middle), lower = local.rotation(f, limb.middle) * local.position(f, limb.end);
    const double l1 = glm::length(upper), l2 = glm::length(lower);
    const bool upper_bone = l1 > kTiny * std::max(l1, 1.0), lower_bone = l2 > kTiny * std::max(l2, 1.0);
    const bool bones = upper_bone && lower_bone;
    const dvec3 axis = glm::cross(upper, lower) * (1.0 / (l1 * l2));
    axes[static_cast<std::size_t>(f)] = bones ? axis : dvec3(0.0);
  }
  std::size_t surest = 0;
  for (std::size_t f = 1; f < axes.size(); ++f)
    if (glm::length(axes[f]) > glm::length(axes[surest])) surest = f;
  dvec3 sum(0.0);
  for (const dvec3& v : axes) sum += glm::dot(v, axes[surest]) < 0.0 ? -v : v;
  return normalise(sum, 1.0) ? sum : dvec3(0.0);
}

namespace {

// Foot contacts (foot_touches). How surely a foot joint j (ankle or toe) touches the ground
// in frame f is a number in [0, 1], the product of two soft thresholds, one on its height and
// one on its speed:
//   touch_j(f) = ramp((contact_height − h) / (σ contact_height)) · ramp((limit(h) − s) / (σ limit(h))),
//   limit(h) = contact_speed + (1 − clamp(h / contact_height, 0, 1)) (contact_speed_low − contact_speed),
//   ramp(x) = smoothstep of x from −1 to 1 (0 below −1, ½ at 0, 1 above 1), σ = contact_softness,
// with h = P_j,y(f) − g_j its height above its standing height g_j (standing_height of the
// clip; the ground is y = 0, Y up, in the clip's units: cm for Bandai Namco) and s its
// horizontal speed |P_xz(f) − P_xz(f − 1)| (frame 0: that of frame 1). A joint on the
// thresholds touches by ½. A yes/no contact made the foot placement a step function of the
// prediction: a foot 0.01 cm either side of contact_height was held or left free, and the
// in-between moved by centimetres when a key moved by less than a millimetre. Touches are read
// on the window after the limbs' IK: the keys and context as they are, the gap as predicted.

// Horizontal speed of a joint in frame f (frame 0: that of frame 1).
double joint_speed(const Poses& global, int joint, int f) {
  const int F = global.frames;
  if (F < 2) return 0.0;
  return f == 0 ? horizontal_distance(global.position(1, joint), global.position(0, joint))
                : horizontal_distance(global.position(f, joint), global.position(f - 1, joint));
}

// 0 for x ≤ −1, 1 for x ≥ 1, smooth (C¹) between.
double ramp(double x) {
  const double u = std::clamp(0.5 * (x + 1.0), 0.0, 1.0);
  return u * u * (3.0 - 2.0 * u);
}

// touch_j(f) above. A softness of 0 is the hard threshold (a touch of 0 or 1).
double joint_touch(const Poses& global, int joint, double ground, int f, const IkSettings& settings) {
  const double h = global.position(f, joint).y - ground, v = joint_speed(global, joint, f);
  // The speed limit rises from contact_speed at contact_height to contact_speed_low at the
  // standing height and below: a foot on the ground may slide faster and still be planted.
  const double lowness = 1.0 - std::clamp(h / settings.contact_height, 0.0, 1.0);
  const double limit = settings.contact_speed + lowness * (settings.contact_speed_low - settings.contact_speed);
  const auto soft = [&](double margin, double scale) {
    const double width = settings.contact_softness * scale;
    return width > 0.0 ? ramp(margin / width) : margin > 0.0 ? 1.0 : 0.0;
  };
  return soft(settings.contact_height - h, settings.contact_height) * soft(limit - v, limit);
}

}  // namespace

namespace {
// foot_touches of frames [first, end) alone (the others' touches 0).
std::vector<FootTouch> foot_touches(const Poses& global, const IkRig& rig, const IkSettings& settings, int first, int end) {
  const int F = global.frames, N = static_cast<int>(rig.feet.size());
  std::vector<FootTouch> touches(static_cast<std::size_t>(F) * N);
  for (int f = std::max(first, 0); f < std::min(end, F); ++f)
    for (int i = 0; i < N; ++i) {
      const Foot& foot = rig.feet[static_cast<std::size_t>(i)];
      FootTouch& t = touches[static_cast<std::size_t>(f) * N + i];
      t.ankle = joint_touch(global, foot.ankle, foot.ankle_ground, f, settings);
      if (foot.toe >= 0) t.toe = joint_touch(global, foot.toe, foot.toe_ground, f, settings);
    }
  return touches;
}
}  // namespace

std::vector<FootTouch> foot_touches(const Poses& global, const IkRig& rig, const IkSettings& settings) {
  return foot_touches(global, rig, settings, 0, global.frames);
}

namespace {

// Foot placement (apply_ik with IkMode::LimbsFeet). Inside the gap each foot is moved
// horizontally by a correction Δ(f) (x, z; its height stays the prediction's) that trades its
// skating against its distance from the prediction. With d_j(t) = P_j,xz(t) − P_j,xz(t − 1)
// the step of joint j (ankle, toe) into frame t, τ_j(t) how surely it touches (foot_touches)
// and
//   w_j(t) = contact_weight τ_j(t) + skate_weight k(h_j(t)) (1 − τ_j(t)),
//   k(h) = 2 − 2^(h/skate_height) below skate_height, 0 above (the skating measure's weight),
// W(t) = Σ_j w_j(t) and m(t) = Σ_j w_j(t) d_j(t) / W(t), Δ minimises
//   E(Δ) = Σ_{t = first}^{end} [W(t) |m(t) + Δ(t) − Δ(t − 1)|² + smoothness |Δ(t) − Δ(t − 1)|²]
//          + Σ_{f = first}^{end − 1} λ_f |Δ(f)|²
// with Δ(first − 1) = Δ(end) = 0 (the last context frame and the target stay where they are).
// The first sum is the squared speed the skating measure weighs (metrics.hpp), a touching
// joint's weighted as a lock (it holds its ground position, continuing a contact of the
// context or into one of the target); the second spreads a correction over several frames;
// the last keeps the foot near the prediction, with
// λ_f = fidelity / k_f, k_f the frames from f to the nearest known frame (1 next to the
// context or the target): the prediction is surest next to the keys and least sure mid-gap,
// where it drifts most. E is quadratic, so Δ solves a tridiagonal system (foot_correction) and
// is smooth: a foot eases into and out of a hold with no pop. A foot is held only while the leg
// reaches it: in a touching frame whose ankle + Δ lies about as far from the hip as the leg
// reaches (bent by 0.1 %, or as bent as the prediction) or further, the touch is scaled down by
// a hold factor, from 1 at kReleaseWidth of the leg inside the reach to 0 at as much beyond it,
// and Δ solved again until no factor falls (at most 8 rounds; each round's factors are never
// above the last's). Every step is continuous, so Δ is a continuous function of the motion.
// The ankle is moved to its position + Δ by two-bone IK of the leg, which keeps the ankle's
// global rotation, so the toe moves with it; a target still beyond the reach is pulled toward
// the hip at its height. Frames outside the gap are never touched, and only rotations change:
// bone lengths stay exact.

// What the hold rounds (apply_ik) read of a foot and never change, per transition t (frame
// t − 1 → t) of frames [first, end]. A joint's weight is linear in the frame's hold factor h,
// w_j = skate_weight k_j + h τ_j (contact_weight − skate_weight k_j) (foot placement, above),
// so W(t) (with the smoothness term, a step of 0 with weight S) and Σ_j w_j d_j are each kept
// as the part without h and the part per unit of h. A transition into frame 0 or past the
// window has no terms (W = 0).
struct FootTerms {
  std::vector<double> free_weight, held_weight;
  std::vector<dvec2> free_step, held_step;
};

// Into `out`, resized to the transitions.
void foot_terms(const Poses& global, const std::vector<FootTouch>& touches, int feet, int i, const Foot& foot, int first,
                int end, const IkSettings& settings, FootTerms& out) {
  const std::size_t n = static_cast<std::size_t>(end - first + 1);
  out.free_weight.assign(n, 0.0), out.held_weight.assign(n, 0.0);
  out.free_step.assign(n, dvec2(0.0)), out.held_step.assign(n, dvec2(0.0));
  for (int t = std::max(first, 1); t <= end && t < global.frames; ++t) {
    const FootTouch& touch = touches[static_cast<std::size_t>(t) * feet + i];
    const std::size_t k = static_cast<std::size_t>(t - first);
    out.free_weight[k] = settings.smoothness;
    for (const bool toe : {false, true}) {
      const int joint = toe ? foot.toe : foot.ankle;
      if (joint < 0) continue;
      const double h = global.position(t, joint).y - (toe ? foot.toe_ground : foot.ankle_ground);
      const dvec3 d = global.position(t, joint) - global.position(t - 1, joint);
      const double skate = settings.skate_weight * skating_weight(h, settings.skate_height);
      const double held = (toe ? touch.toe : touch.ankle) * (settings.contact_weight - skate);
      out.free_weight[k] += skate;
      out.held_weight[k] += held;
      out.free_step[k] += skate * dvec2(d.x, d.z);
      out.held_step[k] += held * dvec2(d.x, d.z);
    }
  }
}

// Per transition, for the frames' hold factors: the weight W(t) of the foot's horizontal speed
// and its joints' weighted steps W(t) m(t) = Σ_j w_j d_j (all the solve reads of m), into
// `weight` and `pull` (sized as the terms).
void foot_steps(const FootTerms& terms, const std::vector<double>& hold, std::vector<double>& weight,
                std::vector<dvec2>& pull) {
  for (std::size_t k = 0; k < weight.size(); ++k) {
    weight[k] = terms.free_weight[k] + hold[k] * terms.held_weight[k];
    pull[k] = terms.free_step[k] + hold[k] * terms.held_step[k];
  }
}

// The foot's horizontal correction Δ(f), f in [first, end), into `delta` (c: scratch of the
// same size), with Δ(first − 1) = Δ(end) = 0: the minimiser of
// Σ_t W(t) |Δ(t) − Δ(t − 1) + m(t)|² + Σ_f λ_f |Δ(f)|² (above), whose gradient is zero where
//   (W_f + W_{f+1} + λ_f) Δ_f − W_f Δ_{f−1} − W_{f+1} Δ_{f+1} = W_{f+1} m_{f+1} − W_f m_f:
// tridiagonal and strictly diagonally dominant (λ_f > 0), solved by the Thomas algorithm.
// `pull`: W(t) m(t) (foot_steps), `lambda`: λ_f for every f (fidelities).
void foot_correction(const std::vector<double>& weight, const std::vector<dvec2>& pull, const std::vector<double>& lambda,
                     std::vector<double>& c, std::vector<dvec2>& delta) {
  // Row f: below −W_f (none in row 0), diagonal W_f + W_{f+1} + λ_f, above −W_{f+1} (none in
  // the last row: Δ(end) = 0). Eliminated from both ends toward the middle row m at once, a
  // chain from each end (twisted factorisation): the two chains, of one division a row, run
  // side by side, half as long as one from the top. c holds each row's multiplier of its
  // neighbour toward the end it was eliminated from, delta its eliminated right-hand side.
  const std::size_t n = weight.size() - 1, m = (n - 1) / 2;  // m rows above m, n − 1 − m ≥ m below
  const auto below = [&](std::size_t f) { return f > 0 ? -weight[f] : 0.0; };
  const auto above = [&](std::size_t f) { return f + 1 < n ? -weight[f + 1] : 0.0; };
  const auto diagonal = [&](std::size_t f) { return weight[f] + weight[f + 1] + lambda[f]; };
  const auto rhs = [&](std::size_t f) { return pull[f + 1] - pull[f]; };
  double c_top = 0.0, c_bottom = 0.0;
  dvec2 d_top(0.0), d_bottom(0.0);
  for (std::size_t k = 0; k < m; ++k) {
    const std::size_t t = k, b = n - 1 - k;  // rows t < m < b
    const double it = 1.0 / (diagonal(t) - below(t) * c_top), ib = 1.0 / (diagonal(b) - above(b) * c_bottom);
    c[t] = c_top = above(t) * it;
    delta[t] = d_top = (rhs(t) - below(t) * d_top) * it;
    c[b] = c_bottom = below(b) * ib;
    delta[b] = d_bottom = (rhs(b) - above(b) * d_bottom) * ib;
  }
  // The row below m left when n is even; then row m meets both chains.
  for (std::size_t b = n - 1 - m; b > m; --b) {
    const double ib = 1.0 / (diagonal(b) - above(b) * c_bottom);
    c[b] = c_bottom = below(b) * ib;
    delta[b] = d_bottom = (rhs(b) - above(b) * d_bottom) * ib;
  }
  const double top = m > 0 ? c[m - 1] : 0.0, bottom = m + 1 < n ? c[m + 1] : 0.0;
  const dvec2 from_top = m > 0 ? delta[m - 1] : dvec2(0.0), from_bottom = m + 1 < n ? delta[m + 1] : dvec2(0.0);
  delta[m] = (rhs(m) - below(m) * from_top - above(m) * from_bottom) /
             (diagonal(m) - below(m) * top - above(m) * bottom);
  dvec2 up = delta[m], down = delta[m];
  for (std::size_t k = 1; k <= m; ++k) {
    delta[m - k] = up = delta[m - k] - c[m - k] * up;
    if (m + k < n) delta[m + k] = down = delta[m + k] - c[m + k] * down;
  }
  for (std::size_t f = 2 * m + 1; f < n; ++f) delta[f] = down = delta[f] - c[f] * down;
}
// λ_f = fidelity / k_f, k_f the frames from f to the nearest known frame, for the n frames of a gap.
std::vector<double> fidelities(double fidelity, std::size_t n) {
  std::vector<double> lambda(n);
  for (std::size_t f = 0; f < n; ++f) lambda[f] = fidelity / double(std::min(f + 1, n - f));
  return lambda;
}

// A limb's length in frame f of global poses: upper to middle to end.
double limb_length(const Poses& global, int f, const Limb& limb) {
  return glm::length(global.position(f, limb.middle) - global.position(f, limb.upper)) +
         glm::length(global.position(f, limb.end) - global.position(f, limb.middle));
}

// How far a limb's end may lie from its upper joint when its IK target lies at distance d and
// its end (FK) at e: d up to e, beyond it e' = e + (L − e)(1 − exp(−(d − e)/(L − e))), L the
// limb's length: slope 1 at d = e, toward L but never to it. The network's positions do not
// keep bone lengths, so a predicted hand or ankle often lies beyond the limb's reach, and a
// held foot falls behind the hip: clamped at the reach, the limb went straight for frames and
// bent again within one (an elbow 13° in a frame on a Bandai Namco walk where the capture's
// turns 2.3°, a knee 35° where its turns 15°), because a straight limb's bend moves fastest
// with its length. Eased this way, the bend follows the target smoothly.
double soft_reach(double e, double d, double length) {
  const double room = length - e;
  if (!(d > e) || !(room > kTiny * std::max(length, 1.0))) return std::min(d, std::max(e, length));
  return e + room * (1.0 - std::exp(-(d - e) / room));
}

// The target moved along its line from the upper joint a to soft_reach's distance.
dvec3 soft_target(const dvec3& a, const dvec3& fk, const dvec3& target, double length) {
  const double d = glm::length(target - a);
  const double reach = soft_reach(glm::length(fk - a), d, length);
  return reach < d ? a + (target - a) * (reach / d) : target;
}

// Rounds of releasing the frames a leg cannot hold (apply_ik); each round lowers a hold factor
// or ends, and a few suffice in practice.
constexpr int kReleaseRounds = 8;

// A held foot is half released where the leg would have to be straighter than kStraightLeg of
// its length (or than the prediction's) to reach it, fully kReleaseWidth of the leg beyond.
constexpr double kStraightLeg = 0.999, kReleaseWidth = 0.02;
double hold_reach(const dvec3& hip, const dvec3& ankle, double length) {
  return std::max(kStraightLeg * length, glm::length(ankle - hip));
}
double hold_factor(const dvec3& hip, const dvec3& held, double reach, double length) {
  return ramp((reach - glm::length(held - hip)) / (kReleaseWidth * length));
}
// The ankle's target moved horizontally toward the hip (it keeps its height) to soft_reach's
// distance.
dvec3 within_reach(const dvec3& hip, const dvec3& ankle, dvec3 target, double length) {
  const double reach = soft_reach(glm::length(ankle - hip), glm::length(target - hip), length);
  const double dy = target.y - hip.y, room = reach * reach - dy * dy;
  const dvec2 out(target.x - hip.x, target.z - hip.z);
  const double away = glm::length(out);
  if (glm::length(target - hip) <= reach || room <= 0.0 || !(away > kTiny)) return target;
  const double k = std::sqrt(room) / away;
  target.x = hip.x + k * out.x;
  target.z = hip.z + k * out.y;
  return target;
}

// The feet's stage of apply_ik (foot placement, above): moves each leg's target in the gap by
// its foot's correction Δ. The legs' solves (`entries`: per frame of the gap and limb, its
// index in `solves`) have not run: the stage reads each ankle where its solve will put it and
// the foot below moved with it, as the ankle keeps its global rotation, writing both into
// `global`. So a leg is solved once, toward where its foot is placed.
void place_feet(Poses& global, const IkRig& rig, int first, int end, const IkSettings& settings, LimbSolves& solves,
                const std::vector<std::size_t>& entries) {
  const int N = static_cast<int>(rig.feet.size());
  const std::size_t n = static_cast<std::size_t>(end - first), limbs = rig.limbs.size();
  const auto entry = [&](int f, const Foot& foot) { return entries[static_cast<std::size_t>(f - first) * limbs + foot.limb]; };
  for (const Foot& foot : rig.feet)
    for (int f = first; f < end; ++f) {
      const dvec3 moved = solves.reached(entry(f, foot)) - global.position(f, foot.ankle);
      global.position(f, foot.ankle) += moved;
      if (foot.toe >= 0) global.position(f, foot.toe) += moved;
    }
  const std::vector<FootTouch> touches = foot_touches(global, rig, settings, first, end + 1);  // all the feet read
  const std::vector<double> lambda = fidelities(settings.fidelity, n);
  std::vector<double> hold(n + 1), leg_length(n), reach(n), weight(n + 1), c(n);
  std::vector<dvec2> pull(n + 1), delta(n);
  std::vector<char> touched(n);
  FootTerms terms;
  for (int i = 0; i < N; ++i) {
    const Foot& foot = rig.feet[static_cast<std::size_t>(i)];
    // A foot is held only while the leg reaches it: a frame whose held ankle lies near or
    // beyond the leg's reach is released (hold_factor) and Δ solved again, until none is.
    // Clamped to the reach instead, such a hold straightened the leg for frames and let go
    // in one, the knee bending 24° in a frame (a 60-frame gap of a Bandai Namco walk).
    std::fill(hold.begin(), hold.end(), 1.0);
    for (int f = first; f < end; ++f) {
      const std::size_t k = static_cast<std::size_t>(f - first), e = entry(f, foot);
      const FootTouch& touch = touches[static_cast<std::size_t>(f) * N + i];
      leg_length[k] = solves.length(e);
      reach[k] = hold_reach(solves.upper(e), global.position(f, foot.ankle), leg_length[k]);
      touched[k] = touch.ankle != 0.0 || touch.toe != 0.0;
    }
    foot_terms(global, touches, N, i, foot, first, end, settings, terms);
    for (int round = 0; round < kReleaseRounds; ++round) {
      foot_steps(terms, hold, weight, pull);
      foot_correction(weight, pull, lambda, c, delta);
      bool more = false;
      for (int f = first; f < end; ++f) {
        const std::size_t k = static_cast<std::size_t>(f - first);
        if (hold[k] == 0.0 || !touched[k]) continue;
        const dvec3 held = global.position(f, foot.ankle) + dvec3(delta[k].x, 0.0, delta[k].y);
        const double factor = hold_factor(solves.upper(entry(f, foot)), held, reach[k], leg_length[k]);
        if (factor < hold[k]) {
          hold[k] = factor;
          more = true;
        }
      }
      if (!more) break;
    }
    // The leg's IK moves the ankle by Δ and keeps its global rotation: the whole foot moves.
    for (int f = first; f < end; ++f) {
      const std::size_t k = static_cast<std::size_t>(f - first), e = entry(f, foot);
      const dvec3 ankle = global.position(f, foot.ankle);
      solves.retarget(e, within_reach(solves.upper(e), ankle, ankle + dvec3(delta[k].x, 0.0, delta[k].y), leg_length[k]));
    }
  }
}

}  // namespace

void apply_ik(Poses& local, const Skeleton& skeleton, const IkRig& rig, int first, int end,
              const std::vector<dvec3>& predicted, IkMode mode, const IkSettings& settings) {
  if (mode == IkMode::Off || rig.empty() || end <= first) return;

  const int J = skeleton.size();
  if (first < 0 || end > local.frames) throw Error("IK: the frames to solve lie outside the window");
  if (predicted.size() != static_cast<std::size_t>(end - first) * J)
    throw Error("IK: expected the predicted positions of " + std::to_string(J) + " joints in " +
                std::to_string(end - first) + " frames");

  // Each limb's hinge in its upper joint's frame, from the whole window as it is (the keys and
  // context bend it surely): the bend plane of a nearly straight limb in the gap.
  std::vector<dvec3> hinges;
  for (const Limb& limb : rig.limbs) hinges.push_back(limb_hinge(local, limb));
  // The stages below read the frames from the one before the gap to the one after it.
  Poses global(local.frames, J);
  forward_kinematics_frames(skeleton, local, std::max(first - 1, 0), std::min(end + 1, local.frames), global);

  // Limbs: each end toward the network's predicted position, c_fk + w (c_pred − c_fk), no
  // further from the upper joint than soft_reach allows. Each limb's hinge track starts from
  // the frame before the gap. Every limb of a frame reads its FK as it stands: no limb turns
  // another's joints.
  const std::size_t limbs = rig.limbs.size();
  std::vector<HingeTrack> tracks(limbs);
  LimbSolves solves(limbs * static_cast<std::size_t>(end - first + 1));
  if (first > 0)
    for (std::size_t l = 0; l < limbs; ++l) solves.follow(global, first - 1, skeleton, rig.limbs[l], hinges[l], tracks[l]);
  std::vector<std::size_t> entries;  // per frame of the gap and limb, its solve
  entries.reserve(limbs * static_cast<std::size_t>(end - first));
  for (int f = first; f < end; ++f)
    for (std::size_t l = 0; l < limbs; ++l) {
      const Limb& limb = rig.limbs[l];
      const dvec3 a = global.position(f, limb.upper), fk = global.position(f, limb.end);
      const dvec3& predicted_end = predicted[static_cast<std::size_t>(f - first) * J + limb.end];
      const dvec3 target = soft_target(a, fk, fk + settings.limb_blend * (predicted_end - fk), limb_length(global, f, limb));
      entries.push_back(solves.solve(global, f, skeleton, limb, hinges[l], target, &tracks[l], f));
    }
  if (mode == IkMode::LimbsFeet) place_feet(global, rig, first, end, settings, solves, entries);
  solves.run(local);

  // The sign chain of frame first − 1 (as the reconstruction writes it), for the joints the IK
  // turned: the others' chains are as they were.
  std::vector<int> turned;
  for (const Limb& limb : rig.limbs)
    for (const int j : {limb.upper, limb.middle, limb.end}) turned.push_back(j);
  for (const int j : turned) {
    dquat* q = &local.rotation(first, j);
    if (first > 0) make_continuous(q, end - first, J, local.rotation(first - 1, j));
    else make_continuous(q, end - first, J);
  }
}

std::vector<FootJoint> skating_joints(const IkRig& rig, double height) {
  std::vector<FootJoint> joints;
  for (const Foot& foot : rig.feet) {
    joints.push_back({foot.ankle, foot.ankle_ground, height});
    if (foot.toe >= 0) joints.push_back({foot.toe, foot.toe_ground, height});
  }
  return joints;
}

}  // namespace silk
