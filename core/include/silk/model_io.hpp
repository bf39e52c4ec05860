// The bridge between a window of local poses and the network: tokens in, poses out.
//
// A window holds shape.frames() = C + M + 2 frames of local poses: C context frames, M missing
// frames, the target and the frame after it (that last one feeds only the target's velocity).
// Its reference frame is the trajectory joint of the last context frame (features.hpp), so
// everything here depends only on the window itself, wherever it stands in a clip or a world.
// The trainer (through the Python extension), the benchmark and the in-betweening pipeline
// all go through these functions, so they cannot disagree on a token.
//
// Which frames are read. Causal mode reads frames [0, C), the target and the frame after it;
// the missing frames may hold anything, NaN included. Paper mode also reads frame C (the
// start key's forward velocity is s_C − s_{C−1}, the paper's literal reading), so it can only
// be used where the ground truth of the first missing frame exists: training and evaluation
// on recorded motion. model_input refuses a paper-mode window whose frame C is not finite.
#pragma once
#include <vector>

#include "silk/clip.hpp"
#include "silk/features.hpp"
#include "silk/profile.hpp"

namespace silk {

/// The window's reference: the trajectory joint of frame shape.context − 1, from FK of that
/// frame alone.
Trajectory window_reference(const Poses& local, const Skeleton& skeleton,
                            const SkeletonProfile& profile, const WindowShape& shape);

/// Static features of frames [0, shape.frames()) of the window, relative to its reference:
/// shape.frames() rows of 9J + 4. Frames past shape.frames() are ignored; a non-finite frame
/// gives non-finite rows and nothing else.
std::vector<double> window_statics(const Poses& local, const Skeleton& skeleton,
                                   const SkeletonProfile& profile, const WindowShape& shape);

/// What model_input measures on a window that apply_model_output needs again: the window's
/// reference and its static rows (shape.frames() rows of 9J + 4; those of the frames the
/// tokens read, the start key and the target among them, the others NaN).
struct WindowFeatures {
  Trajectory reference;
  std::vector<double> statics;
};

/// The network's input for the window: shape.tokens() rows of 18J + 8 floats, normalised,
/// missing tokens zero (normalised_input of window_statics). Throws silk::Error when a frame
/// it reads (see above) is not finite; in paper mode frame C is one of them. `measured`
/// (optional) gets the reference and the static rows it computed.
std::vector<float> model_input(const Poses& local_window, const Skeleton& skeleton,
                               const SkeletonProfile& profile, const WindowShape& shape,
                               VelocityMode mode, const FeatureStats& stats, WindowFeatures* measured = nullptr);

/// Writes the network's output (shape.tokens() rows of 9J + 4, meant as `mode` says) into the
/// missing frames [C, C + M): every local rotation and the hip's local position; frames outside
/// the gap are untouched. `predicted_positions` (optional) gets the network's own global joint
/// positions of those frames (M × J, frame-major: what the IK reaches for). `measured`
/// (optional): model_input's of this window, whose frames outside the gap have not changed
/// since; the same result, without measuring them again.
void apply_model_output(Poses& local_window, const Skeleton& skeleton,
                        const SkeletonProfile& profile, const WindowShape& shape,
                        const float* output_rows, const FeatureStats& stats, OutputMode mode,
                        std::vector<dvec3>* predicted_positions = nullptr,
                        const WindowFeatures* measured = nullptr);

/// apply_model_output with mirror averaging: `output_rows` are the network's output for the
/// window, `mirrored_output_rows` its output for `mirrored_window` (mirror_poses of it with
/// `rig`); `measured` and `mirrored_measured` are model_input's of the two. The mirrored gap
/// is mirrored back (mirror_static_rows), the two averaged (average_rows) and what they
/// disagree on bridged as an unsure output is (bridge_unsure_rows), then written as
/// apply_model_output writes.
void apply_mirrored_model_output(Poses& local_window, const Poses& mirrored_window, const Skeleton& skeleton,
                                 const SkeletonProfile& profile, const WindowShape& shape, const float* output_rows,
                                 const float* mirrored_output_rows, const FeatureStats& stats, OutputMode mode,
                                 const MirrorRig& rig, const WindowFeatures& measured,
                                 const WindowFeatures& mirrored_measured,
                                 std::vector<dvec3>* predicted_positions = nullptr);

/// How far to lower the window's body so that it stands where the network learnt bodies stand:
/// its lowest joint of the hip and below over the frames the tokens read ([0, C), the target and
/// the frame after it), `floor` (SilkModel::floor_height) the training motion's. 0 while that
/// joint is within kFloorClearance of `floor`; from there the body is brought down, onto
/// `floor` once it stands another kFloorClearance higher (continuous: keys moved a little move
/// the in-between a little). A character on a box, a platform or a climbing frame is then
/// in-betweened as on the floor (InbetweenSteps lowers it and raises the result back): the
/// network's positions are heights above the world's floor (features.hpp), and no training
/// window stands that high.
double window_lift(const Poses& local, const Skeleton& skeleton, const SkeletonProfile& profile,
                   const WindowShape& shape, double floor);
/// The same from model_input's `measured` features of the window, whose rows hold every joint's
/// height as it stands (no FK).
double window_lift(const WindowFeatures& measured, const Skeleton& skeleton, const SkeletonProfile& profile,
                   const WindowShape& shape, double floor);
/// Model units (cm). Some joint of a standing, walking or running body comes lower within a
/// third of a second: on every window of the Bandai Namco takes, one is within 2.5 cm of the
/// standing toe (4.2 cm).
constexpr double kFloorClearance = 4.0;

/// Re-expresses `count` static rows relative to the trajectory of row `reference_row`, in
/// place: the same numbers window_statics gives a window whose last context frame is that
/// row. Only the root's four numbers change; the joints are in root space already. A training
/// window cropped at a random start inside a longer window is re-referenced this way.
void rebase_statics(double* rows, int count, const FeatureLayout& layout, int reference_row);

/// Adds one fully known window (shape.frames() static rows) to feature statistics: the input
/// features of all its tokens, missing ones included, and the static rows of those tokens.
void accumulate_window(FeatureStatsAccumulator& stats, const std::vector<double>& statics,
                       const FeatureLayout& layout, const WindowShape& shape, VelocityMode mode);

}  // namespace silk
