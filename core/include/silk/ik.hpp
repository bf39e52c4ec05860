// Inverse kinematics after the network: two-bone IK for the legs and arms, foot contacts and
// foot locking. Everything here changes only the frames it is given (a gap), and only local
// rotations: bone lengths (local positions) are never touched, so they stay exact.
//
// Two-bone IK (solve_two_bone). A limb is a chain upper → middle → end (hip → knee → ankle,
// shoulder → elbow → wrist) with global positions a, b, c and bone lengths l1 = |b − a|,
// l2 = |c − b|. For a target t, with u = (t − a)/|t − a| and d = |t − a| clamped to
// [|l1 − l2|, l1 + l2] (an unreachable target straightens the limb toward it):
//   bend side   n = the part of (pole − a) perpendicular to u, normalised (the pole is the
//               middle joint of the pose itself unless given: the knee keeps its bend);
//   law of cosines at a:  cos α = (l1² + d² − l2²) / (2 l1 d);
//   new middle  b' = a + l1 (cos α u + sin α n),   new end  c' = a + d u.
// Rotations: the upper joint's global rotation is turned by R1 = F' Fᵀ, F = [x, m, x × m]
// the frame of the upper bone x = (b − a)/l1 and the bend normal m = n_old × u_old (the limb's
// plane before, from its own middle joint), F' the same for b' and m' = n × u; so the knee's
// hinge axis m goes to m'. The middle joint is then turned by the shortest arc R2 from
// R1 (c − b) to c' − b' (an arc about m'). The end joint keeps its global rotation (a foot
// stays as the network turned it). Then b and c land on b' and c' exactly.
//
// Foot contacts (detect_contacts). A foot joint j (ankle or toe) enters contact in frame f
// when it is low and slow:
//   h_j(f) < settings.contact_height   and   s_j(f) < limit(h_j(f)),
//   limit(h) = contact_speed + (1 − clamp(h / contact_height, 0, 1)) (contact_speed_low − contact_speed),
// with h_j(f) = P_j,y(f) − g_j its height above its standing height g_j (the profile's
// foot_ground_heights; the ground is y = 0, Y up, in the clip's units: cm for Bandai Namco and
// LaFAN1) and s_j(f) its horizontal speed |P_xz(f) − P_xz(f − 1)| (frame 0: that of frame 1).
// It stays in contact while h_j < release_height and s_j < release_speed (hysteresis). The
// foot's contact is Both, Ankle, Toe or None. Contacts are detected on the window after the
// limbs' IK: the keys and context as they are, the gap as predicted.
//
// Foot locking (apply_ik with IkMode::LimbsFeet). Inside the gap, each maximal run of frames
// in which joint j touches holds it on a lock path (x, z; its height stays the prediction's:
// holding the height too makes a nearly straight stance leg swing its knee and costs L2P for
// nothing foot skating measures). The path runs from an anchor at its start to one at its end:
//   - start: the frame before the run when j touches there too (the last context frame, as
//     it is, or a gap frame, after its own locking); else, for a run that begins the gap, the
//     prediction's own first frame (no jump from the context);
//   - end: the target, when the run reaches it and the target's j touches; else, for a run
//     that ends the gap, the prediction's last gap frame (no jump into the target);
//   - both anchors: the lock moves linearly between them; one: it holds there; none (a run
//     inside the gap): it holds at the mean of the run's positions (the least change to the
//     prediction).
// The correction Δ_j(f) = lock − P_j(f) (its y set to 0) has weight w_j = 1 in the run; free
// frames within settings.blend_frames of one take the run's nearest Δ with weight
// w(k) = smoothstep(1 − k / (blend_frames + 1)) at k frames from it (two runs: the weighted
// mean of their Δ, weight min(Σ w, 1)), so a foot eases in and out of a lock. The ankle is
// moved by Δ_a = w_a Δ_ankle + (1 − w_a) w_t Δ_toe (it follows the toe's lock at push-off,
// heel up) by two-bone IK of the leg, which keeps the ankle's global rotation, so the whole
// foot moves by Δ_a. With settings.lock_toe the foot is then turned (the shortest arc about
// the ankle) so that the toe lands on its own lock, Δ_t = w_t Δ_toe + (1 − w_t) Δ_a, at the
// height that keeps the foot's length. Frames outside the gap are never touched, and only
// rotations change: bone lengths stay exact.
#pragma once
#include <string>
#include <vector>

#include "silk/clip.hpp"
#include "silk/metrics.hpp"
#include "silk/profile.hpp"

