// Windows to tokens and back (model_io.hpp): which frames the input reads, the ground truth's
// output reproducing the missing frames, re-referencing, and the round trip as a benchmark
// method scoring ~0.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "silk/benchmark.hpp"
#include "silk/bvh.hpp"
#include "silk/error.hpp"
#include "silk/features.hpp"
#include "silk/kinematics.hpp"
#include "silk/model_io.hpp"
#include "silk/profile.hpp"
#include "test_support.hpp"

using namespace silk;

namespace {

const std::string kBandai =
    "bandai/Bandai-Namco-Research-Motiondataset-2/data/dataset-2_walk-turn-left_normal_003.bvh";
const std::string kLafan = "lafan1-excerpts/run1_subject5__frames0-1799.bvh";
const WindowShape kShape{10, 20};
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

struct Motion {
  Clip clip;
  SkeletonProfile profile;
  FeatureLayout layout;
};

Motion load(const std::string& path) {
  Clip clip = read_bvh_file(path);
  make_rotations_continuous(clip.local);
  const SkeletonProfile profile = match_profile(clip.skeleton);
  const FeatureLayout layout{clip.skeleton.size()};
  return {std::move(clip), profile, layout};
}
std::vector<Motion> both_skeletons() {
  std::vector<Motion> out;
  out.push_back(load(test::unpacked_data(kBandai)));
  out.push_back(load(test::shared_data(kLafan)));
  return out;
}

// Statistics over the clip's windows of kShape at offset 5, as the trainer gathers them.
FeatureStats clip_stats(const Motion& m, VelocityMode mode) {
  FeatureStatsAccumulator acc(m.layout);
  for (int first : window_starts(m.clip.frames(), kShape.frames(), 5))
    accumulate_window(acc, window_statics(m.clip.local.slice(first, kShape.frames()), m.clip.skeleton, m.profile, kShape),
                      m.layout, kShape, mode);
  return acc.finish();
}

// Every number of frames [first, end) replaced by NaN.
void poison(Poses& w, int first, int end) {
  for (int f = first; f < end; ++f)
    for (int j = 0; j < w.joints; ++j) {
      w.rotation(f, j) = dquat(kNaN, kNaN, kNaN, kNaN);
      w.position(f, j) = dvec3(kNaN);
    }
}

bool same_frame(const Poses& a, const Poses& b, int f) {
  for (int j = 0; j < a.joints; ++j)
    if (a.rotation(f, j) != b.rotation(f, j) || a.position(f, j) != b.position(f, j)) return false;
  return true;
}

}  // namespace

TEST_CASE("window_statics: the clip's features relative to the last context frame") {
  for (const Motion& m : both_skeletons()) {
    INFO(m.profile.name);
    const int first = 40;
    const Poses global = forward_kinematics(m.clip.skeleton, m.clip.local);
    const Trajectory reference = trajectory(global, first + kShape.context - 1, m.profile);
    const std::vector<double> expected = static_features(global, first, kShape.frames(), m.profile, reference);
    // Frames past the window's shape are ignored.
    const Poses window = m.clip.local.slice(first, kShape.frames() + 7);
    CHECK(window_statics(window, m.clip.skeleton, m.profile, kShape) == expected);
    const Trajectory r = window_reference(window, m.clip.skeleton, m.profile, kShape);
    CHECK(r.x == reference.x);
    CHECK(r.yaw == reference.yaw);
    CHECK_THROWS_WITH(window_statics(m.clip.local.slice(first, kShape.frames() - 1), m.clip.skeleton, m.profile, kShape),
                      Catch::Contains("needs 32 frames"));
  }
}

