// SILK's root-space features and the reconstruction of poses from them (features.hpp).
//
// Notation as in docs/features.md: P_j, G_j the global position and rotation of joint j; the
// trajectory joint r = (P_hip.x, 0, P_hip.z) with yaw θ; the root transform T = [R_y(θ) | r].
//
// Per frame t, in the window's reference frame (the last context frame at the origin, facing
// +X), with θ_t the yaw of the hips' forward axis f (R_y(θ_t) e_x = f, so θ_t = atan2(−f_z, f_x)):
//
//   static block (9J + 4):  r_t.x, r_t.z, cos θ_t, sin θ_t,
//                           p_j = R_y(θ_t)ᵀ (P_j − r_t)     for every joint (3J),
//                           6D of R_y(θ_t)ᵀ G_j              for every joint (6J)
//   input frame (18J + 8):  root (4), root velocity (4), joints (9J), joint velocity (9J)
//   output frame (9J + 4):  the static block
//
// A velocity is the frame difference of the matching static numbers. Velocity modes:
//   paper:  v_t = s_{t+1} − s_t at every known frame (the start key's uses the first missing
//           frame: the paper's literal reading, which leaks ground truth).
//   causal: v_t = s_t − s_{t−1} at context frames 1..C−1, v_0 = s_1 − s_0, and
//           v_T = s_{T+1} − s_T at the target (leak-free).
// Both modes use the frame after the target; it is never a token.
#include "silk/features.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>

#include "common.hpp"
#include "gap_rotations.hpp"
#include "rotation_batch.hpp"
#include "silk/error.hpp"
#include "silk/mirror.hpp"
#include "silk/rotation.hpp"

