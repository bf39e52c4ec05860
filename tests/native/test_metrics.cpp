// The benchmark metrics on inputs whose answers are known by hand (docs/benchmarks.md).
#include <catch2/catch.hpp>

#include <cmath>
#include <complex>
#include <random>
#include <vector>

#include "silk/error.hpp"
#include "silk/metrics.hpp"

using silk::dquat;
using silk::dvec3;
using silk::Poses;

namespace {

const double kPi = std::acos(-1.0);

dquat wxyz(double w, double x, double y, double z) {
  dquat q;
  q.w = w;
  q.x = x;
  q.y = y;
  q.z = z;
  return q;
}

// A smooth motion: joint j turns steadily about its own axis and its position drifts, so
// consecutive quaternions of a joint are close and their dot products positive.
Poses smooth_motion(int frames, int joints) {
  Poses p(frames, joints);
  for (int f = 0; f < frames; ++f)
    for (int j = 0; j < joints; ++j) {
      const dvec3 axis = glm::normalize(dvec3(1.0, j, 2.0 - j));
      p.rotation(f, j) = glm::angleAxis(0.9 + 0.1 * f + 0.7 * j, axis);
      p.position(f, j) = dvec3(3.0 * f, 10.0 * j, -0.5 * f * j);
    }
  return p;
}

// One joint whose quaternion at frame f is q(f); NPSS only sees the four components.
template <class F>
Poses one_joint(int frames, F q) {
  Poses p(frames, 1);
  for (int f = 0; f < frames; ++f) p.rotation(f, 0) = q(f);
  return p;
}

// cos(2π k t / L): its real DFT is L/2 at k and at L − k (0 < k < L/2) and 0 elsewhere, so
// its normalised power is 1/2 at each, and its cumulative spectrum C is 0 below k, 1/2 on
// [k, L − k) and 1 from L − k on.
double wave(int k, int t, int L) { return std::cos(2.0 * kPi * k * t / L); }

}  // namespace

TEST_CASE("identical sequences score 0 on every metric") {
  const Poses truth = smooth_motion(30, 3);
  CHECK(silk::l2q(truth, truth) == 0.0);
  CHECK(silk::l2p(truth, truth, std::vector<dvec3>(3, dvec3(2.0))) == 0.0);
  CHECK(silk::npss(truth, truth, 15) == 0.0);
}

TEST_CASE("L2Q is the mean over frames of one norm over the whole 4J-vector") {
  const Poses truth = smooth_motion(3, 2);
  Poses prediction = truth;
  prediction.rotation(0, 0).x += 0.3;  // frame 0: a 3-4-5 error spread over two joints
  prediction.rotation(0, 1).y += 0.4;
  prediction.rotation(2, 1).w += 1.0;  // frame 1 exact, frame 2 off by 1
  // (0.5 + 0 + 1) / 3; a per-joint norm averaged over joints would give something else.
  CHECK(silk::l2q(truth, prediction) == Approx(0.5).margin(1e-12));
}

TEST_CASE("align_signs undoes sign flips from the truth's last context frame") {
  const int joints = 4;
  const Poses motion = smooth_motion(21, joints);
  const Poses truth = motion.slice(1, 20);  // frame 0 plays the last context frame
  std::vector<dquat> reference;
  for (int j = 0; j < joints; ++j) reference.push_back(motion.rotation(0, j));

  SECTION("every quaternion negated") {
    Poses prediction = truth;
    for (dquat& q : prediction.rotations) q = -q;
    // Each frame is off by −2q per joint: ‖·‖ = 2·√J.
    CHECK(silk::l2q(truth, prediction) == Approx(2.0 * std::sqrt(double(joints))).epsilon(1e-12));
    silk::align_signs(prediction, reference);
    CHECK(silk::l2q(truth, prediction) == 0.0);
  }
  SECTION("an irregular pattern of negations") {
    Poses prediction = truth;
    for (int f = 0; f < prediction.frames; ++f)
      for (int j = 0; j < joints; ++j)
        if ((7 * f + 3 * j) % 5 < 2) prediction.rotation(f, j) = -prediction.rotation(f, j);
    CHECK(silk::l2q(truth, prediction) > 1.0);
    silk::align_signs(prediction, reference);
    CHECK(silk::l2q(truth, prediction) == 0.0);
  }
  SECTION("a reference per joint is required") {
    Poses prediction = truth;
    reference.pop_back();
    CHECK_THROWS_AS(silk::align_signs(prediction, reference), silk::Error);
  }
}

