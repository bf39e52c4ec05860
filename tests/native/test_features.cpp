// SILK features (features.hpp) on real LaFAN1 and Bandai Namco clips: layout, reference
// frame, invariance to where the clip stands, the two velocity modes, normalisation and the
// reconstruction back to poses.
#include <algorithm>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include <catch2/catch.hpp>

#include "silk/bvh.hpp"
#include "silk/error.hpp"
#include "silk/features.hpp"
#include "silk/kinematics.hpp"
#include "silk/profile.hpp"
#include "silk/rotation.hpp"
#include "test_support.hpp"

namespace {

using namespace silk;

const std::string kLafan = "lafan1-excerpts/run1_subject5__frames0-1799.bvh";
const std::vector<std::string> kBandai = {
    "Bandai-Namco-Research-Motiondataset-1/data/dataset-1_run_happy_001.bvh",
    "Bandai-Namco-Research-Motiondataset-1/data/dataset-1_walk-back_proud_001.bvh",
    "Bandai-Namco-Research-Motiondataset-1/data/dataset-1_bow_active_001.bvh",
    "Bandai-Namco-Research-Motiondataset-2/data/dataset-2_run_elderly_001.bvh",
};

struct Motion {
  Clip clip;
  Poses global;
  SkeletonProfile profile;
  FeatureLayout layout;
};

Motion load_clip(Clip clip) {
  Motion m{std::move(clip), {}, {}, {}};
  m.global = forward_kinematics(m.clip.skeleton, m.clip.local);
  m.profile = match_profile(m.clip.skeleton);
  m.layout.joints = m.clip.skeleton.size();
  return m;
}
Motion lafan() { return load_clip(read_bvh_file(test::shared_data(kLafan))); }
Motion bandai(const std::string& file) {
  return load_clip(read_bvh_file(test::unpacked_data("bandai/" + file)));
}
std::vector<Motion> all_clips() {
  std::vector<Motion> out;
  out.push_back(lafan());
  for (const std::string& f : kBandai) out.push_back(bandai(f));
  return out;
}

// The window used throughout: C = 10 context frames, M = 15 missing, starting at frame 20.
const WindowShape kShape{10, 15};
constexpr int kFirst = 20;

Trajectory window_reference(const Motion& m, int first = kFirst) {
  return trajectory(m.global, first + kShape.context - 1, m.profile);
}
std::vector<double> window_statics(const Motion& m, int first = kFirst) {
  return static_features(m.global, first, kShape.frames(), m.profile, window_reference(m, first));
}

// The clip's own local positions (constant over the frames for both data sets).
std::vector<dvec3> own_offsets(const Clip& clip) {
  std::vector<dvec3> out;
  for (int j = 0; j < clip.skeleton.size(); ++j) out.push_back(clip.local.position(0, j));
  return out;
}

double max_position_error(const Poses& a, const Poses& b) {
  double e = 0.0;
  for (std::size_t i = 0; i < a.positions.size(); ++i)
    e = std::max(e, glm::length(a.positions[i] - b.positions[i]));
  return e;
}
// Largest quaternion difference, q and −q being the same rotation.
double max_rotation_error(const Poses& a, const Poses& b) {
  double e = 0.0;
  for (std::size_t i = 0; i < a.rotations.size(); ++i) {
    const dquat d = a.rotations[i] - b.rotations[i], s = a.rotations[i] + b.rotations[i];
    e = std::max(e, std::min(glm::length(d), glm::length(s)));
  }
  return e;
}

// The whole clip turned by `yaw` about the vertical axis and moved by (dx, dz) on the ground:
// a world transform applied to the root joint's local pose (for Bandai, joint_Root).
Clip moved(Clip clip, double yaw, double dx, double dz) {
  const dquat turn = yaw_quat(yaw);
  for (int f = 0; f < clip.frames(); ++f) {
    clip.local.rotation(f, 0) = turn * clip.local.rotation(f, 0);
    clip.local.position(f, 0) = turn * clip.local.position(f, 0) + dvec3(dx, 0.0, dz);
  }
  return clip;
}

double max_difference(const std::vector<double>& a, const std::vector<double>& b) {
  double e = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) e = std::max(e, std::abs(a[i] - b[i]));
  return e;
}