namespace silk {
namespace {

using glm::dvec2;

constexpr int kRoot = 4;  // root numbers of a static row: x, z, cos θ, sin θ

dvec3 ground(const Trajectory& t) { return {t.x, 0.0, t.z}; }

void check_shape(const WindowShape& shape) {
  require(shape.context >= 1 && shape.missing >= 0,
          "a window needs at least one context frame and no negative number of missing frames");
}

void check_stats(const FeatureStats& stats, const FeatureLayout& layout) {
  const auto in = static_cast<std::size_t>(layout.input_size());
  const auto out = static_cast<std::size_t>(layout.output_size());
  require(stats.input_mean.size() == in && stats.input_std.size() == in &&
              stats.output_mean.size() == out && stats.output_std.size() == out,
          [&] {
            return "feature statistics do not fit a skeleton of " + std::to_string(layout.joints) +
                   " joints (expected " + std::to_string(in) + " input and " + std::to_string(out) +
                   " output features)";
          });
}

float normalise(double x, double mean, double std) { return static_cast<float>((x - mean) / std); }

}  // namespace

std::string to_string(VelocityMode mode) { return mode == VelocityMode::Paper ? "paper" : "causal"; }

VelocityMode parse_velocity_mode(const std::string& text) {
  if (text == "paper") return VelocityMode::Paper;
  if (text == "causal") return VelocityMode::Causal;
  throw Error("unknown velocity mode '" + text + "' (expected 'paper' or 'causal')");
}

std::string to_string(OutputMode mode) {
  return mode == OutputMode::Absolute ? "absolute" : "interpolation-residual";
}

OutputMode parse_output_mode(const std::string& text) {
  if (text == "absolute") return OutputMode::Absolute;
  if (text == "interpolation-residual") return OutputMode::InterpolationResidual;
  throw Error("unknown output mode '" + text + "' (expected 'absolute' or 'interpolation-residual')");
}

Trajectory trajectory(const Poses& global, int frame, const SkeletonProfile& profile) {
  require(frame >= 0 && frame < global.frames, [&] { return "frame " + std::to_string(frame) + " is outside the clip"; });
  require(profile.hip >= 0 && profile.hip < global.joints, "the skeleton profile has no valid hip joint");
  const dvec3 hip = global.position(frame, profile.hip);
  const dvec3 f = global.rotation(frame, profile.hip) * profile.forward;
  // R_y(θ) e_x = (cos θ, 0, −sin θ) ∥ proj_xz(f); atan2 needs no normalisation of f.
  return {hip.x, hip.z, std::atan2(-f.z, f.x)};
}

std::vector<double> static_features(const Poses& global, int first, int count,
                                    const SkeletonProfile& profile, const Trajectory& reference) {
  require(first >= 0 && count >= 0 && first + count <= global.frames,
          [&] {
            return "frames [" + std::to_string(first) + ", " + std::to_string(first + count) +
                   ") are outside a clip of " + std::to_string(global.frames) + " frames";
          });
  const int J = global.joints;
  const FeatureLayout layout{J};
  const int S = layout.static_size();
  std::vector<double> out(at(count, S));
  const dmat3 reference_inv = glm::transpose(yaw_mat(reference.yaw));
  for (int i = 0; i < count; ++i) {
    const int f = first + i;
    const Trajectory t = trajectory(global, f, profile);
    double* row = out.data() + at(i, S);
    // The root in the reference frame: x_rel = R_y(θ_ref)ᵀ (r − r_ref), θ_rel = θ − θ_ref.
    const dvec3 r = reference_inv * (ground(t) - ground(reference));
    row[0] = r.x;
    row[1] = r.z;
    row[2] = std::cos(t.yaw - reference.yaw);
    row[3] = std::sin(t.yaw - reference.yaw);
    // Joints in root space, T⁻¹ [G_j | P_j]; these do not depend on the reference. T⁻¹ turns by
    // R_y(−θ): (x, y, z) → (cos θ x − sin θ z, y, sin θ x + cos θ z), written out so that the
    // loop over the joints is a few products each, without a 3×3 product.
    const double c = std::cos(t.yaw), s = std::sin(t.yaw);
    const auto root_inv = [c, s](const dvec3& v) { return dvec3(c * v.x - s * v.z, v.y, s * v.x + c * v.z); };
    double* position = row + kRoot;
    double* rotation = row + kRoot + 3 * J;
    const dvec3 origin = ground(t);
    for (int j = 0; j < J; ++j) {
      const dvec3 p = root_inv(global.position(f, j) - origin);
      dvec3 c0, c1;
      quat_columns(unit_quat_select(global.rotation(f, j)), c0, c1);
      c0 = root_inv(c0), c1 = root_inv(c1);
      double* six = rotation + 6 * j;
      position[3 * j] = p.x, position[3 * j + 1] = p.y, position[3 * j + 2] = p.z;
      six[0] = c0.x, six[1] = c1.x, six[2] = c0.y, six[3] = c1.y, six[4] = c0.z, six[5] = c1.z;
    }
  }
  return out;
}

namespace {

// Token t's input row (layout.input_size() numbers) from the window's static rows: its own
// static numbers and their velocity v_t = s_b − s_a. Forward differences everywhere, except
// the causal mode's context frames 1..C−1, which look back. A missing token's velocity (seen
// by the statistics, zeroed in the network's input) is the forward difference in both modes.
void input_row(const double* statics, int S, const WindowShape& shape, VelocityMode mode, int t, double* row) {
  const int joints = S - kRoot;  // 9J joint numbers
  int a = t, b = t + 1;
  if (mode == VelocityMode::Causal && t >= 1 && t < shape.context) {
    a = t - 1;
    b = t;
  }
  const double* s = statics + at(t, S);
  const double* sa = statics + at(a, S);
  const double* sb = statics + at(b, S);
  // [root 4][root velocity 4][joints 9J][joint velocity 9J]
  for (int k = 0; k < kRoot; ++k) {
    row[k] = s[k];
    row[kRoot + k] = sb[k] - sa[k];
  }
  for (int k = 0; k < joints; ++k) {
    row[2 * kRoot + k] = s[kRoot + k];
    row[2 * kRoot + joints + k] = sb[kRoot + k] - sa[kRoot + k];
  }
}

void check_statics(const std::vector<double>& statics, const FeatureLayout& layout, const WindowShape& shape) {
  const int S = layout.static_size();
  require(statics.size() == at(shape.frames(), S),
          [&] {
            return "a window of " + std::to_string(shape.frames()) + " frames needs " +
                   std::to_string(at(shape.frames(), S)) + " static features, got " +
                   std::to_string(statics.size());
          });
}

}  // namespace

std::vector<double> input_features(const std::vector<double>& statics, const FeatureLayout& layout,
                                   const WindowShape& shape, VelocityMode mode) {
  check_shape(shape);
  check_statics(statics, layout, shape);
  const int S = layout.static_size(), I = layout.input_size();
  std::vector<double> out(at(shape.tokens(), I));
  for (int t = 0; t < shape.tokens(); ++t) input_row(statics.data(), S, shape, mode, t, out.data() + at(t, I));
  return out;
}

FeatureStatsAccumulator::FeatureStatsAccumulator(const FeatureLayout& layout)
    : layout_(layout),
      in_sum_(static_cast<std::size_t>(layout.input_size())),
      in_sq_(static_cast<std::size_t>(layout.input_size())),
      out_sum_(static_cast<std::size_t>(layout.output_size())),
      out_sq_(static_cast<std::size_t>(layout.output_size())) {}

void FeatureStatsAccumulator::add(const double* inputs, const double* outputs, int rows) {
  require(rows >= 0, "cannot add a negative number of feature rows");
  const auto accumulate = [rows](const double* x, std::vector<double>& sum, std::vector<double>& sq) {
    const std::size_t n = sum.size();
    for (std::size_t r = 0; r < static_cast<std::size_t>(rows); ++r)
      for (std::size_t k = 0; k < n; ++k) {
        const double v = x[r * n + k];
        sum[k] += v;
        sq[k] += v * v;
      }
  };
  accumulate(inputs, in_sum_, in_sq_);
  accumulate(outputs, out_sum_, out_sq_);
  count_ += rows;
}

FeatureStats FeatureStatsAccumulator::finish() const {
  require(count_ > 0, "feature statistics need at least one feature row");
  const double n = static_cast<double>(count_);
  // Population moments from sums in double: var = E[x²] − E[x]². For features whose mean is
  // large against their spread (the hip height, ~90 cm) the cancellation stays far below
  // kMinStd²; rounding can still make var slightly negative, hence the max.
  const auto moments = [n](const std::vector<double>& sum, const std::vector<double>& sq,
                           std::vector<double>& mean, std::vector<double>& std) {
    mean.resize(sum.size());
    std.resize(sum.size());
    for (std::size_t k = 0; k < sum.size(); ++k) {
      mean[k] = sum[k] / n;
      const double sd = std::sqrt(std::max(0.0, sq[k] / n - mean[k] * mean[k]));
      std[k] = sd < FeatureStats::kMinStd ? FeatureStats::kMinStd : sd;
    }
  };
  FeatureStats stats;
  moments(in_sum_, in_sq_, stats.input_mean, stats.input_std);
  moments(out_sum_, out_sq_, stats.output_mean, stats.output_std);
  return stats;
}

namespace {
// Did a feature vary in the training motion? One that never did (std at the kMinStd floor:
// Bandai Namco's joint_Root stands at height 0 in every frame) told the network nothing, and
// a value off its constant, divided by the floor, is hundreds of standard deviations: raising
// joint_Root by 0.01 cm moved the in-between by up to 3.8 cm. It is read as its mean.
bool varied(double std) { return std > FeatureStats::kMinStd * (1.0 + 1e-9); }
}  // namespace

std::vector<float> normalised_input(const std::vector<double>& statics, const FeatureLayout& layout,
                                    const WindowShape& shape, VelocityMode mode,
                                    const FeatureStats& stats) {
  check_stats(stats, layout);
  check_shape(shape);
  check_statics(statics, layout, shape);
  const int S = layout.static_size(), I = layout.input_size();
  std::vector<float> out(at(shape.tokens(), I), 0.0f);  // missing tokens stay 0: the mean, in raw units
  std::vector<double> x(static_cast<std::size_t>(I));  // the rows of the tokens the network reads
  // A feature the statistics saw constant is 0 in every token: its bits are masked off, so that
  // the loop below has no branch and vectorises.
  std::vector<std::uint32_t> keep(static_cast<std::size_t>(I));
  for (int k = 0; k < I; ++k) keep[static_cast<std::size_t>(k)] = varied(stats.input_std[k]) ? ~0u : 0u;
  // One division per feature, not per token: (x − mean) · (1 / std).
  std::vector<double> scale(static_cast<std::size_t>(I));
  for (int k = 0; k < I; ++k) scale[static_cast<std::size_t>(k)] = 1.0 / stats.input_std[k];
  const double* mean = stats.input_mean.data();
  for (int t = 0; t < shape.tokens(); ++t) {
    if (t >= shape.context && t < shape.target()) continue;
    input_row(statics.data(), S, shape, mode, t, x.data());
    float* row = out.data() + at(t, I);
    for (int k = 0; k < I; ++k) {
      const float v = static_cast<float>((x[static_cast<std::size_t>(k)] - mean[k]) * scale[static_cast<std::size_t>(k)]);
      std::uint32_t bits;
      std::memcpy(&bits, &v, sizeof bits);
      bits &= keep[static_cast<std::size_t>(k)];
      std::memcpy(row + k, &bits, sizeof bits);
    }
  }
  return out;
}

namespace {
// interpolated_gap's rows, each number k plus residual[k] · scale[k] where a residual (the
// network's normalised rows) is given: the blend and the correction in one pass.
std::vector<double> blended_rows(const std::vector<double>& statics, const FeatureLayout& layout,
                                 const WindowShape& shape, const float* residual, const double* scale) {
  check_shape(shape);
  const int O = layout.output_size();
  require(statics.size() >= at(shape.tokens(), O),
          [&] { return "the window has fewer static rows than its " + std::to_string(shape.tokens()) + " tokens"; });
  const double* start = statics.data() + at(shape.context - 1, O);
  const double* end = statics.data() + at(shape.target(), O);
  std::vector<double> out(at(shape.missing, O));
  for (int i = 0; i < shape.missing; ++i) {
    const double w = static_cast<double>(i + 1) / (shape.missing + 1);
    double* row = out.data() + at(i, O);
    if (!residual) {
      for (int k = 0; k < O; ++k) row[k] = start[k] + w * (end[k] - start[k]);
      continue;
    }
    const float* r = residual + at(i, O);
    for (int k = 0; k < O; ++k) {
      const double blend = start[k] + w * (end[k] - start[k]);
      row[k] = blend + static_cast<double>(r[k]) * scale[k];
    }
  }
  return out;
}
}  // namespace

std::vector<double> interpolated_gap(const std::vector<double>& statics, const FeatureLayout& layout,
                                     const WindowShape& shape) {
  return blended_rows(statics, layout, shape, nullptr, nullptr);
}

std::vector<float> normalised_output(const std::vector<double>& statics, const FeatureLayout& layout,
                                     const WindowShape& shape, const FeatureStats& stats, OutputMode mode) {
  check_shape(shape);
  check_stats(stats, layout);
  const int O = layout.output_size();
  require(statics.size() >= at(shape.tokens(), O),
          [&] { return "the window has fewer static rows than its " + std::to_string(shape.tokens()) + " tokens"; });
  std::vector<float> out(at(shape.tokens(), O));
  for (std::size_t i = 0; i < out.size(); ++i) {
    const std::size_t k = i % static_cast<std::size_t>(O);
    out[i] = normalise(statics[i], stats.output_mean[k], stats.output_std[k]);
  }
  if (mode == OutputMode::InterpolationResidual) {
    const std::vector<double> blend = interpolated_gap(statics, layout, shape);
    for (std::size_t i = 0; i < blend.size(); ++i) {
      const std::size_t k = i % static_cast<std::size_t>(O);
      out[at(shape.context, O) + i] =
          static_cast<float>((statics[at(shape.context, O) + i] - blend[i]) / stats.output_std[k]);
    }
  }
  return out;
}

std::vector<double> denormalise_output(const float* rows, int count, const FeatureLayout& layout,
                                       const FeatureStats& stats) {
  check_stats(stats, layout);
  require(count >= 0, "cannot denormalise a negative number of rows");
  const int O = layout.output_size();
  std::vector<double> out(at(count, O));
  for (int t = 0; t < count; ++t)
    for (int k = 0; k < O; ++k)
      out[at(t, O) + k] = static_cast<double>(rows[at(t, O) + k]) * stats.output_std[k] + stats.output_mean[k];
  return out;
}

namespace {

// How sure a 6D row is: |c1 × c2|, 1 for a rotation, toward 0 as the output collapses.
double span_6d(const double* r) { return glm::length(glm::cross(dvec3(r[0], r[2], r[4]), dvec3(r[1], r[3], r[5]))); }

// How fast each decoded rotation twists about its first column (the joint's bone: the model's
// skeleton lays every bone along its joint's +X) is limited to kTwistRate per frame. The
// network's second column can pass close to its first, where its twist is noise: on motion
// unlike its training a forearm then turns 178 degrees within a frame while the hand stays
// put, which no position metric sees. A twist step is the turn about the bone between two
// frames once the bone's own swing (the shortest arc) is taken out; the steps from the start
// key through the gap to the target are reshaped to stay within the limit while their sum,
// the twist the target needs, is kept, so the result reaches the target and a twist the
// network (or a capture) turns at a human speed is kept as it is.
constexpr double kTwistRate = 30.0 * 3.14159265358979323846 / 180.0;

// The signed turn about unit `axis` from `from` to `to` (both made perpendicular to it), as
// the sine and cosine it is atan2 of (each scaled by |from⊥| |to⊥|).
dvec2 turn_about(const dvec3& axis, const dvec3& from, const dvec3& to) {
  const dvec3 f = from - glm::dot(from, axis) * axis, t = to - glm::dot(to, axis) * axis;
  return {glm::dot(glm::cross(f, t), axis), glm::dot(f, t)};
}

// Joint j's 6D rows from the start key through the gap to the target (M + 2 of them, row i
// at path[i]): the key rows come from the window's statics, the gap's from the decoded rows.
class KeyToKey {
 public:
  KeyToKey(const std::vector<double>& rows, const std::vector<double>& statics, const FeatureLayout& layout,
           const WindowShape& shape, int j)
      : O_(layout.output_size()), M_(shape.missing) {
    const int six = kRoot + 3 * layout.joints + 6 * j;
    start_ = statics.data() + at(shape.context - 1, O_) + six;
    gap_ = rows.data() + six;
    target_ = statics.data() + at(shape.target(), O_) + six;
  }
  const double* operator[](int i) const { return i == 0 ? start_ : i == M_ + 1 ? target_ : gap_ + at(i - 1, O_); }

