// Forward kinematics and its inverse (the global -> local step the SILK paper calls "IK").
//
// With p(j) the parent of joint j: G_j = G_p(j) · L_j and P_j = P_p(j) + G_p(j) · o_j, where
// o_j is the joint's local position; the root's global transform is its local one.
#pragma once
#include "silk/clip.hpp"

namespace silk {

/// Global poses of every frame.
Poses forward_kinematics(const Skeleton& skeleton, const Poses& local);

/// Frames [first, end) of `global` (poses of as many frames and joints) computed from those of
/// `local`, bit for bit as forward_kinematics computes them: the frames a step reads.
void forward_kinematics_frames(const Skeleton& skeleton, const Poses& local, int first, int end, Poses& global);

/// The joints of the subtrees below `roots` (the roots among them), parents before children.
std::vector<int> subtree_joints(const Skeleton& skeleton, const std::vector<int>& roots);

/// Global poses of at most `most` evenly spaced frames of the clip (its first and last among
/// them): what the mapping, the retargeting and the IK measure a clip's skeleton on.
Poses sampled_global(const Clip& clip, int most);

/// Local poses from global ones: L_j = G_p(j)⁻¹ G_j, o_j = G_p(j)⁻¹ (P_j − P_p(j)).
Poses global_to_local(const Skeleton& skeleton, const Poses& global);

/// Applies the sign chain (make_continuous) to every joint's local rotations over the
/// frames, as LaFAN1 does once per whole file before windowing.
void make_rotations_continuous(Poses& local);

}  // namespace silk
