// SILK's root-space features (the paper's §3.1) and the reconstruction of poses from the
// network's output rows; layout, velocity and output modes in docs/features.md.
//
// A static row (9J + 4) is one frame in root space: root x, z, cos θ, sin θ, then every joint's
// position (3J) and 6D rotation (6J). An input token (18J + 8) is a static row and its velocity;
// an output row is a static row.
#pragma once
#include <string>
#include <vector>

#include "silk/clip.hpp"
#include "silk/profile.hpp"

namespace silk {

struct MirrorRig;

enum class VelocityMode { Paper, Causal };
std::string to_string(VelocityMode mode);
VelocityMode parse_velocity_mode(const std::string& text);  // "paper" | "causal"

/// What the network's output rows for the missing frames mean: the frame's normalised static
/// row (absolute, the paper's) or its normalised difference to the gap's linear blend
/// (interpolation-residual, interpolated_gap). The input tokens are the same in both.
enum class OutputMode { Absolute, InterpolationResidual };
std::string to_string(OutputMode mode);
OutputMode parse_output_mode(const std::string& text);  // "absolute" | "interpolation-residual"

struct FeatureLayout {
  int joints = 0;
  int static_size() const { return 9 * joints + 4; }
  int input_size() const { return 18 * joints + 8; }
  int output_size() const { return static_size(); }
  int position_of(int joint) const { return 4 + 3 * joint; }  // joint's x, y, z in a static row
};

/// Where a window's root features are measured from: a ground position and a yaw.
struct Trajectory {
  double x = 0.0, z = 0.0;  // hips projected on the ground
  double yaw = 0.0;         // radians, R_y(yaw) e_x = forward
};

/// The trajectory joint of `frame` in world coordinates.
Trajectory trajectory(const Poses& global, int frame, const SkeletonProfile& profile);

/// Static features of frames [first, first + count) of `global`, relative to `reference`:
/// count rows of layout.static_size() numbers.
std::vector<double> static_features(const Poses& global, int first, int count,
                                    const SkeletonProfile& profile, const Trajectory& reference);

/// The context frames before each gap: 10, the paper's (§4) and every benchmark's. A model file
/// records its own; this is the default of the trainer and of what reads older files.
constexpr int kPaperContext = 10;

/// A window of C context frames, M missing frames and 1 target: C + M + 1 tokens, built from
/// C + M + 2 frames (the last one feeds only the target's velocity).
struct WindowShape {
  int context = kPaperContext;
  int missing = 0;
  int tokens() const { return context + missing + 1; }
  int frames() const { return context + missing + 2; }
  int target() const { return context + missing; }
};

/// Input features of every token with every frame known (for statistics and training): rows
/// of layout.input_size() numbers. `statics` holds shape.frames() static rows.
std::vector<double> input_features(const std::vector<double>& statics, const FeatureLayout& layout,
                                   const WindowShape& shape, VelocityMode mode);

/// z-score statistics of the input and output features. std is epsilon-guarded: a feature
/// whose std is below kMinStd is stored as kMinStd (the hips' own root-space x and z are
/// identically 0, LaFAN1's toes never move). normalised_input reads such an input as its mean:
/// the training never showed the network another value.
struct FeatureStats {
  static constexpr double kMinStd = 1e-3;
  std::vector<double> input_mean, input_std, output_mean, output_std;
};

/// Accumulates feature statistics over many windows (population std, double precision).
class FeatureStatsAccumulator {
 public:
  explicit FeatureStatsAccumulator(const FeatureLayout& layout);
  /// Adds `rows` input rows and the matching output (static) rows.
  void add(const double* inputs, const double* outputs, int rows);
  FeatureStats finish() const;