 private:
  int O_, M_;
  const double *start_, *gap_, *target_;
};

// R and span: every path's rows decoded (GapRotations' layout) and how sure each is, kept
// equal to the rows as they are rewritten.
void limit_twist_rate(std::vector<double>& rows, const std::vector<double>& statics, const FeatureLayout& layout,
                      const WindowShape& shape, MatrixBatch& R, std::vector<double>& span) {
  const int O = layout.output_size(), J = layout.joints, M = shape.missing;
  if (M < 1) return;
  const int P = M + 2, n = J * P;  // per joint: the start key, the gap, the target
  // Every joint's rows decoded at once (rotation_batch.hpp), joint after joint: row i of joint
  // j is entry k = j P + i.
  std::vector<const double*> sixes(static_cast<std::size_t>(n));
  for (int j = 0; j < J; ++j) {
    const KeyToKey path(rows, statics, layout, shape, j);
    for (int i = 0; i < P; ++i) sixes[static_cast<std::size_t>(j * P + i)] = path[i];
  }
  span.resize(static_cast<std::size_t>(n));
  batch_from_6d(sixes.data(), n, R, span.data());
  // A step from row k − 1 to row k turns the joint by θ, cos θ = (tr(R_{k−1}ᵀ R_k) − 1) / 2, and
  // about its bone by at most θ (the cosines of the swing's and the twist's half-angles multiply
  // to cos θ/2). A joint whose every step turns within kTwistRate (with a margin for rounding),
  // nearly every one, cannot twist faster: its twist is not measured.
  std::vector<double> turn_cos(static_cast<std::size_t>(n), 1.0);
  {
    const double* e[9];
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) e[3 * r + c] = R.entry(r, c);
    double* out = turn_cos.data();
    SILK_INDEPENDENT_ITERATIONS
    for (int k = 1; k < n; ++k) {
      double trace = 0.0;
      for (int m = 0; m < 9; ++m) trace += e[m][k - 1] * e[m][k];
      out[k] = 0.5 * (trace - 1.0);
    }
  }
  static const double cos_surely_slow = std::cos(0.95 * kTwistRate);
  // Each row's step from the row before (a joint's first row has none), for rows [begin, end):
  // the bone's turn cos = a0 · a1, and the twist turn_about(a1, S b0, b1) as its sine and
  // cosine, S the swing: the shortest arc from a0 to a1, normalised as glm::normalize does and
  // turning b0 as GLM's q * v does.
  std::vector<double> along(static_cast<std::size_t>(n)), sine(static_cast<std::size_t>(n)), cosine(static_cast<std::size_t>(n));
  const auto measure_steps = [&](int begin, int end) {
    const double *ax = R.entry(0, 0), *ay = R.entry(1, 0), *az = R.entry(2, 0);
    const double *bx = R.entry(0, 1), *by = R.entry(1, 1), *bz = R.entry(2, 1);
    double *out_along = along.data(), *out_sine = sine.data(), *out_cosine = cosine.data();
    SILK_INDEPENDENT_ITERATIONS
    for (int k = begin; k < end; ++k) {
      const dvec3 a0(ax[k - 1], ay[k - 1], az[k - 1]), a1(ax[k], ay[k], az[k]);
      const dvec3 b0(bx[k - 1], by[k - 1], bz[k - 1]), b1(bx[k], by[k], bz[k]);
      const double c = glm::dot(a0, a1);
      dvec3 v = glm::cross(a0, a1);
      double w = 1.0 + c;
      const double len = std::sqrt(w * w + glm::dot(v, v)), il = 1.0 / len;
      const bool zero = len <= 0.0;
      w = zero ? 1.0 : w * il;
      v = zero ? dvec3(0.0) : v * il;
      const dvec3 uv = glm::cross(v, b0), uuv = glm::cross(v, uv);
      const dvec3 swung = b0 + ((uv * w) + uuv) * 2.0;
      const dvec2 sc = turn_about(a1, swung, b1);
      out_along[k] = c;
      out_sine[k] = sc.x;
      out_cosine[k] = sc.y;
    }
  };
  std::vector<dvec2> steps(static_cast<std::size_t>(M + 1));
  std::vector<double> twist(static_cast<std::size_t>(M)), path;
  static const double tan_rate = std::tan(kTwistRate);
  for (int j = 0; j < J; ++j) {
    bool slow = true;  // NaN turns are not surely slow
    for (int i = 1; i <= M + 1; ++i) slow = slow && turn_cos[static_cast<std::size_t>(j * P + i)] >= cos_surely_slow;
    if (slow) continue;
    measure_steps(j * P + 1, j * P + P);
    bool usable = true, fast = false;
    for (int i = 1; i <= M + 1; ++i) {
      const std::size_t k = static_cast<std::size_t>(j * P + i);
      if (along[k] < -0.99) usable = false;  // the bone turned half round: no swing to take out
      const dvec2 sc = steps[i - 1] = dvec2(sine[k], cosine[k]);
      fast = fast || (!(sc.y > 0.0 && std::abs(sc.x) <= tan_rate * sc.y) && sc != dvec2(0.0));  // |atan2| > kTwistRate
    }
    // A joint whose every step is within the limit keeps its path: the passes below would
    // leave it as it is.
    if (!usable || !fast) continue;
    double sum = 0.0;
    for (int i = 1; i <= M + 1; ++i) {
      sum += std::atan2(steps[i - 1].x, steps[i - 1].y);
      if (i <= M) twist[i - 1] = sum;
    }
    path = twist;
    // Forward from the start key and back to the target's twist, alternately: each pass keeps
    // the path within kTwistRate of its neighbour while following it; a few of them settle on
    // a path that meets the limit from both keys. A pass that moves nothing is a fixed point,
    // which every later pass would keep: the loop stops there.
    bool moved = true;
    for (int pass = 0; pass < 8 && moved; ++pass) {
      moved = false;
      const auto follow = [&moved](double& x, double previous) {
        const double y = previous + std::clamp(x - previous, -kTwistRate, kTwistRate);
        moved = moved || y != x;  // a NaN never settles, so it still takes every pass
        return x = y;
      };
      double previous = 0.0;
      for (int i = 0; i < M; ++i) previous = follow(path[i], previous);
      previous = sum;
      for (int i = M - 1; i >= 0; --i) previous = follow(path[i], previous);
    }
    for (int i = 0; i < M; ++i) {
      const double turn = path[i] - twist[i];
      if (std::abs(turn) < 1e-12) continue;
      double* six = rows.data() + at(i, O) + kRoot + 3 * J + 6 * j;
      const dvec3 bone = R.matrix(j * P + i + 1)[0];
      const dvec3 b = glm::angleAxis(turn, bone) * dvec3(six[1], six[3], six[5]);
      six[1] = b.x, six[3] = b.y, six[5] = b.z;
      R.set(j * P + i + 1, mat_from_6d(six));
      span[static_cast<std::size_t>(j * P + i + 1)] = span_6d(six);
    }
  }
}

// Where the network's 6D output collapses toward zero (on motion unlike its training),
// Gram-Schmidt decodes noise and the joint flips: a LaFAN1 sprint's hand steps 53 and 65
// degrees in consecutive frames, a forearm sweeps 40 degrees a frame for seven frames
// (docs/features.md, "Rotations near degenerate"). |c1 × c2|, 1 for a rotation, is how sure
// a row is. A run of frames below kLost is bridged by the slerp between the sure frames (or
// keys) around it. A step of more than kTurnRate into or out of a frame below kDegenerate is
// bridged the same way. Each bridge widens until it turns within kTurnRate a frame. A
// confident output keeps its rotation however fast it turns, as a capture's own does.
constexpr double kTurnRate = 45.0 * 3.14159265358979323846 / 180.0;
constexpr double kDegenerate = 0.5;
constexpr double kLost = 0.3;

// The bridging both limits share, over a path of M + 2 rows (the start key, the gap, the
// target; span[i] how sure row i is, the keys 1): runs of lost rows are bridged from the sure
// rows around them, then every step of more than kTurnRate into or out of an unsure row.
// turn(a, b) is how far the path turns from row a to row b (≥ 0), fill(a, b) rewrites the rows
// between them. Each bridge widens a row at a time on the side that joins slower, until it
// turns within kTurnRate a row.
template <class Turn, class Fill>
void bridge_unsure(int M, const std::vector<double>& span, const Turn& turn, const Fill& fill) {
  const auto bridge = [&](int a, int b) {
    while (turn(a, b) > kTurnRate * (b - a) && (a > 0 || b < M + 1)) {
      const bool left = a > 0 && (b == M + 1 || turn(a - 1, b) <= turn(a, b + 1));
      left ? --a : ++b;
    }
    fill(a, b);
    return b;
  };
  for (int i = 1; i <= M; ++i) {
    if (!(span[i] < kLost)) continue;
    int last = i;
    while (last + 1 <= M && span[last + 1] < kLost) ++last;
    i = bridge(i - 1, last + 1);
  }
  for (int i = 1; i <= M + 1; ++i) {
    if (!(span[i - 1] < kDegenerate || span[i] < kDegenerate) || turn(i - 1, i) <= kTurnRate) continue;
    i = bridge(i - 1, i);
  }
}

// R and spans: as limit_twist_rate leaves them.
void limit_turn_rate(std::vector<double>& rows, const FeatureLayout& layout, const WindowShape& shape, MatrixBatch& R,
                     const std::vector<double>& spans) {
  const int O = layout.output_size(), J = layout.joints, M = shape.missing, P = M + 2;
  if (M < 1) return;
  std::vector<dquat> q(static_cast<std::size_t>(P));  // start key, the gap, the target
  std::vector<double> span(static_cast<std::size_t>(P));
  for (int j = 0; j < J; ++j) {
    double* six = rows.data() + kRoot + 3 * J + 6 * j;
    bool any = false;
    for (int i = 0; i < P; ++i) {
      span[i] = spans[static_cast<std::size_t>(j * P + i)];  // the keys span 1
      any = any || span[i] < kDegenerate;
    }
    if (!any) continue;  // a sure joint (nearly every one) keeps every row: no rotations to build
    for (int i = 0; i < P; ++i) q[i] = mat_to_quat(R.matrix(j * P + i));
    // The slerp from a to b in between.
    bridge_unsure(M, span, [&](int a, int b) { return turn_angle(q[a], q[b]); }, [&](int a, int b) {
      for (int k = a + 1; k < b; ++k) {
        q[k] = slerp_shorter_arc(q[a], q[b], double(k - a) / double(b - a));
        const auto m = mat_to_6d(quat_to_mat(q[k]));
        std::copy(m.begin(), m.end(), six + at(k - 1, O));
        R.set(j * (M + 2) + k, mat_from_6d(six + at(k - 1, O)));
      }
    });
  }
}

// The root's turn, (cos θ, sin θ) relative to the start key: |(cos, sin)|, 1 for a turn, is how
// sure a row is. In a half turn the gap's blend of the keys' rows passes near zero, and an
// unsure network's small residual then decides from frame to frame which way the body faces: a
// mirrored network, which weighs a left and a right turn alike, spun the hips 57 degrees in a
// frame that way on a CMU take. A run of lost rows (and an unsure row stepped into or out of
// by more than kTurnRate) keeps the network's own turn from the sure row before it to the one
// after it, unwrapped frame by frame, spread evenly over the run (bridge_unsure): which way and
// how far the body turns stay the network's, the spin goes.
void limit_root_turn(std::vector<double>& rows, const std::vector<double>& statics, const FeatureLayout& layout,
                     const WindowShape& shape) {
  const int O = layout.output_size(), M = shape.missing;
  if (M < 1) return;
  std::vector<double> theta(static_cast<std::size_t>(M + 2)), span(static_cast<std::size_t>(M + 2), 1.0);
  const auto row_of = [&](int i) {
    return i == 0 ? statics.data() + at(shape.context - 1, O)
                  : i == M + 1 ? statics.data() + at(shape.target(), O) : rows.data() + at(i - 1, O);
  };
  bool any = false;
  for (int i = 1; i <= M; ++i) {
    span[i] = std::hypot(row_of(i)[2], row_of(i)[3]);
    any = any || span[i] < kDegenerate;
  }
  if (!any) return;  // nearly every gap
  for (int i = 0; i < M + 2; ++i) theta[i] = std::atan2(row_of(i)[3], row_of(i)[2]);
  const double pi = 3.14159265358979323846;
  const auto step = [&](int k) { return std::remainder(theta[k + 1] - theta[k], 2.0 * pi); };
  const auto turn = [&](int a, int b) {  // the network's own turn from a to b, unwrapped
    double sum = 0.0;
    for (int k = a; k < b; ++k) sum += step(k);
    return sum;
  };
  bridge_unsure(M, span, [&](int a, int b) { return std::abs(turn(a, b)); }, [&](int a, int b) {
    const double total = turn(a, b), from = theta[a];
    for (int k = a + 1; k < b; ++k) {
      theta[k] = from + total * double(k - a) / double(b - a);
      double* row = rows.data() + at(k - 1, O);
      row[2] = std::cos(theta[k]), row[3] = std::sin(theta[k]);
    }
  });
}

}  // namespace