TEST_CASE("model_input reads only the context, the target and the frame after it") {
  const Motion m = load(test::unpacked_data(kBandai));
  const Skeleton& sk = m.clip.skeleton;
  const Poses window = m.clip.local.slice(30, kShape.frames());
  const int C = kShape.context, T = kShape.target();
  for (VelocityMode mode : {VelocityMode::Causal, VelocityMode::Paper}) {
    INFO(to_string(mode));
    const FeatureStats stats = clip_stats(m, mode);
    const std::vector<float> clean = model_input(window, sk, m.profile, kShape, mode, stats);
    REQUIRE(clean.size() == static_cast<std::size_t>(kShape.tokens() * m.layout.input_size()));
    CHECK(clean == normalised_input(window_statics(window, sk, m.profile, kShape), m.layout, kShape, mode, stats));

    // The paper mode reads frame C by definition (the start key's forward velocity).
    Poses blanked = window;
    poison(blanked, mode == VelocityMode::Paper ? C + 1 : C, T);
    CHECK(model_input(blanked, sk, m.profile, kShape, mode, stats) == clean);

    for (int f : {0, C - 1, T, T + 1}) {
      Poses broken = window;
      poison(broken, f, f + 1);
      CHECK_THROWS_WITH(model_input(broken, sk, m.profile, kShape, mode, stats),
                        Catch::Contains("frame " + std::to_string(f) + " of the window is not finite"));
    }
  }
  // Without frame C the paper mode refuses, saying why; the causal mode does not need it.
  Poses gap = window;
  poison(gap, C, T);
  CHECK_THROWS_WITH(model_input(gap, sk, m.profile, kShape, VelocityMode::Paper, clip_stats(m, VelocityMode::Paper)),
                    Catch::Contains("paper velocity mode") && Catch::Contains("frame 10") &&
                        Catch::Contains("causal"));
  CHECK_NOTHROW(model_input(gap, sk, m.profile, kShape, VelocityMode::Causal, clip_stats(m, VelocityMode::Causal)));
}

TEST_CASE("the ground truth's output written by apply_model_output reproduces the missing frames") {
  for (const Motion& m : both_skeletons())
  for (OutputMode mode : {OutputMode::Absolute, OutputMode::InterpolationResidual}) {
    INFO(m.profile.name << ", " << to_string(mode));
    const Skeleton& sk = m.clip.skeleton;
    const FeatureStats stats = clip_stats(m, VelocityMode::Causal);
    const int C = kShape.context, T = kShape.target(), hip = m.profile.hip;
    for (int first : {0, 55, 100}) {
      INFO("window at frame " << first);
      const Poses truth = m.clip.local.slice(first, kShape.frames());
      const std::vector<float> output =
          normalised_output(window_statics(truth, sk, m.profile, kShape), m.layout, kShape, stats, mode);
      // What a method gets: the gap's rotations and the hip's position blanked (benchmark.cpp).
      Poses w = truth;
      for (int f = C; f < T; ++f) {
        for (int j = 0; j < w.joints; ++j) w.rotation(f, j) = dquat(kNaN, kNaN, kNaN, kNaN);
        w.position(f, hip) = dvec3(kNaN);
      }
      apply_model_output(w, sk, m.profile, kShape, output.data(), stats, mode);

      double rotation_error = 0, position_error = 0;
      for (int f = 0; f < w.frames; ++f) {
        if (f < C || f >= T) {
          REQUIRE(same_frame(w, truth, f));
          continue;
        }
        for (int j = 0; j < w.joints; ++j) {
          // The sign chain continues the one of the clip: the same quaternion, not its negative.
          rotation_error = std::max(rotation_error, glm::length(w.rotation(f, j) - truth.rotation(f, j)));
          if (j != hip) REQUIRE(w.position(f, j) == truth.position(f, j));
        }
        position_error = std::max(position_error, glm::distance(w.position(f, hip), truth.position(f, hip)));
      }
      INFO("rotation error " << rotation_error << ", hip position error " << position_error << " cm");
      CHECK(rotation_error < 1e-5);   // float32 tokens: ~1e-7 relative
      CHECK(position_error < 1e-3);
      // And FK of the filled window is the truth's, the whole skeleton.
      const Poses a = forward_kinematics(sk, w), b = forward_kinematics(sk, truth);
      for (std::size_t i = 0; i < a.positions.size(); ++i) REQUIRE(glm::distance(a.positions[i], b.positions[i]) < 1e-3);
    }
  }
}

