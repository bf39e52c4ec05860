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
// Foot contacts (detect_contacts). A foot joint j (ankle or toe) touches the ground in frame
// f when it is low and slow:
//   h_j(f) < g_j + settings.contact_height   and   s_j(f) < settings.contact_speed,
// with g_j the joint's height standing on the ground (the profile's foot_ground_heights; the
// ground is y = 0, Y up, in the clip's units: cm for Bandai Namco and LaFAN1) and s_j(f) its
// horizontal speed |P_xz(f) − P_xz(f − 1)| (frame 0: |P_xz(1) − P_xz(0)|). A foot's contact is
// the slower of its ankle and toe when both touch (the heel at heel strike, the toe at
// push-off), else the one that touches, else none.
//
// Foot locking (apply_ik with IkMode::LimbsFeet). Inside the gap, each maximal run of frames
// in which a foot touches with the same joint j holds that joint at one ground position (x, z;
// its height stays the prediction's: holding the height too makes a nearly straight stance leg
// swing its knee, and cost 3 % of L2P at L = 5 for nothing foot skating measures):
//   - a run that continues a contact of the frame before it (the last context frame, or the
//     other joint of the same foot) holds j where that frame put it (after its own locking);
//   - a run that reaches the target while the target's foot touches holds j where the target
//     has it (both: the lock moves linearly from the first to the second, a rare case);
//   - any other run holds j at the mean of its positions over the run (the least change to
//     the prediction; the easing below takes the foot there).
// The correction Δ(f) = lock − P_j(f) (its y set to 0) moves the ankle's IK target; frames outside runs but
// within settings.blend_frames of one take w(k) Δ of the nearest frame of the run, with
// w(k) = smoothstep(1 − k / (blend_frames + 1)) at k frames from it (weights summing past 1
// are normalised), so the foot eases in and out of the lock and nothing pops at a boundary.
// The leg is then solved by two-bone IK toward ankle + Δ; with the ankle's global rotation
// kept, the whole foot moves by Δ and the locked joint stays put.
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
  // Contact detection (above): height above the joint's standing height, and speed, in the
  // clip's units per frame (cm/frame at 30 fps for Bandai Namco).
  double contact_height = 2.5;
  double contact_speed = 2.5;
  int blend_frames = 4;  // frames over which a lock eases in and out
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

enum class FootContact { None, Ankle, Toe };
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
