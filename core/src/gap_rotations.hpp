// A gap's rotations decoded once: the bridges of decode_gap measure the rows' rotations and the
// reconstruction writes them, so the bridges leave them decoded for it. Not public API.
#pragma once
#include <vector>

#include "rotation_batch.hpp"
#include "silk/features.hpp"

namespace silk {

/// mat_from_6d of every joint's path through a gap of M rows: joint j's row i (0: the start
/// key, 1..M: the gap, M + 1: the target) at entry j (M + 2) + i, kept equal to it as the
/// bridges rewrite rows. `missing` is −1 while nothing is decoded.
struct GapRotations {
  MatrixBatch matrices;
  int missing = -1;
};

/// decode_gap and bridge_unsure_rows (features.hpp), the rows' rotations left in `decoded`
/// (the absolute mode, which bridges nothing, leaves it empty).
std::vector<double> decode_gap(const float* missing_rows, const std::vector<double>& statics,
                               const FeatureLayout& layout, const WindowShape& shape, const FeatureStats& stats,
                               OutputMode mode, GapRotations& decoded);
void bridge_unsure_rows(std::vector<double>& rows, const std::vector<double>& statics, const FeatureLayout& layout,
                        const WindowShape& shape, GapRotations& decoded);

/// reconstruct_into (features.hpp) of a gap's `count` rows whose rotations `decoded` holds
/// (decoded here when it holds none, or those of another gap).
void reconstruct_into(Poses& local, int first, const double* static_rows, int count, const Skeleton& skeleton,
                      const SkeletonProfile& profile, const Trajectory& reference, const GapRotations& decoded);

}  // namespace silk