TEST_CASE("a zero interpolation-residual output moves the root along the line between the keys") {
  const Motion m = load(test::unpacked_data(kBandai));
  const Skeleton& sk = m.clip.skeleton;
  const FeatureStats stats = clip_stats(m, VelocityMode::Causal);
  const int C = kShape.context, T = kShape.target(), M = kShape.missing, S = m.layout.static_size();
  const std::vector<float> zeros(static_cast<std::size_t>(kShape.tokens() * S), 0.0f);
  Poses w = m.clip.local.slice(40, kShape.frames());
  const std::vector<double> keys = window_statics(w, sk, m.profile, kShape);
  apply_model_output(w, sk, m.profile, kShape, zeros.data(), stats, OutputMode::InterpolationResidual);
  const std::vector<double> filled = window_statics(w, sk, m.profile, kShape);
  double travelled = 0;
  for (int i = 0; i < M; ++i) {
    const double t = (i + 1.0) / (M + 1.0);
    for (int k : {0, 1}) {  // the root's ground position in the reference frame
      const double expected = (1 - t) * keys[(C - 1) * S + k] + t * keys[T * S + k];
      REQUIRE(filled[(C + i) * S + k] == Approx(expected).margin(1e-3));
    }
    travelled = std::max(travelled, std::abs(filled[(C + i) * S] - filled[(C - 1) * S]));
  }
  CHECK(travelled > 1.0);  // the window moves: the blend is not a copy of a key
  // The absolute mode's zeros are the mean pose instead: not the blend.
  Poses mean = m.clip.local.slice(40, kShape.frames());
  apply_model_output(mean, sk, m.profile, kShape, zeros.data(), stats, OutputMode::Absolute);
  const std::vector<double> mean_rows = window_statics(mean, sk, m.profile, kShape);
  CHECK(std::abs(mean_rows[C * S] - filled[C * S]) > 1e-2);
}

TEST_CASE("apply_model_output refuses a short window and a hip without finite ancestors") {
  const Motion m = load(test::unpacked_data(kBandai));
  const FeatureStats stats = clip_stats(m, VelocityMode::Causal);
  const std::vector<float> zeros(static_cast<std::size_t>(kShape.tokens() * m.layout.output_size()), 0.0f);
  Poses short_window = m.clip.local.slice(0, kShape.frames() - 1);
  CHECK_THROWS_AS(apply_model_output(short_window, m.clip.skeleton, m.profile, kShape, zeros.data(), stats, OutputMode::Absolute), Error);
  Poses w = m.clip.local.slice(0, kShape.frames());
  REQUIRE(m.clip.skeleton.joints[m.profile.hip].parent == 0);  // Bandai: Hips below joint_Root
  w.position(kShape.context + 3, 0) = dvec3(kNaN);
  CHECK_THROWS_WITH(apply_model_output(w, m.clip.skeleton, m.profile, kShape, zeros.data(), stats, OutputMode::Absolute),
                    Catch::Contains("joint_Root") && Catch::Contains("frame 13"));
  Poses no_reference = m.clip.local.slice(0, kShape.frames());
  no_reference.rotation(kShape.context - 1, 0) = dquat(kNaN, kNaN, kNaN, kNaN);
  CHECK_THROWS_WITH(apply_model_output(no_reference, m.clip.skeleton, m.profile, kShape, zeros.data(), stats, OutputMode::Absolute),
                    Catch::Contains("frame 9"));
  // A residual output needs the target it blends towards.
  Poses no_target = m.clip.local.slice(0, kShape.frames());
  no_target.rotation(kShape.target(), 3) = dquat(kNaN, kNaN, kNaN, kNaN);
  const Poses before = no_target;
  CHECK_THROWS_WITH(apply_model_output(no_target, m.clip.skeleton, m.profile, kShape, zeros.data(), stats,
                                       OutputMode::InterpolationResidual),
                    Catch::Contains("frame " + std::to_string(kShape.target())) && Catch::Contains("blend"));
  for (int f = kShape.context; f < kShape.target(); ++f)  // refused before anything was written
    REQUIRE(same_frame(no_target, before, f));
  // Zeros (the mean pose) with a mismatched statistics size are refused too.
  FeatureStats wrong = stats;
  wrong.output_std.pop_back();
  Poses ok = m.clip.local.slice(0, kShape.frames());
  CHECK_THROWS_AS(apply_model_output(ok, m.clip.skeleton, m.profile, kShape, zeros.data(), wrong, OutputMode::Absolute), Error);
}