std::vector<double> decode_gap(const float* missing_rows, const std::vector<double>& statics,
                               const FeatureLayout& layout, const WindowShape& shape,
                               const FeatureStats& stats, OutputMode mode) {
  GapRotations unused;
  return decode_gap(missing_rows, statics, layout, shape, stats, mode, unused);
}

std::vector<double> decode_gap(const float* missing_rows, const std::vector<double>& statics,
                               const FeatureLayout& layout, const WindowShape& shape, const FeatureStats& stats,
                               OutputMode mode, GapRotations& decoded) {
  decoded.missing = -1;
  if (mode == OutputMode::Absolute) return denormalise_output(missing_rows, shape.missing, layout, stats);
  check_stats(stats, layout);
  std::vector<double> out = blended_rows(statics, layout, shape, missing_rows, stats.output_std.data());
  bridge_unsure_rows(out, statics, layout, shape, decoded);
  return out;
}

void bridge_unsure_rows(std::vector<double>& rows, const std::vector<double>& statics, const FeatureLayout& layout,
                        const WindowShape& shape) {
  GapRotations unused;
  bridge_unsure_rows(rows, statics, layout, shape, unused);
}

void bridge_unsure_rows(std::vector<double>& rows, const std::vector<double>& statics, const FeatureLayout& layout,
                        const WindowShape& shape, GapRotations& decoded) {
  require(rows.size() == at(shape.missing, layout.output_size()), "the gap's rows are not of the window's shape");
  decoded.missing = -1;
  if (shape.missing < 1) return;  // no rows to bridge
  std::vector<double> span;
  limit_twist_rate(rows, statics, layout, shape, decoded.matrices, span);
  limit_turn_rate(rows, layout, shape, decoded.matrices, span);
  decoded.missing = shape.missing;
  limit_root_turn(rows, statics, layout, shape);
}

