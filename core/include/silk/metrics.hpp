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

}  // namespace silk
