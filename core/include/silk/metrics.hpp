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

/// Foot skating as Zhang et al. 2018 ("Mode-adaptive neural networks for quadruped motion
/// control") define it and later in-betweening papers use it: per foot joint j and frame t,
///   s_j(t) = v_j(t) (2 − 2^(h_j(t)/H))   if h_j(t) < H,   0 otherwise,
/// with v_j(t) = |P_j,xz(t) − P_j,xz(t − 1)| the horizontal speed, h_j(t) = P_j,y(t) − ground_j
/// the height above the joint's standing height and H its margin: a foot on the ground
/// (h = 0) counts with its full speed, one H above it not at all, a foot below its standing
/// height a little more than its speed (up to 2×). FS is the plain mean of s_j(t) over every
/// (foot joint, frame) pair of every window, frames in the air included (they count 0):
///   FS = Σ_{w,t,j} s_j(t) / (S (window_length − 1) #feet),
/// in units per frame (cm/frame for Bandai Namco and LaFAN1). Two choices of ours: h is
/// measured from each joint's standing height (the profile's foot_ground_heights; the
/// literature's clips put the toe there at about y = 0, ours the ankle several cm up), and the
/// mean runs over all pairs (not over the touching ones only), so FS also falls when feet are
/// on the ground less often. `global` holds S windows of `window_length` frames
/// (window-major); a window's first frame only gives the speed of its second (the benchmark
/// passes the last context frame there, so a jump into the gap counts). 0 without feet.
/// Throws silk::Error for a window_length < 2 or frames not a multiple of it.
double foot_skating(const Poses& global, int window_length, const std::vector<FootJoint>& feet);

/// The largest joint acceleration at `frame`: max_j |P_j(f + 1) − 2 P_j(f) + P_j(f − 1)|
/// (units/frame²). The benchmark's KA is its mean over the two keys of every window, the last
/// context frame and the target: each key's acceleration involves one in-between frame, so
/// a jump into or out of the gap (a pop at the key) shows there while L2P, L2Q and NPSS, which
/// read the gap alone, do not see it. Throws silk::Error when frame ± 1 is outside the poses.
double key_acceleration(const Poses& global, int frame);

/// The largest rotation step of frames [first, last]: over every joint j and transition
/// f → f + 1 with first <= f < last, the angle in degrees of L_j(f)⁻¹ L_j(f + 1) for the
/// LOCAL rotations L, 2 acos |w| (a quaternion and its negation are one rotation, so a sign
/// flip is no step). The benchmark's RS is its mean over windows of [last context frame,
/// target]: a joint that spins in one frame (a pop, such as a limb whose IK flips its bend
/// plane) shows there, however briefly, while the position metrics barely see a twist of a
/// bone about itself. Throws silk::Error unless 0 <= first <= last < frames.
double rotation_step(const Poses& local, int first, int last);

/// Bone-length error: the largest | |P_j − P_p(j)| − |o_j| | over frames and joints j with a
/// parent, o_j from `offsets` (one local position per joint, the skeleton's bone), skipping the
/// joints whose local position moves (`moving`: the root path to the hip). 0 for any pose FK
/// built from those offsets, IK-corrected or not; it catches a reconstruction that stretches.
double bone_length_error(const Poses& global, const std::vector<int>& parents, const std::vector<dvec3>& offsets,
                         const std::vector<bool>& moving);

}  // namespace silk