void mirror_static_rows(double* rows, int count, const FeatureLayout& layout, const MirrorRig& rig) {
  const int J = layout.joints, O = layout.output_size();
  require(static_cast<int>(rig.partner.size()) == J && static_cast<int>(rig.axes.size()) == J,
          "the mirror rig was measured on another skeleton");
  const dmat3 P(dvec3(1, 0, 0), dvec3(0, 1, 0), dvec3(0, 0, -1));
  std::vector<double> row(static_cast<std::size_t>(O));
  for (int t = 0; t < count; ++t) {
    double* r = rows + at(t, O);
    std::copy(r, r + O, row.begin());
    r[1] = -row[1], r[3] = -row[3];  // x, z, cos θ, sin θ
    for (int j = 0; j < J; ++j) {
      const int s = rig.partner[static_cast<std::size_t>(j)];
      const double* p = row.data() + kRoot + 3 * j;
      double* q = r + kRoot + 3 * s;
      q[0] = p[0], q[1] = p[1], q[2] = -p[2];
      const auto six = mat_to_6d(P * mat_from_6d(row.data() + kRoot + 3 * J + 6 * j) * rig.axes[static_cast<std::size_t>(j)]);
      std::copy(six.begin(), six.end(), r + kRoot + 3 * J + 6 * s);
    }
  }
}