// Statistics over every window of the clip (offset 5), as the trainer gathers them.
FeatureStats clip_stats(const Motion& m, VelocityMode mode) {
  FeatureStatsAccumulator acc(m.layout);
  for (int first = 0; first + kShape.frames() <= m.clip.frames(); first += 5) {
    const std::vector<double> s = window_statics(m, first);
    const std::vector<double> x = input_features(s, m.layout, kShape, mode);
    acc.add(x.data(), s.data(), kShape.tokens());
  }
  return acc.finish();
}

// Input row layout: [root 4][root velocity 4][joints 9J][joint velocity 9J].
bool is_velocity(const FeatureLayout& l, int k) { return (k >= 4 && k < 8) || k >= 8 + 9 * l.joints; }

}  // namespace

TEST_CASE("feature sizes follow the paper: 18J + 8 inputs, 9J + 4 outputs") {
  const Motion m = lafan();
  REQUIRE(m.layout.joints == 22);
  CHECK(m.layout.input_size() == 404);
  CHECK(m.layout.output_size() == 202);
  const std::vector<double> s = window_statics(m);
  CHECK(s.size() == static_cast<std::size_t>(kShape.frames() * 202));
  for (VelocityMode mode : {VelocityMode::Paper, VelocityMode::Causal})
    CHECK(input_features(s, m.layout, kShape, mode).size() ==
          static_cast<std::size_t>(kShape.tokens() * 404));
  CHECK(kShape.tokens() == 26);
  CHECK(kShape.frames() == 27);
  CHECK(kShape.target() == 25);
}

TEST_CASE("the trajectory joint is the hips on the ground, facing the hips' forward axis") {
  for (const Motion& m : all_clips()) {
    INFO(m.profile.name);
    for (int f : {0, 57, m.clip.frames() - 1}) {
      const Trajectory t = trajectory(m.global, f, m.profile);
      const dvec3 hip = m.global.position(f, m.profile.hip);
      CHECK(t.x == hip.x);
      CHECK(t.z == hip.z);
      dvec3 forward = m.global.rotation(f, m.profile.hip) * m.profile.forward;
      forward.y = 0.0;
      const dvec3 facing = yaw_mat(t.yaw) * dvec3(1.0, 0.0, 0.0);
      CHECK(glm::length(facing - glm::normalize(forward)) < 1e-12);
    }
  }
}

TEST_CASE("the reference frame puts the last context frame at the origin, facing +X") {
  for (const Motion& m : all_clips()) {
    INFO(m.profile.name);
    const std::vector<double> s = window_statics(m);
    const double* key = s.data() + (kShape.context - 1) * m.layout.static_size();
    CHECK(key[0] == 0.0);
    CHECK(key[1] == 0.0);
    CHECK(key[2] == 1.0);
    CHECK(key[3] == 0.0);
    // Every frame: the hips' own root-space x and z vanish, y is the hip height, and
    // (cos, sin) is a unit vector.
    for (int t = 0; t < kShape.frames(); ++t) {
      const double* row = s.data() + t * m.layout.static_size();
      const double* hip = row + 4 + 3 * m.profile.hip;
      CHECK(std::abs(hip[0]) < 1e-9);
      CHECK(std::abs(hip[2]) < 1e-9);
      CHECK(hip[1] == Approx(m.global.position(kFirst + t, m.profile.hip).y));
      CHECK(row[2] * row[2] + row[3] * row[3] == Approx(1.0));
    }
  }
}