TEST_CASE("L2P measures one norm per frame in units of the per-coordinate std") {
  const int joints = 3;
  const std::vector<dvec3> std{{47.1, 2.0, 23.9}, {0.5, 1.0, 4.0}, {3.0, 0.25, 10.0}};
  const Poses truth = smooth_motion(4, joints);
  Poses prediction = truth;

  SECTION("one std on every coordinate gives sqrt(3J)") {
    for (int f = 0; f < truth.frames; ++f)
      for (int j = 0; j < joints; ++j)
        prediction.position(f, j) += (f % 2 == 0 ? 1.0 : -1.0) * std[j];
    CHECK(silk::l2p(truth, prediction, std) == Approx(std::sqrt(3.0 * joints)).epsilon(1e-12));
  }
  SECTION("the per-frame norms are averaged over frames") {
    for (int f = 0; f < truth.frames; ++f)
      for (int j = 0; j < joints; ++j) prediction.position(f, j) += double(f) * std[j];
    // (0 + 1 + 2 + 3) / 4 · sqrt(3J)
    CHECK(silk::l2p(truth, prediction, std) == Approx(1.5 * std::sqrt(9.0)).epsilon(1e-12));
  }
  SECTION("the std must fit the skeleton and be positive") {
    CHECK_THROWS_AS(silk::l2p(truth, prediction, std::vector<dvec3>(2, dvec3(1.0))), silk::Error);
    std::vector<dvec3> zero = std;
    zero[1].y = 0.0;
    CHECK_THROWS_AS(silk::l2p(truth, prediction, zero), silk::Error);
  }
}

TEST_CASE("NPSS of sinusoids follows from their real-part spectra") {
  const int L = 16;
  // Truth: w = cos(2π·2t/L) (power 2·(L/2)² = L²/2), x = 1 (power L² at k = 0, C = 1
  // everywhere), y = z = 0 (no power: weight 0, skipped).
  const Poses truth = one_joint(L, [&](int t) { return wxyz(wave(2, t, L), 1.0, 0.0, 0.0); });

  SECTION("a shift in frequency") {
    // w = cos(2π·5t/L): C and Ĉ differ by 1/2 on [2, 5) and on [11, 14), so emd = 5 − 2 = 3;
    // x matches. NPSS = (L²/2 · 3 + L² · 0) / (L²/2 + L²) = 1.
    const Poses prediction =
        one_joint(L, [&](int t) { return wxyz(wave(5, t, L), 1.0, 0.0, 0.0); });
    CHECK(silk::npss(truth, prediction, L) == Approx(1.0).margin(1e-12));
  }
  SECTION("a shift in phase leaves the real-part spectrum's shape unchanged") {
    // cos(θ + φ) = cos φ cos θ − sin φ sin θ, and the odd sin θ has no real DFT, so the
    // prediction's real spectrum is cos φ times the truth's: the same after normalising.
    const double phi = 0.7;
    const Poses prediction = one_joint(L, [&](int t) {
      return wxyz(std::cos(2.0 * kPi * 2 * t / L + phi), 1.0, 0.0, 0.0);
    });
    CHECK(silk::l2q(truth, prediction) > 0.1);
    CHECK(silk::npss(truth, prediction, L) == Approx(0.0).margin(1e-12));
  }
  SECTION("a prediction dimension without power where the truth has some") {
    // x = 0 has no spectrum to normalise: Ĉ is taken as 0, so emd_x = Σ_k C_k = L.
    // NPSS = L² · L / (L²/2 + L²) = 2L/3, finite.
    const Poses prediction =
        one_joint(L, [&](int t) { return wxyz(wave(2, t, L), 0.0, 0.0, 0.0); });
    const double value = silk::npss(truth, prediction, L);
    CHECK(std::isfinite(value));
    CHECK(value == Approx(2.0 * L / 3.0).epsilon(1e-12));
  }
}

