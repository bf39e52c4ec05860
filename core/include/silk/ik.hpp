// Inverse kinematics after the network: two-bone IK for the legs and arms, foot contacts and
// foot locking. Everything here changes only the frames it is given (a gap), and only local
// rotations: bone lengths (local positions) are never touched, so they stay exact.
//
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
// b and c land on b' and c' exactly.
//
// The hint (limb_hinge, apply_ik): the limb's hinge in its upper joint's frame, the mean over
// every frame of the window of gu⁻¹ (b − a) × (c − b) / (l1 l2) (each weighted by its bend and
// sign-aligned with the most bent frame's), turned by the frame's upper global rotation gu. A
// knee or an elbow is a hinge fixed in the upper bone, so the bent frames (the keys and
// context among them) give it where a straight one cannot.
//
// Foot contacts (detect_contacts). A foot joint j (ankle or toe) enters contact in frame f
// when it is low and slow:
//   h_j(f) < settings.contact_height   and   s_j(f) < limit(h_j(f)),
//   limit(h) = contact_speed + (1 − clamp(h / contact_height, 0, 1)) (contact_speed_low − contact_speed),
// with h_j(f) = P_j,y(f) − g_j its height above its standing height g_j (standing_height of
// the clip; the ground is y = 0, Y up, in the clip's units: cm for Bandai Namco and LaFAN1) and s_j(f) its horizontal speed |P_xz(f) − P_xz(f − 1)| (frame 0: that of frame 1).
// It stays in contact while h_j < release_height and s_j < release_speed (hysteresis). The
// foot's contact is Both, Ankle, Toe or None. Contacts are detected on the window after the
// limbs' IK: the keys and context as they are, the gap as predicted.
//
// Foot placement (apply_ik with IkMode::LimbsFeet). Inside the gap each foot is moved
// horizontally by a correction Δ(f) (x, z; its height stays the prediction's) that trades its
// skating against its distance from the prediction. With d_j(t) = P_j,xz(t) − P_j,xz(t − 1)
// the step of joint j (ankle, toe) into frame t and
//   w_j(t) = contact_weight                                  when j touches in frame t,
//            skate_weight (2 − 2^(h_j(t)/skate_height))     when it is lower than skate_height,
//            0                                               in the air,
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
// where it drifts most. E is quadratic, so Δ solves a tridiagonal system (ik.cpp) and is
// smooth: a foot eases into and out of a hold with no pop. A foot is held only while the leg
// reaches it: a touching frame whose ankle + Δ lies further from the hip than the leg reaches
// (bent by 0.1 %, or as bent as the prediction) is released, weighted as a free foot, and Δ
// solved again until no frame is (at most 8 rounds). The ankle is moved to its position + Δ
// by two-bone IK of the leg, which keeps the ankle's global rotation, so the toe moves with
// it; a target still beyond the reach is pulled toward the hip at its height. Frames outside
// the gap are never touched, and only rotations change: bone lengths stay exact.
#pragma once
#include <string>
#include <vector>

#include "silk/clip.hpp"
#include "silk/mapping.hpp"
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

/// The limbs and feet of a skeleton, from its mapping (mapping.hpp): legs thigh → shin → foot
/// and arms upper arm → forearm → hand wherever each joint is the parent of the next (a twist
/// joint between them leaves that limb out), feet their ankle and toe.
struct IkRig {
  std::vector<Limb> limbs;
  std::vector<Foot> feet;
  bool empty() const { return limbs.empty(); }
};
/// The rig of a mapped skeleton; each foot joint's standing height is estimated from `global`
/// (poses of the skeleton, such as a clip's samples): standing_height.
IkRig ik_rig(const Skeleton& skeleton, const BodyMapping& mapping, const Poses& global);