 private:
  FeatureLayout layout_;
  long long count_ = 0;
  std::vector<double> in_sum_, in_sq_, out_sum_, out_sq_;
};

/// The network's input: normalised input features, missing tokens all zero (in normalised
/// space). tokens() rows of layout.input_size() floats.
std::vector<float> normalised_input(const std::vector<double>& statics, const FeatureLayout& layout,
                                    const WindowShape& shape, VelocityMode mode,
                                    const FeatureStats& stats);
/// The gap's linear blend of static rows: shape.missing rows, missing frame C + i getting
/// s_{C−1} + w (s_T − s_{C−1}) with w = (i + 1) / (M + 1). Reads only rows C − 1 and T of
/// `statics` (the window's rows, features.hpp's reference), so the gap may hold anything.
std::vector<double> interpolated_gap(const std::vector<double>& statics, const FeatureLayout& layout,
                                     const WindowShape& shape);

/// The training target: the normalised static features of every token, the missing ones
/// as `mode` says (for interpolation-residual: (s − blend) / std; the known tokens are the
/// same in both modes).
std::vector<float> normalised_output(const std::vector<double>& statics, const FeatureLayout& layout,
                                     const WindowShape& shape, const FeatureStats& stats,
                                     OutputMode mode = OutputMode::Absolute);
/// Undoes the output normalisation of `rows` rows (absolute mode).
std::vector<double> denormalise_output(const float* rows, int count, const FeatureLayout& layout,
                                       const FeatureStats& stats);
/// The missing frames' static rows from the network's output rows for them (shape.missing
/// rows of 9J + 4 floats): the inverse of normalised_output. `statics` are the window's rows;
/// the residual mode reads rows C − 1 and T of them, the absolute mode nothing.
/// Unsure rotations are bridged (bridge_unsure_rows).
std::vector<double> decode_gap(const float* missing_rows, const std::vector<double>& statics,
                               const FeatureLayout& layout, const WindowShape& shape,
                               const FeatureStats& stats, OutputMode mode);

/// Where a gap's rows (shape.missing, decoded) are unsure, a rotation or the root's turn
/// collapsing toward zero, bridges them from the sure rows or keys around them, so that no
/// joint flips in a frame (docs/features.md, "Rotations near degenerate"). `statics`: the
/// window's rows, of which the start key's and the target's are read.
void bridge_unsure_rows(std::vector<double>& rows, const std::vector<double>& statics, const FeatureLayout& layout,
                        const WindowShape& shape);

/// Static rows of a window mirrored (mirror.hpp) into those of the mirrored window, in place:
/// the reference faces +X in both, so the reflection is z → −z, and joint s(j) takes joint j's
/// position P p and rotation P G Q_j (each 6D made a rotation first). Twice gives the rows back.
void mirror_static_rows(double* rows, int count, const FeatureLayout& layout, const MirrorRig& rig);

/// The mean of two windows' rows of one gap, into `a`: positions and the root's (x, z, cos θ,
/// sin θ) by their mean, each rotation the turn halfway between the two, its 6D scaled so that
/// |c1 × c2| is the rows' mean |c1 × c2| times cos²(θ/2), θ the angle between them: where the
/// two disagree the row reads as unsure, and bridge_unsure_rows treats it as it treats a
/// network's unsure output.
void average_rows(std::vector<double>& a, const std::vector<double>& b, const FeatureLayout& layout);

/// Static rows (denormalised, relative to `reference`) back to local poses: every joint's
/// rotation and the hip's position from the rows, every other local position from `offsets`
/// (one per joint).
Poses reconstruct(const double* static_rows, int count, const Skeleton& skeleton,
                  const SkeletonProfile& profile, const Trajectory& reference,
                  const std::vector<dvec3>& offsets);

/// reconstruct() of `count` rows into frames [first, first + count) of `local`, in place, each
/// frame's own local positions its offsets: the rotations and the hip's position are written,
/// every other position stays. The same numbers as reconstruct's, without a Poses per frame.
void reconstruct_into(Poses& local, int first, const double* static_rows, int count, const Skeleton& skeleton,
                      const SkeletonProfile& profile, const Trajectory& reference);

/// The global joint positions that static rows (denormalised, relative to `reference`) hold
/// themselves: count × joints, frame-major, each root placed as reconstruct places it.
std::vector<dvec3> row_positions(const double* static_rows, int count, int joints, const Trajectory& reference);

}  // namespace silk