TEST_CASE("NPSS is one average over all windows weighted by the truth's power") {
  const int L = 15;  // odd: the mirrored half of the spectrum has no middle bin
  // Window 0: truth cos(k=1), prediction cos(k=2): emd 1, weight L²/2.
  // Window 1: truth 3·cos(k=1), prediction cos(k=4): emd 3, weight 9·L²/2.
  // x, y, z are 0 in both: no power, no weight, and no NaN from dividing by it.
  // NPSS = (1·1 + 9·3) / (1 + 9) = 2.8; the plain mean of the two windows would be 2.
  const Poses truth = one_joint(2 * L, [&](int f) {
    return wxyz((f < L ? 1.0 : 3.0) * wave(1, f % L, L), 0.0, 0.0, 0.0);
  });
  const Poses prediction =
      one_joint(2 * L, [&](int f) { return wxyz(wave(f < L ? 2 : 4, f % L, L), 0.0, 0.0, 0.0); });
  const double value = silk::npss(truth, prediction, L);
  CHECK(std::isfinite(value));
  CHECK(value == Approx(2.8).margin(1e-12));
}

TEST_CASE("NPSS equals the formula evaluated with a full complex DFT") {
  // An independent evaluation of RMIB's fast_npss on noisy signals: F = Re(Σ_t x_t e^{−2πikt/L})
  // for every k (no mirroring, no cosine table), P = F², C = cumsum(P / ΣP).
  auto cumulative = [](const std::vector<double>& x, std::vector<double>& c) {
    const int L = static_cast<int>(x.size());
    double total = 0.0;
    for (int k = 0; k < L; ++k) {
      std::complex<double> f = 0.0;
      for (int t = 0; t < L; ++t)
        f += x[t] * std::exp(std::complex<double>(0.0, -2.0 * kPi * k * t / L));
      c[k] = f.real() * f.real();
      total += c[k];
    }
    double running = 0.0;
    for (int k = 0; k < L; ++k) c[k] = running += c[k] / total;
    return total;
  };
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> noise(-1.0, 1.0);
  for (int L : {5, 15, 30, 45}) {
    const int windows = 3;
    const Poses truth = one_joint(windows * L, [&](int) {
      return wxyz(noise(rng), noise(rng), noise(rng), noise(rng));
    });
    const Poses prediction = one_joint(windows * L, [&](int) {
      return wxyz(noise(rng), noise(rng), noise(rng), noise(rng));
    });
    double weighted = 0.0, weights = 0.0;
    std::vector<double> x(L), x_hat(L), c(L), c_hat(L);
    for (int s = 0; s < windows; ++s)
      for (int d = 0; d < 4; ++d) {
        for (int t = 0; t < L; ++t) {
          x[t] = truth.rotation(s * L + t, 0)[d];
          x_hat[t] = prediction.rotation(s * L + t, 0)[d];
        }
        const double w = cumulative(x, c);
        cumulative(x_hat, c_hat);
        double emd = 0.0;
        for (int k = 0; k < L; ++k) emd += std::abs(c_hat[k] - c[k]);
        weighted += w * emd;
        weights += w;
      }
    INFO("L = " << L);
    CHECK(silk::npss(truth, prediction, L) == Approx(weighted / weights).epsilon(1e-10));
  }
}