TEST_CASE("rebase_statics gives the features of a window cropped at another start") {
  for (const Motion& m : both_skeletons()) {
    INFO(m.profile.name);
    const WindowShape big{10, 38};  // 50 frames, as the facts' training windows
    const int first = 20;
    const std::vector<double> statics = window_statics(m.clip.local.slice(first, big.frames()), m.clip.skeleton, m.profile, big);
    const int S = m.layout.static_size();
    for (int crop : {0, 7, 18}) {
      INFO("crop at " << crop);
      std::vector<double> rebased(statics.begin() + crop * S, statics.begin() + (crop + kShape.frames()) * S);
      rebase_statics(rebased.data(), kShape.frames(), m.layout, kShape.context - 1);
      const std::vector<double> direct =
          window_statics(m.clip.local.slice(first + crop, kShape.frames()), m.clip.skeleton, m.profile, kShape);
      double e = 0;
      for (std::size_t i = 0; i < direct.size(); ++i) e = std::max(e, std::abs(rebased[i] - direct[i]));
      CHECK(e < 1e-9);
      if (crop == 0) CHECK(rebased == direct);  // the identity is exact
    }
  }
  std::vector<double> rows(static_cast<std::size_t>(FeatureLayout{2}.static_size()), 0.0);
  CHECK_THROWS_AS(rebase_statics(rows.data(), 1, FeatureLayout{2}, 1), Error);
  CHECK_THROWS_WITH(rebase_statics(rows.data(), 1, FeatureLayout{2}, 0), Catch::Contains("root orientation"));
}

TEST_CASE("the ground truth through model_input and apply_model_output scores ~0 on the Bandai benchmark") {
  // The sample clips: 002 and 003 train, 001 test (takes), as `silk benchmark bandai` splits them.
  std::vector<std::string> train, test_files;
  for (const std::string& f : test::list_files(test::source_path("samples/bandai"), ".bvh"))
    (bandai_split(f) == BandaiSplit::Train ? train : test_files).push_back(f);
  REQUIRE(train.size() == 4);
  REQUIRE(test_files.size() == 2);
  Protocol protocol;
  protocol.name = "bandai";
  const BenchmarkStats bstats = compute_stats(train, protocol);
  const Dataset test = load_dataset(test_files);
  const std::vector<Poses> windows = test_windows(test, protocol, bstats);
  REQUIRE(windows.size() >= 4);

  // Feature statistics of the truth windows themselves (any valid statistics would do).
  const FeatureLayout layout{test.skeleton.size()};
  FeatureStatsAccumulator acc(layout);
  const WindowShape full{protocol.context, protocol.test_window - protocol.context - 2};
  for (const Poses& w : windows)
    accumulate_window(acc, window_statics(w, test.skeleton, test.profile, full), layout, full, VelocityMode::Causal);
  const FeatureStats stats = acc.finish();

  // The oracle finds its window by the root's frame-0 position (every window has its own),
  // checks that the input it would give a network can be built, and writes the truth's output.
  OutputMode mode = OutputMode::Absolute;
  const Method oracle = [&](Poses& w, int context, int target) {
    const WindowShape shape{context, target - context};
    for (const Poses& truth : windows)
      if (truth.position(0, 0) == w.position(0, 0)) {
        const Poses known = truth.slice(0, shape.frames());
        REQUIRE(model_input(w, test.skeleton, test.profile, shape, VelocityMode::Causal, stats).size() ==
                static_cast<std::size_t>(shape.tokens() * layout.input_size()));
        const std::vector<float> out =
            normalised_output(window_statics(known, test.skeleton, test.profile, shape), layout, shape, stats, mode);
        apply_model_output(w, test.skeleton, test.profile, shape, out.data(), stats, mode);
        return;
      }
    FAIL("no truth window matches");
  };
  for (OutputMode m : {OutputMode::Absolute, OutputMode::InterpolationResidual}) {
    mode = m;
    const BenchmarkResult r = evaluate(test, windows, bstats, protocol, {{"truth", oracle}});
    for (const auto& [L, s] : r.methods.at(0).by_length) {
      INFO(to_string(mode) << ", L = " << L << ": L2P " << s.l2p << ", L2Q " << s.l2q << ", NPSS " << s.npss);
      CHECK(s.l2p < 1e-3);
      CHECK(s.l2q < 1e-3);
      CHECK(s.npss < 1e-3);
    }
  }
}