TEST_CASE("features do not change when the clip is moved on the ground and turned") {
  for (const Motion& m : all_clips()) {
    INFO(m.profile.name);
    const Motion turned = load_clip(moved(m.clip, 2.3, 517.0, -341.0));
    const std::vector<double> a = window_statics(m), b = window_statics(turned);
    CHECK(max_difference(a, b) < 1e-9);
    for (VelocityMode mode : {VelocityMode::Paper, VelocityMode::Causal})
      CHECK(max_difference(input_features(a, m.layout, kShape, mode),
                           input_features(b, m.layout, kShape, mode)) < 1e-9);
    // The trajectory itself does move.
    CHECK(std::abs(window_reference(turned).x - window_reference(m).x) > 1.0);
  }
  // Root-space joint features are independent of the reference; root features are not.
  const Motion m = lafan();
  const std::vector<double> a = window_statics(m);
  const std::vector<double> b =
      static_features(m.global, kFirst, kShape.frames(), m.profile, Trajectory{13.0, -7.0, 0.4});
  for (std::size_t i = 0; i < a.size(); ++i) {
    const bool root = i % static_cast<std::size_t>(m.layout.static_size()) < 4;
    if (!root) REQUIRE(a[i] == b[i]);
  }
  CHECK(max_difference(a, b) > 1.0);
}

TEST_CASE("features -> reconstruct -> FK reproduces LaFAN1 and Bandai Namco clips") {
  for (const Motion& m : all_clips()) {
    INFO(m.profile.name << ", " << m.clip.frames() << " frames");
    const Trajectory reference = window_reference(m);
    const std::vector<double> s = static_features(m.global, 0, m.clip.frames(), m.profile, reference);
    const Poses local = reconstruct(s.data(), m.clip.frames(), m.clip.skeleton, m.profile,
                                    reference, own_offsets(m.clip));
    const Poses global = forward_kinematics(m.clip.skeleton, local);
    const double position_error = max_position_error(global, m.global);
    const double rotation_error = max_rotation_error(global, m.global);
    INFO("global position error " << position_error << " cm, rotation error " << rotation_error);
    CHECK(position_error < 1e-3);
    CHECK(rotation_error < 1e-5);
    // The local poses themselves come back too (the hip's local position included).
    CHECK(max_position_error(local, m.clip.local) < 1e-3);
    CHECK(max_rotation_error(local, m.clip.local) < 1e-5);
    for (const dquat& q : local.rotations) REQUIRE(std::abs(glm::length(q) - 1.0) < 1e-12);
  }
}

TEST_CASE("reconstruct tolerates non-unit cos/sin and unnormalised 6D") {
  const Motion m = lafan();
  const Trajectory reference = window_reference(m);
  std::vector<double> s = window_statics(m);
  const Poses exact = reconstruct(s.data(), kShape.frames(), m.clip.skeleton, m.profile, reference,
                                  own_offsets(m.clip));
  const int S = m.layout.static_size();
  for (int t = 0; t < kShape.frames(); ++t)
    for (int k = 0; k < S; ++k)
      if (k == 2 || k == 3 || k >= 4 + 3 * m.layout.joints) s[t * S + k] *= 1.7;  // scale only
  const Poses scaled = reconstruct(s.data(), kShape.frames(), m.clip.skeleton, m.profile, reference,
                                   own_offsets(m.clip));
  CHECK(max_position_error(scaled, exact) < 1e-9);
  CHECK(max_rotation_error(scaled, exact) < 1e-12);
}

TEST_CASE("velocity modes: paper forward differences and the causal alternative") {
  const Motion m = lafan();
  const std::vector<double> s = window_statics(m);
  const std::vector<double> paper = input_features(s, m.layout, kShape, VelocityMode::Paper);
  const std::vector<double> causal = input_features(s, m.layout, kShape, VelocityMode::Causal);
  const int S = m.layout.static_size(), I = m.layout.input_size(), J9 = 9 * m.layout.joints;
  // Velocity number v of token t, with its static number: root (v < 4) or joint.
  const auto vel = [&](const std::vector<double>& x, int t, int v) {
    return x[t * I + (v < 4 ? 4 + v : 8 + J9 + (v - 4))];
  };
  const auto stat = [&](const std::vector<double>& x, int t, int v) {
    return x[t * I + (v < 4 ? v : 8 + (v - 4))];
  };
  const auto diff = [&](int b, int a, int v) { return s[b * S + v] - s[a * S + v]; };

  for (int t = 0; t < kShape.tokens(); ++t) {
    INFO("token " << t);
    const bool context = t < kShape.context;
    int differing = 0;
    for (int v = 0; v < S; ++v) {
      // Static blocks: the same in both modes, and the token's own static row.
      REQUIRE(stat(paper, t, v) == s[t * S + v]);
      REQUIRE(stat(causal, t, v) == s[t * S + v]);
      // Paper: forward differences at every token (the statistics see missing tokens too).
      REQUIRE(vel(paper, t, v) == diff(t + 1, t, v));
      if (context && t >= 1) {
        REQUIRE(vel(causal, t, v) == diff(t, t - 1, v));
        REQUIRE(vel(causal, t, v) == vel(paper, t - 1, v));  // causal v_t == paper v_{t−1}
        differing += vel(causal, t, v) != vel(paper, t, v);
      } else {
        REQUIRE(vel(causal, t, v) == vel(paper, t, v));  // frame 0, missing and target
      }
    }
    if (context && t >= 1) CHECK(differing > S / 2);
  }
}

