// Windows of local poses to network tokens and back (model_io.hpp).
#include "silk/model_io.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "common.hpp"
#include "gap_rotations.hpp"
#include "silk/error.hpp"
#include "silk/kinematics.hpp"
#include "silk/rotation.hpp"

namespace silk {
namespace {

void check_window(const Poses& local, const Skeleton& skeleton, const WindowShape& shape) {
  require(shape.context >= 1 && shape.missing >= 0,
          "a window needs at least one context frame and no negative number of missing frames");
  require(local.joints == skeleton.size(), [&] {
    return "the window has " + std::to_string(local.joints) + " joints, its skeleton " + std::to_string(skeleton.size());
  });
  require(local.frames >= shape.frames(), [&] {
    return "a window of " + std::to_string(shape.context) + " context, " + std::to_string(shape.missing) +
           " missing frames and a target needs " + std::to_string(shape.frames()) +
           " frames (the last one for the target's velocity), got " + std::to_string(local.frames);
  });
}

// The static rows of the window's `frames` (increasing) relative to `reference`, in an array
// of all the window's rows whose others are NaN. FK and the features work frame by frame, so
// each row is, to the bit, the one the whole window's features hold, at the cost of the rows
// asked for: a gap of 30 frames is read through 2 of the window's 42.
// With find_reference, the reference is found from the same FK, that of the picked frame
// C − 1 (which `frames` must hold; window_reference's, to the bit), and written there.
std::vector<double> statics_of(const Poses& local, const Skeleton& skeleton, const SkeletonProfile& profile,
                               const WindowShape& shape, const std::vector<int>& frames, Trajectory& reference,
                               bool find_reference = false) {
  const int J = local.joints, S = FeatureLayout{J}.static_size();
  Poses picked(static_cast<int>(frames.size()), J);
  int last_context = -1;
  for (int i = 0; i < picked.frames; ++i) {
    std::copy_n(&local.rotation(frames[i], 0), J, &picked.rotation(i, 0));
    std::copy_n(&local.position(frames[i], 0), J, &picked.position(i, 0));
    if (frames[i] == shape.context - 1) last_context = i;
  }
  const Poses global = forward_kinematics(skeleton, picked);
  if (find_reference) {
    require(last_context >= 0, "the frames of the window's statics hold no last context frame");
    reference = trajectory(global, last_context, profile);
  }
  const std::vector<double> rows = static_features(global, 0, picked.frames, profile, reference);
  std::vector<double> out(at(shape.frames(), S), std::numeric_limits<double>::quiet_NaN());
  for (int i = 0; i < picked.frames; ++i) std::copy_n(rows.data() + at(i, S), S, out.data() + at(frames[i], S));
  return out;
}

// The frames [0, n) of a window.
std::vector<int> first_frames(int n) {
  std::vector<int> frames(static_cast<std::size_t>(n));
  for (int f = 0; f < n; ++f) frames[static_cast<std::size_t>(f)] = f;
  return frames;
}

bool row_finite(const std::vector<double>& rows, int row, int width) {
  return all_finite(rows.data() + at(row, width), static_cast<std::size_t>(width));
}

bool finite(const dvec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

// window_lift of a window whose lowest body joint stands at `lowest`.
double lift_above(double lowest, double floor) {
  const double above = lowest - floor;
  if (!std::isfinite(above) || above <= kFloorClearance) return 0.0;
  return above * std::min(1.0, (above - kFloorClearance) / kFloorClearance);
}

}  // namespace

Trajectory window_reference(const Poses& local, const Skeleton& skeleton,
                            const SkeletonProfile& profile, const WindowShape& shape) {
  require(shape.context >= 1 && local.frames >= shape.context, [&] {
    return "the window has fewer frames than its " + std::to_string(shape.context) + " context frames";
  });
  const Poses last_context = forward_kinematics(skeleton, local.slice(shape.context - 1, 1));
  return trajectory(last_context, 0, profile);
}

std::vector<double> window_statics(const Poses& local, const Skeleton& skeleton,
                                   const SkeletonProfile& profile, const WindowShape& shape) {
  check_window(local, skeleton, shape);
  // FK works frame by frame, so a blanked gap stays in its own rows.
  Trajectory reference = window_reference(local, skeleton, profile, shape);
  return statics_of(local, skeleton, profile, shape, first_frames(shape.frames()), reference);
}

std::vector<float> model_input(const Poses& local_window, const Skeleton& skeleton,
                               const SkeletonProfile& profile, const WindowShape& shape,
                               VelocityMode mode, const FeatureStats& stats, WindowFeatures* measured) {
  check_window(local_window, skeleton, shape);
  // The tokens the network sees read frames [0, C) and T, T + 1 (their velocities: features.hpp),
  // and frame C in the paper mode (the start key's velocity); the gap's frames feed only the
  // missing tokens, which are zero.
  std::vector<int> frames;
  const int read_to = mode == VelocityMode::Paper ? shape.context : shape.context - 1;
  for (int f = 0; f < shape.frames(); ++f)
    if (f <= read_to || f >= shape.target()) frames.push_back(f);
  // The reference from the same FK (that of frame C − 1 alone, as window_reference's).
  Trajectory reference;
  std::vector<double> statics = statics_of(local_window, skeleton, profile, shape, frames, reference, true);
  const FeatureLayout layout{skeleton.size()};
  const int S = layout.static_size();
  // The reference frame first: when it is broken every row is, and it is the one to name.
  std::vector<int> read = {shape.context - 1};
  for (int f = 0; f < shape.frames(); ++f)
    if (f < shape.context - 1 || f >= shape.target()) read.push_back(f);
  for (int f : read) {
    if (!row_finite(statics, f, S))
      throw Error("frame " + std::to_string(f) + " of the window is not finite; the network reads its " +
                  std::to_string(shape.context) + " context frames, the target (frame " +
                  std::to_string(shape.target()) + ") and the frame after it");
  }
  if (mode == VelocityMode::Paper && !row_finite(statics, shape.context, S))
    throw Error("the paper velocity mode reads the first missing frame (frame " +
                std::to_string(shape.context) +
                ") for the start key's velocity, and this window does not have it: the paper mode "
                "works only where that frame is recorded (training, evaluation); in-betweening new "
                "keys needs a causal-mode model");
  std::vector<float> input = normalised_input(statics, layout, shape, mode, stats);
  // Finite doubles can still overflow float32 (a position of 1e39 cm): the network would then
  // turn the whole window into NaN, so the frame is named here instead (the missing tokens are
  // zero).
  const int width = layout.input_size();
  const float* target_rows = input.data() + at(shape.target(), width);
  if (!all_finite(input.data(), at(shape.context, width)) ||
      !all_finite(target_rows, at(shape.tokens() - shape.target(), width)))
    for (std::size_t k = 0; k < input.size(); ++k)
      if (!std::isfinite(input[k]))
        throw Error("frame " + std::to_string(k / static_cast<std::size_t>(width)) +
                    " of the window has values beyond float32's range (about 3.4e38) once normalised: the "
                    "network cannot read it");
  if (measured) {
    measured->reference = reference;
    measured->statics = std::move(statics);
  }
  return input;
}

// Only the missing tokens' rows are read; the residual mode adds the blend of frames C − 1 and
// T. Each missing frame is reconstructed (features.hpp) relative to the window's reference; the
// hip's local position is solved against the window's own positions of its ancestors in that
// frame, so FK of the window puts the hip where the network said, and every other local
// position is kept. The written rotations continue the sign chain of frame C − 1
// (make_continuous), as the clips the windows come from do. Throws silk::Error when the window
// is shorter than shape.frames() or an ancestor of the hip has a non-finite position in the gap.
// The predicted positions are the rows' own (row_positions), placed as the hip is.
namespace {

// The network's output for the window's gap, checked and decoded: shape.missing rows relative
// to `reference` (the window's, from `measured` when given), their rotations left in
// `decoded`. Nothing is written.
std::vector<double> decoded_gap(const Poses& local_window, const Skeleton& skeleton, const SkeletonProfile& profile,
                                const WindowShape& shape, const float* output_rows, const FeatureStats& stats,
                                OutputMode mode, const WindowFeatures* measured, Trajectory& reference,
                                GapRotations& decoded) {
  check_window(local_window, skeleton, shape);
  const int J = skeleton.size();
  require(profile.hip >= 0 && profile.hip < J, "the skeleton profile has no valid hip joint");
  const FeatureLayout layout{J};
  const int C = shape.context, M = shape.missing;
  require(!measured || measured->statics.size() == at(shape.frames(), layout.static_size()),
          "the window's measured features are not of this window's shape");
  reference = measured ? measured->reference : window_reference(local_window, skeleton, profile, shape);
  require(std::isfinite(reference.x) && std::isfinite(reference.z) && std::isfinite(reference.yaw), [&] {
    return "the window's last context frame (frame " + std::to_string(C - 1) +
           ") is not finite: the prediction is placed relative to it";
  });
  const float* gap_output = output_rows + at(C, layout.output_size());
  if (!all_finite(gap_output, at(M, layout.output_size())))
    for (int f = C; f < C + M; ++f)
      for (std::size_t k = at(f, layout.output_size()); k < at(f + 1, layout.output_size()); ++k)
        require(std::isfinite(output_rows[k]), [&] {
          return "the network's output for frame " + std::to_string(f) + " of the window is not finite; nothing was changed";
        });
  // The residual mode's blend reads the rows of the start key and the target alone.
  std::vector<double> own_keys;
  if (mode != OutputMode::Absolute && !measured)
    own_keys = statics_of(local_window, skeleton, profile, shape, {C - 1, shape.target()}, reference);
  const std::vector<double>& keys = measured && mode != OutputMode::Absolute ? measured->statics : own_keys;
  if (mode == OutputMode::InterpolationResidual)
    for (int f : {C - 1, shape.target()})
      require(row_finite(keys, f, layout.static_size()), [&] {
        return "frame " + std::to_string(f) + " of the window is not finite: the network's output is a correction to the blend of frames " +
               std::to_string(C - 1) + " and " + std::to_string(shape.target());
      });
  return decode_gap(gap_output, keys, layout, shape, stats, mode, decoded);
}

// The gap's rows into the window's missing frames (see apply_model_output).
void write_gap(Poses& local_window, const Skeleton& skeleton, const SkeletonProfile& profile, const WindowShape& shape,
               const std::vector<double>& rows, const GapRotations& decoded, const Trajectory& reference,
               std::vector<dvec3>* predicted_positions) {
  const int J = skeleton.size(), hip = profile.hip, C = shape.context, M = shape.missing;
  // reconstruct() takes every joint's local position from `offsets` and solves only the hip's;
  // giving it the frame's own positions keeps the hip's ancestors (Bandai's joint_Root, which
  // carries the benchmark window's normalisation) exactly where FK of the window will put them.
  // Checked before anything is written, so a refused window is left as it was.
  for (int f = C; f < C + M; ++f)
    for (int a = skeleton.joints[static_cast<std::size_t>(hip)].parent; a >= 0;
         a = skeleton.joints[static_cast<std::size_t>(a)].parent)
      require(finite(local_window.position(f, a)), [&] {
        return "joint " + skeleton.joints[static_cast<std::size_t>(a)].name + " has no finite position in frame " +
               std::to_string(f) + ": the hip's position is solved against it";
      });
  reconstruct_into(local_window, C, rows.data(), M, skeleton, profile, reference, decoded);
  if (M > 0)
    for (int j = 0; j < J; ++j)
      make_continuous(&local_window.rotation(C, j), M, J, local_window.rotation(C - 1, j));
  if (predicted_positions) *predicted_positions = row_positions(rows.data(), M, J, reference);
}

}  // namespace

void apply_model_output(Poses& local_window, const Skeleton& skeleton,
                        const SkeletonProfile& profile, const WindowShape& shape,
                        const float* output_rows, const FeatureStats& stats, OutputMode mode,
                        std::vector<dvec3>* predicted_positions, const WindowFeatures* measured) {
  Trajectory reference;
  GapRotations decoded;
  const std::vector<double> rows =
      decoded_gap(local_window, skeleton, profile, shape, output_rows, stats, mode, measured, reference, decoded);
  write_gap(local_window, skeleton, profile, shape, rows, decoded, reference, predicted_positions);
}

void apply_mirrored_model_output(Poses& local_window, const Poses& mirrored_window, const Skeleton& skeleton,
                                 const SkeletonProfile& profile, const WindowShape& shape, const float* output_rows,
                                 const float* mirrored_output_rows, const FeatureStats& stats, OutputMode mode,
                                 const MirrorRig& rig, const WindowFeatures& measured,
                                 const WindowFeatures& mirrored_measured, std::vector<dvec3>* predicted_positions) {
  Trajectory reference, mirrored_reference;
  GapRotations decoded;  // each pass's, then the average's
  std::vector<double> rows =
      decoded_gap(local_window, skeleton, profile, shape, output_rows, stats, mode, &measured, reference, decoded);
  std::vector<double> back = decoded_gap(mirrored_window, skeleton, profile, shape, mirrored_output_rows, stats, mode,
                                         &mirrored_measured, mirrored_reference, decoded);
  const FeatureLayout layout{skeleton.size()};
  mirror_static_rows(back.data(), shape.missing, layout, rig);
  average_rows(rows, back, layout);
  bridge_unsure_rows(rows, measured.statics, layout, shape, decoded);  // from the window's own keys
  write_gap(local_window, skeleton, profile, shape, rows, decoded, reference, predicted_positions);
}

double window_lift(const Poses& local, const Skeleton& skeleton, const SkeletonProfile& profile,
                   const WindowShape& shape, double floor) {
  check_window(local, skeleton, shape);
  require(profile.hip >= 0 && profile.hip < skeleton.size(), "the skeleton profile has no valid hip joint");
  Poses known(shape.context + 2, local.joints);
  for (int i = 0; i < known.frames; ++i) {
    const int f = i < shape.context ? i : shape.target() + (i - shape.context);
    std::copy_n(&local.rotation(f, 0), local.joints, &known.rotation(i, 0));
    std::copy_n(&local.position(f, 0), local.joints, &known.position(i, 0));
  }
  const Poses global = forward_kinematics(skeleton, known);
  // A static root above the hip (Bandai Namco's joint_Root) stays on the floor: it is not the body.
  double lowest = std::numeric_limits<double>::infinity();
  const std::vector<int> body = subtree_joints(skeleton, {profile.hip});
  for (int f = 0; f < global.frames; ++f)
    for (const int j : body) lowest = std::min(lowest, global.position(f, j).y);
  return lift_above(lowest, floor);
}

double window_lift(const WindowFeatures& measured, const Skeleton& skeleton, const SkeletonProfile& profile,
                   const WindowShape& shape, double floor) {
  const FeatureLayout layout{skeleton.size()};
  const int S = layout.static_size();
  require(measured.statics.size() == at(shape.frames(), S), "the window's measured features are not of this window's shape");
  require(profile.hip >= 0 && profile.hip < skeleton.size(), "the skeleton profile has no valid hip joint");
  // A row's joint positions are in root space, whose turn is about +Y and whose origin is on
  // the ground: their heights are the world's, to the bit.
  double lowest = std::numeric_limits<double>::infinity();
  const std::vector<int> body = subtree_joints(skeleton, {profile.hip});
  for (int f = 0; f < shape.frames(); ++f) {
    if (f >= shape.context && f < shape.target()) continue;
    const double* row = measured.statics.data() + at(f, S);
    for (const int j : body) lowest = std::min(lowest, row[layout.position_of(j) + 1]);
  }
  return lift_above(lowest, floor);
}

void rebase_statics(double* rows, int count, const FeatureLayout& layout, int reference_row) {
  require(reference_row >= 0 && reference_row < count, [&] {
    return "reference row " + std::to_string(reference_row) + " is outside the " + std::to_string(count) + " rows";
  });
  const int S = layout.static_size();
  // The new reference b in the old frame: position (xb, zb) and yaw θb as (cb, sb), renormalised
  // because rows stored in float32 are unit only to ~1e-7.
  const double* b = rows + at(reference_row, S);
  const double xb = b[0], zb = b[1];
  const double norm = std::hypot(b[2], b[3]);
  require(norm > 0.0 && std::isfinite(norm), "the reference row has no finite root orientation");
  const double cb = b[2] / norm, sb = b[3] / norm;
  for (int t = 0; t < count; ++t) {
    double* row = rows + at(t, S);
    // r' = R_y(θb)ᵀ (r − r_b) with R_y(θ)ᵀ (x, 0, z) = (c x − s z, 0, s x + c z), and
    // θ' = θ − θb through the angle-difference formulas (no atan2: (1, 0) stays exact).
    const double dx = row[0] - xb, dz = row[1] - zb;
    const double c = row[2], s = row[3];
    row[0] = cb * dx - sb * dz;
    row[1] = sb * dx + cb * dz;
    row[2] = c * cb + s * sb;
    row[3] = s * cb - c * sb;
  }
}

void accumulate_window(FeatureStatsAccumulator& stats, const std::vector<double>& statics,
                       const FeatureLayout& layout, const WindowShape& shape, VelocityMode mode) {
  const std::vector<double> inputs = input_features(statics, layout, shape, mode);
  stats.add(inputs.data(), statics.data(), shape.tokens());
}

}  // namespace silk
