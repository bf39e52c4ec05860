// Inverse kinematics after the network: two-bone IK for the legs and arms, foot contacts and
// foot placement against skating. It changes only the frames it is given (a gap), and only local
// rotations, so bone lengths stay exact. The formulas are in ik.cpp; the settings, docs/ik.md.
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
/// The setting silk inbetween, the npm package and InbetweenOptions use unless told otherwise.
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

/// The height a joint stands at: the 5th percentile of its height (y) over the poses.
double standing_height(const Poses& global, int joint);

/// The IK's parameters, in the clip's units (cm, and cm/frame at 30 fps, for Bandai Namco).
/// What each does and how its value was chosen: docs/ik.md.
struct IkSettings {
  // Each limb's end moves this far from its FK position toward the network's predicted one.
  double limb_blend = 0.25;
  // Foot contacts (foot_touches): a foot joint touches below contact_height above its
  // standing height and slower than contact_speed (contact_speed_low at the standing height),
  // each threshold softened over ± contact_softness of itself.
  double contact_height = 2.5;
  double contact_speed = 3.0;
  double contact_speed_low = 4.0;
  double contact_softness = 0.5;
  // Foot placement: the weights of a touching joint's speed and of a low free joint's (below
  // skate_height), of the distance from the prediction and of a change of the correction.
  double contact_weight = 100.0;
  double skate_weight = 1.0;
  double skate_height = kSkatingHeight;
  double fidelity = 16.0;
  double smoothness = 3.0;
};

/// Two-bone IK of the chain a → b → c toward `target`: turns the upper and middle joints' global
/// rotations, changing only the limb's swing. `hinge` (a world axis, zero for none) sets the bend
/// side of a nearly straight limb; degenerate limbs give no NaN.
void solve_two_bone(const dvec3& a, const dvec3& b, const dvec3& c, const dvec3& target, const dvec3& hinge,
                    dquat& upper_rotation, dquat& middle_rotation);

/// Solves one limb of a frame of local poses toward a world-space target; the end keeps its global
/// rotation. `hinge`: the hint in the upper joint's frame (as limb_hinge gives it; zero: none).
void solve_limb(Poses& local, const Skeleton& skeleton, int frame, const Limb& limb, const dvec3& target,
                const dvec3& hinge = dvec3(0.0));

/// The hinge of a limb over the frames of local poses, in its upper joint's frame: a unit
/// vector, or zero when no frame bends the limb.
dvec3 limb_hinge(const Poses& local, const Limb& limb);

/// How surely each joint of a foot touches the ground in a frame: 0 (in the air or moving) to 1.
struct FootTouch {
  double ankle = 0.0, toe = 0.0;
};
/// The touches of every frame of `global` (frames × feet, frame-major): low and slow, each
/// threshold a smooth ramp, so a touch changes little when the motion does.
std::vector<FootTouch> foot_touches(const Poses& global, const IkRig& rig, const IkSettings& settings = {});

/// IK over frames [first, end) of a window of local poses, toward `predicted`, the network's
/// global positions of every joint there ((end − first) × joints, frame-major). Limbs reach;
/// LimbsFeet also places the feet. No other frame is touched; Off or an empty rig touches none.
void apply_ik(Poses& local, const Skeleton& skeleton, const IkRig& rig, int first, int end,
              const std::vector<dvec3>& predicted, IkMode mode, const IkSettings& settings = {});

/// The foot joints foot skating is measured on (metrics.hpp): every foot's ankle and toe, each
/// in contact below its standing height + `height`.
std::vector<FootJoint> skating_joints(const IkRig& rig, double height = kSkatingHeight);

}  // namespace silk