TEST_CASE("the paper mode's start key velocity leaks the first missing frame; causal does not") {
  const Motion m = lafan();
  // Change the ground truth of frame C (the first missing frame) only: bend a knee, shift
  // the hips.
  Clip changed = m.clip;
  const int frame = kFirst + kShape.context;
  changed.local.rotation(frame, 2) = axis_quat(Axis::Z, 25.0) * changed.local.rotation(frame, 2);
  changed.local.position(frame, 0) += dvec3(4.0, 1.0, -3.0);
  const Motion n = load_clip(changed);
  const std::vector<double> a = window_statics(m), b = window_statics(n);
  REQUIRE(max_difference(a, b) > 1e-3);

  for (VelocityMode mode : {VelocityMode::Paper, VelocityMode::Causal}) {
    INFO(to_string(mode));
    const FeatureStats stats = clip_stats(m, mode);
    const std::vector<float> x = normalised_input(a, m.layout, kShape, mode, stats);
    const std::vector<float> y = normalised_input(b, m.layout, kShape, mode, stats);
    const int I = m.layout.input_size();
    double change = 0.0;
    for (std::size_t i = 0; i < x.size(); ++i) {
      if (x[i] != y[i]) CHECK(static_cast<int>(i) / I == kShape.context - 1);  // only the start key
      change = std::max(change, static_cast<double>(std::abs(x[i] - y[i])));
    }
    if (mode == VelocityMode::Paper)
      CHECK(change > 0.1);
    else
      CHECK(change == 0.0);
  }
}

TEST_CASE("statistics: population mean and std in double, epsilon-guarded") {
  const Motion m = bandai(kBandai[0]);
  const int I = m.layout.input_size(), O = m.layout.output_size();
  std::vector<double> inputs, outputs;
  FeatureStatsAccumulator acc(m.layout);
  for (int first = 0; first + kShape.frames() <= m.clip.frames(); first += 7) {
    const std::vector<double> s = window_statics(m, first);
    const std::vector<double> x = input_features(s, m.layout, kShape, VelocityMode::Causal);
    acc.add(x.data(), s.data(), kShape.tokens());
    inputs.insert(inputs.end(), x.begin(), x.end());
    outputs.insert(outputs.end(), s.begin(), s.begin() + kShape.tokens() * O);
  }
  const FeatureStats stats = acc.finish();
  REQUIRE(stats.input_mean.size() == static_cast<std::size_t>(I));
  REQUIRE(stats.output_std.size() == static_cast<std::size_t>(O));

  // Two passes, straight from the definition.
  const auto check = [](const std::vector<double>& rows, int width, const std::vector<double>& mean,
                        const std::vector<double>& std) {
    const std::size_t n = rows.size() / static_cast<std::size_t>(width);
    for (int k = 0; k < width; ++k) {
      double sum = 0.0, sq = 0.0;
      for (std::size_t r = 0; r < n; ++r) sum += rows[r * width + k];
      const double mu = sum / static_cast<double>(n);
      for (std::size_t r = 0; r < n; ++r) sq += (rows[r * width + k] - mu) * (rows[r * width + k] - mu);
      const double sd = std::sqrt(sq / static_cast<double>(n));
      REQUIRE(mean[k] == Approx(mu).margin(1e-9));
      REQUIRE(std[k] == Approx(std::max(sd, FeatureStats::kMinStd)).epsilon(1e-7).margin(1e-9));
    }
  };
  check(inputs, I, stats.input_mean, stats.input_std);
  check(outputs, O, stats.output_mean, stats.output_std);

  // The hips' root-space x is identically 0: its std is the guard, in both blocks.
  const int hip_x = 4 + 3 * m.profile.hip;
  CHECK(stats.output_std[hip_x] == FeatureStats::kMinStd);
  CHECK(stats.input_std[8 + 3 * m.profile.hip] == FeatureStats::kMinStd);
  CHECK(stats.input_std[8 + 9 * m.layout.joints + 3 * m.profile.hip] == FeatureStats::kMinStd);
  CHECK_THROWS_AS(FeatureStatsAccumulator(m.layout).finish(), Error);
}

