// Editing a clip the way an animator does between in-betweens: a frame's pose, one joint turned,
// a rigid move of frames on the ground, a hand or a foot put somewhere else, two takes joined by
// a transition.
// Each changes local poses only; SILK then fills the gaps around what was edited.
#pragma once
#include <memory>
#include <vector>

#include "silk/clip.hpp"
#include "silk/mapping.hpp"
#include "silk/retarget.hpp"

namespace silk {

/// How far from unit length a given rotation may be: closer ones are normalised, others refused.
constexpr double kUnitTolerance = 1e-3;

/// Replaces the local pose of `frame` (one rotation and one position per joint). Throws
/// silk::Error for a frame outside the clip, a non-finite value, a rotation further than
/// kUnitTolerance from unit length, or a position or a turn that a joint without position or
/// rotation channels cannot hold.
void set_pose(Clip& clip, int frame, const std::vector<dquat>& rotations, const std::vector<dvec3>& positions);

/// Turns `joint` of `frame` by `turn`, a rotation in the world (a gizmo's): its global rotation
/// becomes turn · its old one, what hangs below it follows, every other joint stays. Throws
/// silk::Error for a frame or joint outside the clip, a turn not within kUnitTolerance of unit
/// length (closer: normalised), or a turn of a joint without rotation channels.
void turn_joint(Clip& clip, int frame, int joint, const dquat& turn);

/// Moves frames [first, last] as one rigid motion on the ground: turned by `yaw` radians about
/// the vertical line through `pivot` (`up`: the clip's up axis), then shifted by `shift` (its
/// vertical part is ignored). Only the root joints change. Throws when a root lacks the
/// position or rotation channels the move needs.
void move_frames(Clip& clip, int first, int last, const dvec3& up, const dvec3& pivot, double yaw, const dvec3& shift);

enum class LimbEnd { LeftHand, RightHand, LeftFoot, RightFoot };
std::string to_string(LimbEnd end);            // "left hand", ...
LimbEnd parse_limb_end(const std::string& text);  // throws silk::Error naming the choices

/// Puts a hand or a foot of `frame` at `target` (world) by two-bone IK of its limb: the
/// upper and middle joints turn in the limb's usual bend plane, the hand or foot keeps its
/// global rotation; a target out of reach straightens the limb toward it. Throws when the
/// limb is not a chain of two bones in the mapping (a twist joint between its parts).
void reach(Clip& clip, const BodyMapping& mapping, int frame, LimbEnd end, const dvec3& target);

/// The clip at another frame time: each new frame is the old motion at its time (rotations
/// slerped, positions blended between the two frames around it), up to the last frame's time.
Clip resample(const Clip& clip, double frame_time);

/// Two takes as one clip: `a`, `transition` frames to in-between, then `b` turned and moved on
/// the ground so that it starts facing where `a` ends facing, where `a`'s hips would be after
/// the transition at their speed over `a`'s last frames (standing still: where they stand).
/// `b` is resampled to `a`'s frame rate (unless they agree within 0.01 %: BVH files print 1/30
/// to different digits), and when its skeleton is another (joint names and
/// parents) it is retargeted onto `a`'s through `rig`, the model's (null: refused).
struct JoinedClips {
  Clip clip;
  int transition_start = 0;   // the transition's first frame: a's frame count
  int transition_frames = 0;
  std::vector<int> keys;      // every frame of a and of b: in-betweening them fills the transition
};
JoinedClips join_clips(const Clip& a, const BodyMapping& a_mapping, const Clip& b, const BodyMapping& b_mapping,
                       int transition, std::shared_ptr<const ModelRig> rig = nullptr);

}  // namespace silk