TEST_CASE("the metrics refuse inputs that do not fit") {
  const Poses truth = smooth_motion(16, 2);
  const Poses fewer_joints = smooth_motion(16, 1);
  const Poses fewer_frames = smooth_motion(15, 2);
  const std::vector<dvec3> std(2, dvec3(1.0));
  CHECK_THROWS_AS(silk::l2q(truth, fewer_joints), silk::Error);
  CHECK_THROWS_AS(silk::l2q(truth, fewer_frames), silk::Error);
  CHECK_THROWS_AS(silk::l2p(truth, fewer_frames, std), silk::Error);
  CHECK_THROWS_AS(silk::npss(truth, fewer_joints, 8), silk::Error);
  CHECK_THROWS_AS(silk::npss(truth, truth, 5), silk::Error);  // 16 frames, not 5-frame windows
  CHECK_THROWS_AS(silk::npss(truth, truth, 0), silk::Error);
  CHECK_THROWS_AS(silk::l2q(Poses(0, 2), Poses(0, 2)), silk::Error);
}

TEST_CASE("foot skating is Zhang et al.'s v (2 - 2^(h/H)), averaged over every foot joint and frame") {
  // Two windows of 4 frames; joint 0 a foot standing at y = 1 with H = 2, joint 1 another one
  // standing at y = 0 that slides 100 per frame on the ground.
  Poses p(8, 2);
  const double x[8] = {0, 1, 3, 5, 10, 10, 14, 20};
  const double y[8] = {0, 1, 5, 2, 1, 1, 0, 9};
  for (int f = 0; f < 8; ++f) {
    p.position(f, 0) = dvec3(x[f], y[f], 0.5 * x[f]);
    p.position(f, 1) = dvec3(100.0 * f, 0, 0);
  }
  const std::vector<silk::FootJoint> foot = {{0, 1.0, 2.0}};
  // By hand, s = |dx| sqrt(1.25) the horizontal speed, h = y - 1:
  //   window 1: frame 1 (h 0: weight 1, speed s), frame 2 (h 4 >= H: 0), frame 3 (h 1:
  //   weight 2 - 2^0.5, speed 2 s); window 2 (its frame 4 gives only speeds): frame 5 (speed
  //   0), frame 6 (h -1, below standing: weight 2 - 2^-0.5, speed 4 s), frame 7 (h 8: 0).
  const double s = std::sqrt(1.25);
  const double sum0 = s + 2 * s * (2 - std::sqrt(2.0)) + 4 * s * (2 - 1 / std::sqrt(2.0));
  CHECK(silk::foot_skating(p, 4, foot) == Approx(sum0 / 6));  // 6 (frame, joint) pairs
  // Two feet: the mean runs over all 12 pairs; the second one skates 100 in each of its 6.
  CHECK(silk::foot_skating(p, 4, {{0, 1.0, 2.0}, {1, 0.0, 2.0}}) == Approx((sum0 + 600) / 12));
  // One long window: frame 4 now gives a speed too (h 0, speed 5 s).
  CHECK(silk::foot_skating(p, 8, foot) == Approx((sum0 + 5 * s) / 7));
  // Vertical motion does not count; a foot never down skates 0; no feet, 0.
  CHECK(silk::foot_skating(p, 4, {{0, -20.0, 2.0}}) == 0.0);
  CHECK(silk::foot_skating(p, 8, {}) == 0.0);
  CHECK_THROWS_AS(silk::foot_skating(p, 3, foot), silk::Error);  // 8 frames are not windows of 3
  CHECK_THROWS_AS(silk::foot_skating(p, 1, foot), silk::Error);
  CHECK_THROWS_AS(silk::foot_skating(p, 4, {{5, 0.0, 2.0}}), silk::Error);
  CHECK_THROWS_AS(silk::foot_skating(p, 4, {{0, 0.0, 0.0}}), silk::Error);
}

TEST_CASE("key acceleration is the largest joint's second difference at the frame") {
  Poses p(4, 2);
  for (int f = 0; f < 4; ++f) {
    p.position(f, 0) = dvec3(3.0 * f, 1, 0);                       // steady: no acceleration
    p.position(f, 1) = dvec3(0, f == 2 ? 5.0 : 0.0, f >= 2 ? 4.0 : 0.0);  // a pop at frame 2
  }
  CHECK(silk::key_acceleration(p, 1) == Approx(std::hypot(5.0, 4.0)));   // (0, 5, 4) − 0 + 0
  CHECK(silk::key_acceleration(p, 2) == Approx(std::hypot(10.0, 4.0)));  // (0, 0, 4) − 2 (0, 5, 4) + 0
  for (int f = 0; f < 4; ++f) p.position(f, 1) = dvec3(0, f * f, 0);    // constant acceleration 2
  CHECK(silk::key_acceleration(p, 2) == Approx(2.0));
  CHECK_THROWS_WITH(silk::key_acceleration(p, 0), Catch::Contains("frame 0"));
  CHECK_THROWS_AS(silk::key_acceleration(p, 3), silk::Error);
}