TEST_CASE("normalised input and output; missing tokens are exactly zero") {
  const Motion m = lafan();
  const std::vector<double> s = window_statics(m);
  const int I = m.layout.input_size(), O = m.layout.output_size();
  for (VelocityMode mode : {VelocityMode::Paper, VelocityMode::Causal}) {
    INFO(to_string(mode));
    const FeatureStats stats = clip_stats(m, mode);
    const std::vector<double> raw = input_features(s, m.layout, kShape, mode);
    const std::vector<float> x = normalised_input(s, m.layout, kShape, mode, stats);
    REQUIRE(x.size() == raw.size());
    for (int t = 0; t < kShape.tokens(); ++t) {
      const bool missing = t >= kShape.context && t < kShape.target();
      for (int k = 0; k < I; ++k) {
        const float v = x[t * I + k];
        if (missing)
          REQUIRE(v == 0.0f);
        else
          REQUIRE(v == Approx((raw[t * I + k] - stats.input_mean[k]) / stats.input_std[k]).margin(1e-5));
      }
    }
    // Output: every token's static row, and denormalise undoes it to float precision.
    const std::vector<float> y = normalised_output(s, m.layout, kShape, stats);
    REQUIRE(y.size() == static_cast<std::size_t>(kShape.tokens() * O));
    const std::vector<double> back = denormalise_output(y.data(), kShape.tokens(), m.layout, stats);
    for (int i = 0; i < kShape.tokens() * O; ++i) {
      const int k = i % O;
      REQUIRE(y[i] == Approx((s[i] - stats.output_mean[k]) / stats.output_std[k]).margin(1e-5));
      const double tolerance = 2e-7 * stats.output_std[k] * (1.0 + std::abs(y[i]));
      REQUIRE(std::abs(back[i] - s[i]) <= tolerance);
    }
    // And the float round trip still reconstructs the motion closely.
    const Poses local = reconstruct(back.data(), kShape.tokens(), m.clip.skeleton, m.profile,
                                    window_reference(m), own_offsets(m.clip));
    CHECK(max_position_error(forward_kinematics(m.clip.skeleton, local),
                             m.global.slice(kFirst, kShape.tokens())) < 1e-4);
  }
  // Velocity statistics depend on the mode, static ones do not.
  const FeatureStats paper = clip_stats(m, VelocityMode::Paper), causal = clip_stats(m, VelocityMode::Causal);
  CHECK(paper.output_mean == causal.output_mean);
  for (int k = 0; k < I; ++k)
    if (!is_velocity(m.layout, k)) REQUIRE(paper.input_mean[k] == causal.input_mean[k]);
}