void average_rows(std::vector<double>& a, const std::vector<double>& b, const FeatureLayout& layout) {
  require(a.size() == b.size() && a.size() % static_cast<std::size_t>(layout.output_size()) == 0,
          "rows to average must be of one shape");
  const int J = layout.joints, O = layout.output_size(), T = static_cast<int>(a.size() / static_cast<std::size_t>(O));
  // Every rotation of both sets of rows decoded at once (rotation_batch.hpp), row after row.
  const int n = T * J;
  std::vector<const double*> six_a(static_cast<std::size_t>(n)), six_b(static_cast<std::size_t>(n));
  for (int t = 0; t < T; ++t)
    for (int j = 0; j < J; ++j) {
      six_a[static_cast<std::size_t>(t * J + j)] = a.data() + at(t, O) + kRoot + 3 * J + 6 * j;
      six_b[static_cast<std::size_t>(t * J + j)] = b.data() + at(t, O) + kRoot + 3 * J + 6 * j;
    }
  MatrixBatch matrices;
  std::vector<dquat> p(static_cast<std::size_t>(n)), q(static_cast<std::size_t>(n));
  batch_from_6d(six_a.data(), n, matrices);
  batch_to_quat(matrices, p.data());
  batch_from_6d(six_b.data(), n, matrices);
  batch_to_quat(matrices, q.data());
  for (int t = 0; t < T; ++t) {
    double* x = a.data() + at(t, O);
    const double* y = b.data() + at(t, O);
    for (int k = 0; k < kRoot + 3 * J; ++k) x[k] = 0.5 * (x[k] + y[k]);
    SILK_INDEPENDENT_ITERATIONS
    for (int j = 0; j < J; ++j) {
      double* six = x + kRoot + 3 * J + 6 * j;
      const double* other = y + kRoot + 3 * J + 6 * j;
      const dquat& pj = p[static_cast<std::size_t>(t * J + j)];
      const dquat& qj = q[static_cast<std::size_t>(t * J + j)];
      // The turn halfway from one to the other (the slerp at ½ of unit quaternions on one side
      // is their normalised sum), as sure as the two rows are on average, times how far they
      // agree: cos²(θ/2) = (p · q)² = det((P + Q) / 2) for rotations θ apart, about any axis
      // (the mean matrix's own |c1 × c2| would depend on the axis).
      const double dot = glm::dot(pj, qj), agree = std::abs(dot);
      const dquat sum = dot < 0.0 ? pj - qj : pj + qj;
      const double sure = std::sqrt(0.5 * (span_6d(six) + span_6d(other)) * agree * agree);
      // quat_to_mat's first two columns of the normalised sum (normalised again, as it does).
      dvec3 c0, c1;
      quat_columns(unit_quat_select(glm::normalize(sum)), c0, c1);
      six[0] = sure * c0.x, six[1] = sure * c1.x, six[2] = sure * c0.y;
      six[3] = sure * c1.y, six[4] = sure * c0.z, six[5] = sure * c1.z;
    }
  }
}

