// The LaFAN1 benchmark metrics (facts §2.2, §2.5), in double precision.
//
// Each metric takes the ground truth and the prediction of S windows of L transition frames,
// as global poses with frames = S · L (window-major).
#pragma once
#include <vector>

#include "silk/clip.hpp"

namespace silk {

/// Mean over frames of the Euclidean distance between the 4J-vectors of global quaternions.
double l2q(const Poses& truth, const Poses& prediction);

/// Mean over frames of ‖(p̂ − p) ⊘ σ‖₂ over the 3J-vector of global positions, σ one std per
/// joint coordinate (the statistics of the benchmark's training windows).
double l2p(const Poses& truth, const Poses& prediction, const std::vector<dvec3>& std);

/// RMIB's fast_npss: per window and quaternion dimension, the real part of the length-L DFT,
/// its power normalised and accumulated; the L1 distance of the cumulative spectra; one
/// average over all (window, dimension) pairs weighted by the truth's total power.
double npss(const Poses& truth, const Poses& prediction, int window_length);

/// Sign fix for predicted global quaternions of one window (facts §2.5-3): for each joint, the
/// continuity chain that starts from `reference` (the truth's global rotations at the last
/// context frame, one per joint) and runs over the predicted frames.
void align_signs(Poses& prediction, const std::vector<dquat>& reference);

/// A foot joint whose skating is measured, and the height (y, ground y = 0) below which it
/// counts as touching the ground.
struct FootJoint {
  int joint = -1;
  double contact_height = 0.0;
};
/// The contact margin of foot skating: a joint touches below its standing height + 2.5 (cm),
/// the H = 2.5 cm of Zhang et al. 2018 (MANN) used by the in-betweening literature.
constexpr double kSkatingHeight = 2.5;

/// Foot skating: the mean horizontal speed of the foot joints over the (joint, frame) pairs in
/// which they touch the ground, in units per frame (cm/frame for Bandai Namco and LaFAN1):
///   FS = Σ_{j,t: h_j(t) < H_j} |P_j,xz(t) − P_j,xz(t − 1)|  /  #{j,t: h_j(t) < H_j},
/// unweighted (no (2 − 2^{h/H}) factor). `global` holds S windows of `window_length` frames
/// (window-major); a window's first frame only gives the speed of its second (the benchmark
/// passes the last context frame there, so a jump into the gap counts). 0 when no joint ever
/// touches. Throws silk::Error for a window_length < 2 or frames not a multiple of it.
double foot_skating(const Poses& global, int window_length, const std::vector<FootJoint>& feet);

/// Bone-length error: the largest | |P_j − P_p(j)| − |o_j| | over frames and joints j with a
/// parent, o_j from `offsets` (one local position per joint, the skeleton's bone), skipping the
/// joints whose local position moves (`moving`: the root path to the hip). 0 for any pose FK
/// built from those offsets, IK-corrected or not; it catches a reconstruction that stretches.
double bone_length_error(const Poses& global, const std::vector<int>& parents, const std::vector<dvec3>& offsets,
                         const std::vector<bool>& moving);

}  // namespace silk