TEST_CASE("the interpolation-residual output: the missing rows less the gap's blend, decoded back") {
  const Motion m = lafan();
  const std::vector<double> s = window_statics(m);
  const int O = m.layout.output_size(), C = kShape.context, T = kShape.target(), M = kShape.missing;
  const FeatureStats stats = clip_stats(m, VelocityMode::Causal);
  const std::vector<double> blend = interpolated_gap(s, m.layout, kShape);
  REQUIRE(blend.size() == static_cast<std::size_t>(M * O));
  for (int i = 0; i < M; ++i)
    for (int k = 0; k < O; ++k) {
      const double w = (i + 1.0) / (M + 1.0);
      REQUIRE(blend[i * O + k] == Approx((1 - w) * s[(C - 1) * O + k] + w * s[T * O + k]).margin(1e-12));
    }
  const std::vector<float> absolute = normalised_output(s, m.layout, kShape, stats);
  const std::vector<float> residual = normalised_output(s, m.layout, kShape, stats, OutputMode::InterpolationResidual);
  double largest = 0;
  for (int t = 0; t < kShape.tokens(); ++t)
    for (int k = 0; k < O; ++k) {
      const float r = residual[t * O + k];
      if (t < C || t >= T) {
        REQUIRE(r == absolute[t * O + k]);  // the keys' rows do not change
      } else {
        REQUIRE(r == Approx((s[t * O + k] - blend[(t - C) * O + k]) / stats.output_std[k]).margin(1e-5));
        largest = std::max(largest, static_cast<double>(std::abs(r)));
      }
    }
  CHECK(largest > 0.1);  // a real gap: the blend is not the motion
  // decode_gap inverts both modes; the residual mode reads only rows C − 1 and T of the statics.
  std::vector<double> keys_only(s.size(), std::nan(""));
  std::copy(s.begin() + (C - 1) * O, s.begin() + C * O, keys_only.begin() + (C - 1) * O);
  std::copy(s.begin() + T * O, s.begin() + (T + 1) * O, keys_only.begin() + T * O);
  for (OutputMode mode : {OutputMode::Absolute, OutputMode::InterpolationResidual}) {
    INFO(to_string(mode));
    const std::vector<float>& y = mode == OutputMode::Absolute ? absolute : residual;
    const std::vector<double> back = decode_gap(y.data() + C * O, keys_only, m.layout, kShape, stats, mode);
    REQUIRE(back.size() == static_cast<std::size_t>(M * O));
    for (int i = 0; i < M * O; ++i) REQUIRE(back[i] == Approx(s[C * O + i]).margin(1e-5 * stats.output_std[i % O]));
  }
  CHECK(parse_output_mode("interpolation-residual") == OutputMode::InterpolationResidual);
  CHECK(parse_output_mode(to_string(OutputMode::Absolute)) == OutputMode::Absolute);
  CHECK_THROWS_WITH(parse_output_mode("delta"), Catch::Contains("'delta'") && Catch::Contains("interpolation-residual"));
}

// One joint, 2 context frames, a gap of 8 and the target, every key at rest (the window's
// static rows), with unit statistics: the decoded rows are the residual plus the blend.
struct OneJointGap {
  FeatureLayout layout{1};
  WindowShape shape{2, 8};
  int O = layout.output_size();
  FeatureStats stats;
  std::vector<double> statics;
  OneJointGap() : statics(static_cast<std::size_t>(shape.tokens() * O), 0.0) {
    stats.output_mean.assign(O, 0.0);
    stats.output_std.assign(O, 1.0);
    stats.input_mean.assign(static_cast<std::size_t>(layout.input_size()), 0.0);
    stats.input_std.assign(static_cast<std::size_t>(layout.input_size()), 1.0);
    for (int t = 0; t < shape.tokens(); ++t) {
      double* six = statics.data() + t * O + 7;  // root 4, position 3, then the 6D
      six[0] = 1, six[3] = 1;                    // columns (1, 0, 0) and (0, 1, 0): at rest
      statics[t * O + 2] = 1;                    // cos of the root's yaw
    }
  }
};

namespace {
// The largest step, in degrees, of a gap's decoded angles from the start key (at 0) through
// them to the target (at 0).
double largest_step(const std::vector<double>& degrees) {
  double step = std::abs(degrees.front());
  for (std::size_t i = 1; i < degrees.size(); ++i) step = std::max(step, std::abs(degrees[i] - degrees[i - 1]));
  return std::max(step, std::abs(degrees.back()));
}
}  // namespace