namespace {

// A static row's root back in the world: θ = θ_ref + atan2(ŝ, ĉ) and r = R_y(θ_ref) r̂ + r_ref;
// the row's joint j lies at R_y(θ) p̂_j + r. θ is taken without trigonometry, by the angle sum
// of (cos θ_ref, sin θ_ref) and (ĉ, ŝ) / |(ĉ, ŝ)|: renormalised, as atan2 is blind to the
// length (and (0, 0) is no turn, as atan2(0, 0) = 0).
struct RootPlacement {
  dmat3 rotation;
  dvec3 position;
};

// `reference_yaw` is R_y(θ_ref), the same for every row of a window.
RootPlacement place_root(const double* row, const Trajectory& reference, const dmat3& reference_yaw) {
  const double n = std::sqrt(row[2] * row[2] + row[3] * row[3]);
  const double c = n == 0.0 ? 1.0 : row[2] / n, s = n == 0.0 ? 0.0 : row[3] / n;
  const double cr = reference_yaw[0][0], sr = reference_yaw[2][0];  // GLM's m[column][row]
  return {yaw_mat(cr * c - sr * s, sr * c + cr * s), reference_yaw * dvec3(row[0], 0.0, row[1]) + ground(reference)};
}

dvec3 joint_position(const RootPlacement& root, const double* row, int joint) {
  const double* p = row + kRoot + 3 * joint;
  return root.rotation * dvec3(p[0], p[1], p[2]) + root.position;
}

// reconstruct's loop: rows to frames [first, first + count) of `local`, frame i's offsets at
// offsets_of + i · stride (a stride of 0: the same offsets for every frame). Every rotation of
// the rows is decoded at once (rotation_batch.hpp), joint by joint, so that a joint's parent
// lies beside it in the batch. Taken in the frame the root's yaw turns to, Q_j = GS(6D̂_j), the
// yaw cancels between a joint and its parent: L_j = (R_y Q_p)ᵀ R_y Q_j = Q_pᵀ Q_j, and only the
// root's rotation, L = R_y Q, and the hip's ancestors' positions see it. The global positions
// P are only needed for the hip's ancestors (the hip's own is predicted); no other is computed.
// `decoded`: the rows' rotations as the bridges left them, or null.
void reconstruct_rows(const double* static_rows, int count, const Skeleton& skeleton, const SkeletonProfile& profile,
                      const Trajectory& reference, const dvec3* offsets_of, std::size_t stride, Poses& local, int first,
                      const GapRotations* decoded) {
  const int J = skeleton.size();
  const FeatureLayout layout{J};
  const int S = layout.static_size();
  const std::vector<int> parent = skeleton.parents();
  const auto k_of = [count](int i, int j) { return static_cast<std::size_t>(j) * count + i;  };  // batch index
  MatrixBatch own, L(J * count);
  const bool given = decoded && decoded->missing == count;
  if (!given) {
    std::vector<const double*> six(static_cast<std::size_t>(J) * count);
    for (int j = 0; j < J; ++j)
      for (int i = 0; i < count; ++i) six[k_of(i, j)] = static_rows + at(i, S) + kRoot + 3 * J + 6 * j;
    batch_from_6d(six.data(), J * count, own);
  }
  // Q_j of row i: a gap's paths hold the keys' rows too, before and after the gap's.
  const MatrixBatch& Q = given ? decoded->matrices : own;
  const auto q_of = [&](int i, int j) { return given ? static_cast<std::size_t>(j) * (count + 2) + 1 + i : k_of(i, j); };
  std::vector<RootPlacement> roots;
  roots.reserve(static_cast<std::size_t>(count));
  const dmat3 reference_yaw = yaw_mat(reference.yaw);
  std::vector<double> cos_yaw(static_cast<std::size_t>(count)), sin_yaw(static_cast<std::size_t>(count));
  for (int i = 0; i < count; ++i) {
    roots.push_back(place_root(static_rows + at(i, S), reference, reference_yaw));
    cos_yaw[static_cast<std::size_t>(i)] = roots.back().rotation[0][0];  // GLM's m[column][row]
    sin_yaw[static_cast<std::size_t>(i)] = roots.back().rotation[2][0];
  }
  for (int j = 0; j < J; ++j) {
    const int p = parent[static_cast<std::size_t>(j)];
    const std::size_t k0 = k_of(0, j), j0 = q_of(0, j), p0 = p < 0 ? 0 : q_of(0, p);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) {
        double* out = L.entry(r, c) + k0;
        const double *q0 = Q.entry(0, c) + j0, *q1 = Q.entry(1, c) + j0, *q2 = Q.entry(2, c) + j0;
        if (p < 0) {  // R_y = [[cos, 0, sin], [0, 1, 0], [−sin, 0, cos]]
          const double *cy = cos_yaw.data(), *sy = sin_yaw.data();
          SILK_INDEPENDENT_ITERATIONS
          for (int i = 0; i < count; ++i)
            out[i] = r == 1 ? q1[i] : r == 0 ? cy[i] * q0[i] + sy[i] * q2[i] : cy[i] * q2[i] - sy[i] * q0[i];
        } else {  // (Q_pᵀ Q_j)_rc = Σ_m (Q_p)_mr (Q_j)_mc
          const double *p0r = Q.entry(0, r) + p0, *p1r = Q.entry(1, r) + p0, *p2r = Q.entry(2, r) + p0;
          SILK_INDEPENDENT_ITERATIONS
          for (int i = 0; i < count; ++i) out[i] = p0r[i] * q0[i] + p1r[i] * q1[i] + p2r[i] * q2[i];
        }
      }
  }
  std::vector<dquat> rotations(static_cast<std::size_t>(J) * count);
  batch_to_quat(L, rotations.data());
  for (int j = 0; j < J; ++j)
    for (int i = 0; i < count; ++i) local.rotation(first + i, j) = rotations[k_of(i, j)];