TEST_CASE("rotation step is the largest local rotation change in a frame, whatever the signs") {
  Poses p(5, 3);
  for (int f = 0; f < 5; ++f) {
    p.rotation(f, 0) = silk::axis_quat(silk::Axis::Y, 10.0 * f);                    // turns 10° a frame
    p.rotation(f, 1) = silk::axis_quat(silk::Axis::X, f == 3 ? 120.0 : 30.0);       // a pop at frame 3
    p.rotation(f, 2) = (f % 2 ? -1.0 : 1.0) * silk::axis_quat(silk::Axis::Z, 45.0);  // still, flipping sign
  }
  CHECK(silk::rotation_step(p, 0, 2) == Approx(10.0));
  CHECK(silk::rotation_step(p, 0, 3) == Approx(90.0));  // 30° → 120° about X
  CHECK(silk::rotation_step(p, 3, 4) == Approx(90.0));  // and back
  CHECK(silk::rotation_step(p, 2, 2) == 0.0);           // no transition
  // The angle is that of L(f)⁻¹ L(f + 1), not of the difference of two joints' rotations:
  // a parent's turn is not the child's. And a quaternion's negation is the same rotation.
  for (int f = 0; f < 5; ++f) p.rotation(f, 1) = -p.rotation(f, 0);
  CHECK(silk::rotation_step(p, 0, 4) == Approx(10.0));
  Poses still(3, 1);
  for (int f = 0; f < 3; ++f) still.rotation(f, 0) = (f == 1 ? -1.0 : 1.0) * silk::axis_quat(silk::Axis::X, 170.0);
  CHECK(silk::rotation_step(still, 0, 2) < 1e-6);
  // A half turn in a frame is 180°, the largest step there is.
  still.rotation(2, 0) = silk::axis_quat(silk::Axis::X, -10.0);
  CHECK(silk::rotation_step(still, 0, 2) == Approx(180.0));
  CHECK_THROWS_WITH(silk::rotation_step(p, 0, 5), Catch::Contains("frames 0 to 5"));
  CHECK_THROWS_AS(silk::rotation_step(p, 3, 2), silk::Error);
  CHECK_THROWS_AS(silk::rotation_step(p, -1, 2), silk::Error);
}

TEST_CASE("bone-length error is 0 for FK-consistent poses and measures a stretched bone") {
  const std::vector<int> parents = {-1, 0, 1};
  const std::vector<dvec3> offsets = {dvec3(0.0), dvec3(0, 10, 0), dvec3(3, 4, 0)};
  Poses p(2, 3);
  for (int f = 0; f < 2; ++f) {
    p.position(f, 0) = dvec3(f * 7.0, 1, 2);
    p.position(f, 1) = p.position(f, 0) + dvec3(0, 0, 10);   // turned, same length
    p.position(f, 2) = p.position(f, 1) + dvec3(0, -5, 0);  // |(3, 4, 0)| = 5
  }
  CHECK(silk::bone_length_error(p, parents, offsets, {false, false, false}) == Approx(0).margin(1e-12));
  p.position(1, 2) += dvec3(0, -0.25, 0);
  CHECK(silk::bone_length_error(p, parents, offsets, {false, false, false}) == Approx(0.25));
  CHECK(silk::bone_length_error(p, parents, offsets, {false, false, true}) == Approx(0).margin(1e-12));
  CHECK_THROWS_AS(silk::bone_length_error(p, parents, offsets, {false}), silk::Error);
}