/// The height a joint stands at: the 5th percentile of its height (y) over the poses; on the
/// Bandai Namco takes it gives the ankle's 11.7 cm and the toe's 4.2 cm of their captures.
double standing_height(const Poses& global, int joint);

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
  // planted: that is the skating the measure weighs most); it stays in contact while below
  // release_height and slower than release_speed (hysteresis; release = enter by default).
  double contact_height = 2.5;
  double contact_speed = 3.0;
  double contact_speed_low = 4.0;
  double release_height = 2.5;
  double release_speed = 3.0;
  // Foot placement (above): the weight of a touching joint's speed, that of a low free joint
  // below skate_height (the skating measure's H), the cost of moving the foot away from the
  // prediction (per cm² and frame next to a key) and that of changing the correction from one
  // frame to the next (without it a foot that lands is stopped within a frame: 13 cm/frame²
  // on a test walk whose own feet never exceed 5; with it 8, below the prediction's 9). All
  // values were tuned on 294 train-split takes (dataset-2 IDs ending in 5, never a test take):
  // README, "IK". With the absolute-output model fidelity was 6 and smoothness 1. The
  // interpolation-residual model skates half as much by itself: 6 then moved feet it had
  // placed well (+3.1 % L2P at L = 5) and 1 let a landing foot stop hard (7.7 cm/frame² on
  // the test walk); 16 and 3 give +1.9 % and 6.5, with the feet at the ground truth's skating.
  double contact_weight = 100.0;
  double skate_weight = 1.0;
  double skate_height = kSkatingHeight;
  double fidelity = 16.0;
  double smoothness = 3.0;
};

/// Two-bone IK (formulas above) on global positions a, b, c and global rotations of the upper
/// and middle joints; writes their new global rotations. `hinge`: the hint, a world axis the
/// middle joint's hinge is near (any length; zero: none, the limb's own plane); it decides
/// the bend side of a straight limb, a clearly bent one keeps its own. Degenerate
/// cases give no NaN: a zero-length bone turns only the other one toward the target; a target
/// at a keeps the old direction; a straight limb without a usable hint bends in any plane.
void solve_two_bone(const dvec3& a, const dvec3& b, const dvec3& c, const dvec3& target, const dvec3& hinge,
                    dquat& upper_rotation, dquat& middle_rotation);

/// Solves one limb of frame `frame` of local poses toward a world-space target: the upper and
/// middle joints' local rotations change, and the end's so that its global rotation is kept.
/// `hinge`: the hint in the upper joint's frame (as limb_hinge gives it; zero: none).
void solve_limb(Poses& local, const Skeleton& skeleton, int frame, const Limb& limb, const dvec3& target,
                const dvec3& hinge = dvec3(0.0));

/// The hinge of a limb over the frames of global poses, in its upper joint's frame (the hint,
/// above): a unit vector, or zero when no frame bends the limb.
dvec3 limb_hinge(const Poses& global, const Limb& limb);

enum class FootContact { None, Ankle, Toe, Both };
/// Contacts of every frame of `global` (frames × feet, frame-major), as defined above.
std::vector<FootContact> detect_contacts(const Poses& global, const IkRig& rig, const IkSettings& settings = {});

/// IK over frames [first, end) of a window of local poses. `predicted`: the network's global
/// positions of every joint in those frames ((end − first) × joints, frame-major, as
/// apply_model_output gives them). Limbs: each limb's end moves toward its predicted position
/// (limb_blend). LimbsFeet: then the feet are locked (above). Each limb's hint is limb_hinge
/// of the whole window as given. Contacts outside [first, end) are read from the window as it
/// is (the keys and context). The rotations written continue
/// the sign chain of frame first − 1. Frames outside [first, end) are not touched; Off or an
/// empty rig touches nothing.
void apply_ik(Poses& local, const Skeleton& skeleton, const IkRig& rig, int first, int end,
              const std::vector<dvec3>& predicted, IkMode mode, const IkSettings& settings = {});

/// The foot joints foot skating is measured on (metrics.hpp): every foot's ankle and toe, each
/// in contact below its standing height + `height`.
std::vector<FootJoint> skating_joints(const IkRig& rig, double height = kSkatingHeight);

}  // namespace silk