TEST_CASE("decoding limits how fast a rotation twists about its bone; slow twists are kept") {
  // Decoded rotations twist about the bone (the first column, +X) by the angles given: a flip
  // of 170 degrees within a frame, and back.
  const OneJointGap gap;
  const auto& [layout, shape, O, stats, statics] = gap;
  const auto decoded_twists = [&](const std::vector<double>& degrees) {
    std::vector<float> residual(static_cast<std::size_t>(shape.missing * O), 0.0f);
    for (int i = 0; i < shape.missing; ++i) {
      const double a = degrees[i] * 3.14159265358979 / 180.0;
      float* six = residual.data() + i * O + 7;
      six[3] = static_cast<float>(std::cos(a) - 1.0);  // column 1 = (0, cos a, sin a)
      six[5] = static_cast<float>(std::sin(a));
    }
    const std::vector<double> rows = decode_gap(residual.data(), statics, layout, shape, stats, OutputMode::InterpolationResidual);
    std::vector<double> out;
    for (int i = 0; i < shape.missing; ++i) out.push_back(std::atan2(rows[i * O + 7 + 5], rows[i * O + 7 + 3]) * 180.0 / 3.14159265358979);
    return out;
  };
  const std::vector<double> flip = decoded_twists({0, 0, 0, 170, 170, 170, 0, 0});
  CHECK(largest_step(flip) <= 30.0 + 1e-6);  // kTwistRate
  CHECK(flip[4] > 30.0);  // it still turns toward the network's twist
  const std::vector<double> slow = {10, 20, 30, 40, 40, 30, 20, 10};
  const std::vector<double> kept = decoded_twists(slow);
  for (int i = 0; i < 8; ++i) CHECK(kept[i] == Approx(slow[i]).margin(1e-4));
}

TEST_CASE("decoding bridges rotations whose 6D collapsed; confident fast turns are kept") {
  // The decoded rotation turns about +Z (a swing of the bone, the first column) by the angles
  // given, each row's two columns scaled by `span`.
  const OneJointGap gap;
  const auto& [layout, shape, O, stats, statics] = gap;
  const auto decoded = [&](const std::vector<double>& degrees, const std::vector<double>& span) {
    std::vector<float> residual(static_cast<std::size_t>(shape.missing * O), 0.0f);
    for (int i = 0; i < shape.missing; ++i) {
      const double a = degrees[i] * 3.14159265358979 / 180.0, s = span[i];
      float* six = residual.data() + i * O + 7;  // (m00, m01, m10, m11, m20, m21) less the blend's (1, 0, 0, 1, 0, 0)
      six[0] = static_cast<float>(s * std::cos(a) - 1.0), six[1] = static_cast<float>(-s * std::sin(a));
      six[2] = static_cast<float>(s * std::sin(a)), six[3] = static_cast<float>(s * std::cos(a) - 1.0);
    }
    const std::vector<double> rows = decode_gap(residual.data(), statics, layout, shape, stats, OutputMode::InterpolationResidual);
    std::vector<double> out;  // the decoded turn about +Z, degrees
    for (int i = 0; i < shape.missing; ++i) out.push_back(std::atan2(rows[i * O + 7 + 2], rows[i * O + 7]) * 180.0 / 3.14159265358979);
    return out;
  };
  // A collapse in the middle (span 0.1): the network's noise there flips the bone by 120 and
  // -100 degrees. It is bridged from the sure frames around it, which keep their own turn.
  const std::vector<double> sure = {5, 10, 15, 0, 0, 0, 15, 10}, spans = {1, 1, 1, 0.1, 0.1, 0.1, 1, 1};
  const std::vector<double> flip = decoded({5, 10, 15, 120, -100, 150, 15, 10}, spans);
  CHECK(largest_step(flip) <= 45.0 + 1e-6);
  for (int i : {0, 1, 2, 6, 7}) CHECK(flip[i] == Approx(sure[i]).margin(1e-6));
  for (int i : {3, 4, 5}) CHECK(flip[i] == Approx(15.0).margin(1e-6));  // between 15 and 15
  // A confident turn of 60 degrees a frame is a rotation the network is sure of: kept.
  const std::vector<double> fast = {60, 120, 180 - 1e-3, 120, 60, 30, 20, 10};
  const std::vector<double> kept = decoded(fast, std::vector<double>(8, 1.0));
  for (int i = 0; i < 8; ++i) CHECK(kept[i] == Approx(fast[i]).margin(1e-4));
  // The same turn half sure (span 0.45, a degenerate row): its 60-degree steps are bridged.
  CHECK(largest_step(decoded(fast, std::vector<double>(8, 0.45))) <= 45.0 + 1e-6);
}

