// The benchmark metrics (docs/benchmarks.md): RMIB's L2Q, L2P and NPSS, foot skating, key
// acceleration, rotation step and bone-length error, in double precision.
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

/// Sign fix for predicted global quaternions of one window: for each joint, the continuity
/// chain from `reference` (the truth's global rotations at the last context frame, one per
/// joint) over the predicted frames.
void align_signs(Poses& prediction, const std::vector<dquat>& reference);

/// A foot joint whose skating is measured: its standing height `ground` (y, ground y = 0) and
/// the contact margin H above it.
struct FootJoint {
  int joint = -1;
  double ground = 0.0;
  double margin = 2.5;
};
/// The contact margin of foot skating: H = 2.5 cm of Zhang et al. 2018 (MANN), the value the
/// in-betweening literature uses with it.
constexpr double kSkatingHeight = 2.5;

/// The weight of a foot joint's speed at height h above its standing height: 2 − 2^(h/H) for
/// h < H (1 on the ground, up to 2 below it), 0 at or above H. foot_skating weighs by it, and
/// the IK's foot placement minimises the same weighted speed.
double skating_weight(double h, double margin);

/// Foot skating (Zhang et al. 2018, MANN): the mean over every foot joint and frame but each
/// window's first of its horizontal speed weighted by skating_weight, in units per frame; 0
/// without feet. `global` holds S windows of `window_length` >= 2 frames (window-major).
double foot_skating(const Poses& global, int window_length, const std::vector<FootJoint>& feet);

/// The largest joint acceleration at `frame`, max_j |P_j(f + 1) − 2 P_j(f) + P_j(f − 1)|
/// (units/frame²): the benchmark's KA at a key. Throws silk::Error when frame ± 1 is outside.
double key_acceleration(const Poses& global, int frame);

/// The largest angle (degrees) of L_j(f)⁻¹ L_j(f + 1) over every joint's LOCAL rotation and
/// every transition first <= f < last: the benchmark's RS of one window. Throws silk::Error
/// unless 0 <= first <= last < frames.
double rotation_step(const Poses& local, int first, int last);

/// The largest | |P_j − P_p(j)| − |o_j| | over frames and joints with a parent, o_j from
/// `offsets`, skipping the joints marked `moving` (the root path to the hip): 0 for any pose
/// built by FK from those offsets, so it catches a reconstruction that stretches a bone.
double bone_length_error(const Poses& global, const std::vector<int>& parents, const std::vector<dvec3>& offsets,
                         const std::vector<bool>& moving);

}  // namespace silk
