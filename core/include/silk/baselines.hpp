// The two baselines of the LaFAN1 benchmark (RMIB's benchmark_interpolation), on local poses.
#pragma once
#include "silk/clip.hpp"

namespace silk {

/// Fills frames (last_known, target) with a copy of frame last_known: every joint's local
/// rotation and the hip's local position.
void fill_zero_velocity(Poses& local, int hip, int last_known, int target);

/// Fills frames (last_known, target): the hip's local position by LERP and every joint's
/// local rotation by slerp_shorter_arc, with weights k / (L + 1) for k = 1..L computed in
/// float32 as the official code does (L = target − last_known − 1).
void fill_interpolation(Poses& local, int hip, int last_known, int target);

}  // namespace silk