TEST_CASE("window_lift: 0 on the floor, onto the floor from a platform, easing in between, a static root ignored") {
  const Motion m = load(test::unpacked_data(kBandai));
  const Skeleton& s = m.clip.skeleton;
  const double floor = 4.2;  // a Bandai Namco toe standing
  int windows = 0;
  for (int first : window_starts(m.clip.frames(), kShape.frames(), 5)) {
    CHECK(window_lift(m.clip.local.slice(first, kShape.frames()), s, m.profile, kShape, floor) == 0.0);
    ++windows;
  }
  REQUIRE(windows > 10);

  // The take on a platform: the hips carry the body (joint_Root stays at the origin, as
  // Bandai Namco's does), and the lowest known joint is brought down onto the floor.
  const int hip = m.profile.hip;
  REQUIRE(s.joints[hip].parent == 0);
  const auto raised = [&](double height) {
    Poses w = m.clip.local.slice(40, kShape.frames());
    for (int f = 0; f < w.frames; ++f) w.position(f, hip).y += height;
    return w;
  };
  const Poses g = forward_kinematics(s, m.clip.local.slice(40, kShape.frames()));
  double lowest = 1e9;
  for (int f = 0; f < g.frames; ++f)
    if (f < kShape.context || f >= kShape.target())
      for (int j = 0; j < s.size(); ++j)
        if (s.is_ancestor(hip, j)) lowest = std::min(lowest, g.position(f, j).y);
  const auto lift_at = [&](double above) { return window_lift(raised(floor + above - lowest), s, m.profile, kShape, floor); };
  CHECK(lift_at(80.0) == Approx(80.0).margin(1e-9));
  CHECK(lift_at(2 * kFloorClearance) == Approx(2 * kFloorClearance).margin(1e-9));
  CHECK(lift_at(1.5 * kFloorClearance) == Approx(0.75 * kFloorClearance).margin(1e-9));
  CHECK(lift_at(kFloorClearance + 1e-9) < 1e-6);
  CHECK(lift_at(kFloorClearance - 1e-3) == 0.0);

  // The gap is not read: a body that dips to the floor between the keys is still lowered.
  Poses dipped = raised(80.0);
  poison(dipped, kShape.context, kShape.target());
  CHECK(window_lift(dipped, s, m.profile, kShape, floor) == window_lift(raised(80.0), s, m.profile, kShape, floor));
  // One known frame on the floor, and there is no lift.
  Poses landing = raised(80.0);
  for (int j = 0; j < s.size(); ++j) landing.position(kShape.target() + 1, j) = m.clip.local.position(40 + kShape.target() + 1, j);
  CHECK(window_lift(landing, s, m.profile, kShape, floor) == 0.0);

  // Read off model_input's features of the window (no FK of its own), the lift is the same, to
  // the bit: on the floor, raised, easing in, with the gap poisoned, with one frame landed.
  const FeatureStats stats = clip_stats(m, VelocityMode::Causal);
  const auto from_features = [&](const Poses& w) {
    WindowFeatures measured;
    model_input(w, s, m.profile, kShape, VelocityMode::Causal, stats, &measured);
    return window_lift(measured, s, m.profile, kShape, floor);
  };
  for (const Poses& w : {m.clip.local.slice(40, kShape.frames()), raised(floor + 80.0 - lowest),
                         raised(floor + 1.5 * kFloorClearance - lowest), dipped, landing}) {
    CHECK(from_features(w) == window_lift(w, s, m.profile, kShape, floor));
  }
  CHECK(from_features(raised(floor + 80.0 - lowest)) == Approx(80.0).margin(1e-9));
}