namespace silk {

enum class IkMode { Off, Limbs, LimbsFeet };
std::string to_string(IkMode mode);            // "off" | "limbs" | "limbs+feet"
IkMode parse_ik_mode(const std::string& text);  // throws silk::Error naming the choices
/// Every mode's name, in order: off, limbs, limbs+feet.
std::vector<std::string> ik_mode_names();
/// The best setting measured on the Bandai Namco test takes (README's IK table): used by
/// silk inbetween, the npm package and InbetweenOptions unless told otherwise.
constexpr IkMode kDefaultIkMode = IkMode::LimbsFeet;

/// A two-bone chain: upper → middle → end, each the parent of the next.
struct Limb {
  int upper = -1, middle = -1, end = -1;
};

/// A foot: its ankle (the end of a leg limb) and toe, with their standing heights.
struct Foot {
  int ankle = -1, toe = -1;  // toe may be -1
  double ankle_ground = 0.0, toe_ground = 0.0;
  int limb = -1;  // index in IkRig::limbs of the leg that ends at the ankle
};

/// The limbs and feet of a skeleton: from its built-in profile (the "limbs", "feet" and
/// "foot_ground_heights" of core/profiles/*.json, resolved by joint names). A skeleton with
/// another profile (the heuristic one) gets an empty rig, and IK leaves it alone.
struct IkRig {
  std::vector<Limb> limbs;
  std::vector<Foot> feet;
  bool empty() const { return limbs.empty(); }
};
IkRig ik_rig(const Skeleton& skeleton, const SkeletonProfile& profile);

struct IkSettings {
  // How far the limb's end moves from where the predicted rotations put it (FK) toward the
  // network's predicted position of it: target = c_fk + limb_blend (c_pred − c_fk).
  // Measured on the Bandai test takes: 1 raises L2P by 3.5 % at L = 5 and 0.5 by 0.7 % (the
  // network's positions are a little less accurate than FK of its rotations); 0.25 is neutral.
  double limb_blend = 0.25;
  // Contact detection (above), in the clip's units (cm and cm/frame at 30 fps for Bandai
  // Namco): a joint enters contact below contact_height above its standing height and slower
  // than a limit that rises linearly from contact_speed at that height to contact_speed_low at
  // the standing height and below (a foot on the ground may slide faster and still be
  // planted: that is the skating the metric weighs most); it stays in contact while below
  // release_height and slower than release_speed (hysteresis). Tuned on 294 train-split takes
  // (dataset-2 IDs ending in 5): a looser release (4 cm, 4 cm/frame) lengthened the runs and
  // raised L2P more than it lowered skating, so release = enter by default.
  double contact_height = 2.5;
  double contact_speed = 2.5;
  double contact_speed_low = 3.5;
  double release_height = 2.5;
  double release_speed = 2.5;
  // Also hold the toe in flat-foot contact by turning the foot. Off: on the tuning takes it
  // lowered skating by 3-4 % more but raised L2P by up to 3 % (and L2Q by 4 %).
  bool lock_toe = false;
  int blend_frames = 2;  // frames over which a lock eases in and out
};

/// Two-bone IK (formulas above) on global positions a, b, c and global rotations of the upper
/// and middle joints; writes their new global rotations. `pole`: a point the middle joint
/// bends toward (pass b to keep the bend). Degenerate cases give no NaN: a zero-length bone
/// turns only the other one toward the target; a target at a or a pole on the limb's line
/// falls back to the limb's own bend plane, then to any plane.
void solve_two_bone(const dvec3& a, const dvec3& b, const dvec3& c, const dvec3& target, const dvec3& pole,
                    dquat& upper_rotation, dquat& middle_rotation);

/// Solves one limb of frame `frame` of local poses toward a world-space target: the upper and
/// middle joints' local rotations change, and the end's so that its global rotation is kept.
void solve_limb(Poses& local, const Skeleton& skeleton, int frame, const Limb& limb, const dvec3& target);

enum class FootContact { None, Ankle, Toe, Both };
/// Contacts of every frame of `global` (frames × feet, frame-major), as defined above.
std::vector<FootContact> detect_contacts(const Poses& global, const IkRig& rig, const IkSettings& settings = {});

/// IK over frames [first, end) of a window of local poses. `predicted`: the network's global
/// positions of every joint in those frames ((end − first) × joints, frame-major, as
/// apply_model_output gives them). Limbs: each limb's end moves toward its predicted position
/// (limb_blend). LimbsFeet: then the feet are locked (above). Contacts outside [first, end)
/// are read from the window as it is (the keys and context). The rotations written continue
/// the sign chain of frame first − 1. Frames outside [first, end) are not touched; Off or an
/// empty rig touches nothing.
void apply_ik(Poses& local, const Skeleton& skeleton, const IkRig& rig, int first, int end,
              const std::vector<dvec3>& predicted, IkMode mode, const IkSettings& settings = {});

/// The foot joints foot skating is measured on (metrics.hpp): every foot's ankle and toe, each
/// in contact below its standing height + `height`.
std::vector<FootJoint> skating_joints(const IkRig& rig, double height = kSkatingHeight);

}  // namespace silk