TEST_CASE("decoding spreads the root's unsure turn evenly, the way the network turned; a sure turn is kept") {
  // The decoded root turns by the angles given, each row's (cos, sin) scaled by `span`; the
  // keys face the same way, so the gap's blend is (1, 0) throughout.
  const OneJointGap gap;
  const auto& [layout, shape, O, stats, statics] = gap;
  const auto decoded = [&](const std::vector<double>& degrees, const std::vector<double>& span) {
    std::vector<float> residual(static_cast<std::size_t>(shape.missing * O), 0.0f);
    for (int i = 0; i < shape.missing; ++i) {
      const double a = degrees[i] * 3.14159265358979 / 180.0;
      residual[i * O + 2] = static_cast<float>(span[i] * std::cos(a) - 1.0);
      residual[i * O + 3] = static_cast<float>(span[i] * std::sin(a));
    }
    const std::vector<double> rows = decode_gap(residual.data(), statics, layout, shape, stats, OutputMode::InterpolationResidual);
    std::vector<double> out;  // the decoded yaw, degrees
    for (int i = 0; i < shape.missing; ++i) out.push_back(std::atan2(rows[i * O + 3], rows[i * O + 2]) * 180.0 / 3.14159265358979);
    return out;
  };
  // Unsure in the middle (span 0.1), the network spins on by 70, 70, 30 degrees, then comes
  // back: from 30 to 40 it turned +10 in all. The run is bridged with those 10 degrees, evenly.
  const std::vector<double> spun = decoded({10, 20, 30, 100, 170, -160, 40, 20}, {1, 1, 1, 0.1, 0.1, 0.1, 1, 1});
  const std::vector<double> expected = {10, 20, 30, 32.5, 35, 37.5, 40, 20};
  for (int i = 0; i < 8; ++i) CHECK(spun[i] == Approx(expected[i]).margin(1e-4));
  // A confident turn of 60 degrees a frame is kept.
  const std::vector<double> fast = {60, 120, 180 - 1e-3, -120, -60, -30, -20, -10};
  const std::vector<double> kept = decoded(fast, std::vector<double>(8, 1.0));
  for (int i = 0; i < 8; ++i) CHECK(kept[i] == Approx(fast[i]).margin(1e-4));
  // The same turn half sure: its 60-degree steps are spread within 45 degrees a frame, still
  // turning the network's way (through 180, not back through 0).
  const std::vector<double> spread = decoded(fast, std::vector<double>(8, 0.45));
  double largest = std::abs(spread.front());
  for (int i = 1; i < 8; ++i) largest = std::max(largest, std::abs(std::remainder(spread[i] - spread[i - 1], 360.0)));
  CHECK(largest <= 45.0 + 1e-6);
  CHECK(std::abs(spread[3]) > 90.0);
}

TEST_CASE("velocity mode names and argument errors") {
  CHECK(to_string(VelocityMode::Paper) == "paper");
  CHECK(to_string(VelocityMode::Causal) == "causal");
  CHECK(parse_velocity_mode("paper") == VelocityMode::Paper);
  CHECK(parse_velocity_mode("causal") == VelocityMode::Causal);
  CHECK_THROWS_AS(parse_velocity_mode("forward"), Error);

  const Motion m = lafan();
  const Trajectory reference = window_reference(m);
  CHECK_THROWS_AS(static_features(m.global, m.clip.frames() - 5, 10, m.profile, reference), Error);
  std::vector<double> s = window_statics(m);
  s.pop_back();
  CHECK_THROWS_AS(input_features(s, m.layout, kShape, VelocityMode::Paper), Error);
  CHECK_THROWS_AS(normalised_input(window_statics(m), m.layout, kShape, VelocityMode::Paper, FeatureStats{}),
                  Error);
  std::vector<dvec3> offsets = own_offsets(m.clip);
  offsets.pop_back();
  CHECK_THROWS_AS(reconstruct(s.data(), 1, m.clip.skeleton, m.profile, reference, offsets), Error);
}