  // Positions: every joint keeps its offset but the hip, placed where it was predicted,
  // P̂_hip = R_y(θ̂) p̂_hip + r, its local position solved through its (static) ancestors:
  // o = G_pᵀ (P̂_hip − P_p), with G = R_y Q and P by FK.
  std::vector<bool> above_hip(static_cast<std::size_t>(J), false);
  for (int a = parent[static_cast<std::size_t>(profile.hip)]; a >= 0; a = parent[static_cast<std::size_t>(a)])
    above_hip[static_cast<std::size_t>(a)] = true;
  std::vector<dmat3> G(static_cast<std::size_t>(J));
  std::vector<dvec3> P(static_cast<std::size_t>(J));
  for (int i = 0; i < count; ++i) {
    const int f = first + i;
    const dvec3* offsets = offsets_of + i * stride;
    const RootPlacement& root = roots[static_cast<std::size_t>(i)];
    for (int j = 0; j < J; ++j) {  // parents come first
      const int p = parent[static_cast<std::size_t>(j)];
      if (j != profile.hip && !above_hip[static_cast<std::size_t>(j)]) {
        if (offsets != &local.position(f, 0)) local.position(f, j) = offsets[j];  // reconstruct_into's are in place
        continue;
      }
      const dmat3 parent_inv = p < 0 ? dmat3(1.0) : glm::transpose(G[static_cast<std::size_t>(p)]);
      const dvec3 parent_position = p < 0 ? dvec3(0.0) : P[static_cast<std::size_t>(p)];
      G[static_cast<std::size_t>(j)] = root.rotation * Q.matrix(static_cast<int>(q_of(i, j)));
      dvec3& pos = P[static_cast<std::size_t>(j)];
      if (j == profile.hip) {
        pos = joint_position(root, static_rows + at(i, S), j);
        local.position(f, j) = parent_inv * (pos - parent_position);
      } else {
        const dvec3& o = offsets[j];
        pos = p < 0 ? o : parent_position + G[static_cast<std::size_t>(p)] * o;
        local.position(f, j) = o;
      }
    }
  }
}

void check_reconstruct(int count, int J, const SkeletonProfile& profile) {
  require(count >= 0, "cannot reconstruct a negative number of frames");
  require(profile.hip >= 0 && profile.hip < J, "the skeleton profile has no valid hip joint");
}

}  // namespace

// The root placed by place_root; global rotations R_y(θ) · GS(6D); the hip's global position
// R_y(θ) p_hip + r; local rotations through the parent inverse. Only the hip's local position
// is solved (from its predicted global position): every other joint keeps its bone.
Poses reconstruct(const double* static_rows, int count, const Skeleton& skeleton,
                  const SkeletonProfile& profile, const Trajectory& reference,
                  const std::vector<dvec3>& offsets) {
  const int J = skeleton.size();
  check_reconstruct(count, J, profile);
  require(offsets.size() == static_cast<std::size_t>(J), [&] {
    return "reconstruction needs one offset per joint (" + std::to_string(J) + "), got " + std::to_string(offsets.size());
  });
  Poses local(count, J);
  reconstruct_rows(static_rows, count, skeleton, profile, reference, offsets.data(), 0, local, 0, nullptr);
  return local;
}

namespace {
void reconstruct_checked(Poses& local, int first, const double* static_rows, int count, const Skeleton& skeleton,
                         const SkeletonProfile& profile, const Trajectory& reference, const GapRotations* decoded) {
  const int J = skeleton.size();
  check_reconstruct(count, J, profile);
  require(local.joints == J && first >= 0 && first + count <= local.frames, [&] {
    return "frames [" + std::to_string(first) + ", " + std::to_string(first + count) + ") of " + std::to_string(J) +
           " joints lie outside poses of " + std::to_string(local.frames) + " frames of " + std::to_string(local.joints);
  });
  if (count > 0)
    reconstruct_rows(static_rows, count, skeleton, profile, reference, &local.position(first, 0),
                     static_cast<std::size_t>(J), local, first, decoded);
}
}  // namespace

void reconstruct_into(Poses& local, int first, const double* static_rows, int count, const Skeleton& skeleton,
                      const SkeletonProfile& profile, const Trajectory& reference) {
  reconstruct_checked(local, first, static_rows, count, skeleton, profile, reference, nullptr);
}

void reconstruct_into(Poses& local, int first, const double* static_rows, int count, const Skeleton& skeleton,
                      const SkeletonProfile& profile, const Trajectory& reference, const GapRotations& decoded) {
  reconstruct_checked(local, first, static_rows, count, skeleton, profile, reference, &decoded);
}

std::vector<dvec3> row_positions(const double* static_rows, int count, int joints, const Trajectory& reference) {
  require(count >= 0 && joints >= 0, "cannot place a negative number of rows or joints");
  const int S = FeatureLayout{joints}.static_size();
  std::vector<dvec3> out(at(count, joints));
  const dmat3 reference_yaw = yaw_mat(reference.yaw);
  for (int f = 0; f < count; ++f) {
    const double* row = static_rows + at(f, S);
    const RootPlacement root = place_root(row, reference, reference_yaw);
    for (int j = 0; j < joints; ++j) out[at(f, joints) + static_cast<std::size_t>(j)] = joint_position(root, row, j);
  }
  return out;
}

}  // namespace silk
