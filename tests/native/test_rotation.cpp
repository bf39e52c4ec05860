// Rotations: Euler orders, quaternion/matrix agreement, 6D, yaw, LaFAN1 SLERP, sign chain.
#include <catch2/catch.hpp>

#include <cmath>
#include <random>
#include <vector>

#include "silk/rotation.hpp"

using namespace silk;

namespace {

constexpr double kPi = 3.14159265358979323846;

const std::vector<EulerOrder> kOrders = {
    {Axis::X, Axis::Y, Axis::Z}, {Axis::X, Axis::Z, Axis::Y}, {Axis::Y, Axis::X, Axis::Z},
    {Axis::Y, Axis::Z, Axis::X}, {Axis::Z, Axis::X, Axis::Y}, {Axis::Z, Axis::Y, Axis::X}};

double max_abs_diff(const dmat3& a, const dmat3& b) {
  double d = 0.0;
  for (int c = 0; c < 3; ++c)
    for (int r = 0; r < 3; ++r) d = std::max(d, std::abs(a[c][r] - b[c][r]));
  return d;
}

// Same rotation up to the quaternion's sign.
double quat_distance(const dquat& a, const dquat& b) {
  return std::min(glm::length(a - b), glm::length(a + b));
}

// Axis matrices written out by hand, row by row (GLM's constructor takes columns, hence the
// transpose), so euler_to_mat is checked against an independent source.
dmat3 hand_axis_mat(Axis axis, double degrees) {
  const double c = std::cos(degrees * kPi / 180.0), s = std::sin(degrees * kPi / 180.0);
  dmat3 rows;
  switch (axis) {
    case Axis::X: rows = dmat3(1, 0, 0, 0, c, -s, 0, s, c); break;
    case Axis::Y: rows = dmat3(c, 0, s, 0, 1, 0, -s, 0, c); break;
    case Axis::Z: rows = dmat3(c, -s, 0, s, c, 0, 0, 0, 1); break;
  }
  return glm::transpose(rows);
}

dvec3 random_angles(std::mt19937& rng) {
  std::uniform_real_distribution<double> outer(-179.9, 179.9), middle(-89.9, 89.9);
  return {outer(rng), middle(rng), outer(rng)};
}

dquat random_quat(std::mt19937& rng) {
  std::normal_distribution<double> n;
  return glm::normalize(dquat(n(rng), n(rng), n(rng), n(rng)));
}

}  // namespace

TEST_CASE("axis rotations are right-handed") {
  const dmat3 rz = euler_to_mat({90, 0, 0}, {Axis::Z, Axis::Y, Axis::X});
  const dvec3 x = rz * dvec3(1, 0, 0);
  CHECK(x.x == Approx(0).margin(1e-12));
  CHECK(x.y == Approx(1));
  const dquat qx = axis_quat(Axis::X, 90);
  const dvec3 y = qx * dvec3(0, 1, 0);
  CHECK(y.z == Approx(1));
  CHECK(qx.w == Approx(std::sqrt(0.5)));
  CHECK(qx.x == Approx(std::sqrt(0.5)));
}

TEST_CASE("euler_to_mat is the product of the axis matrices in file order") {
  std::mt19937 rng(1);
  for (const auto& order : kOrders)
    for (int n = 0; n < 50; ++n) {
      const dvec3 a = random_angles(rng);
      const dmat3 expected = hand_axis_mat(order[0], a[0]) * hand_axis_mat(order[1], a[1]) *
                             hand_axis_mat(order[2], a[2]);
      REQUIRE(max_abs_diff(euler_to_mat(a, order), expected) < 1e-12);
      REQUIRE(max_abs_diff(quat_to_mat(euler_to_quat(a, order)), expected) < 1e-12);
    }
}

TEST_CASE("every Euler order round trips") {
  std::mt19937 rng(2);
  for (const auto& order : kOrders)
    for (int n = 0; n < 200; ++n) {
      const dvec3 a = random_angles(rng);
      const dvec3 from_mat = mat_to_euler(euler_to_mat(a, order), order);
      const dvec3 from_quat = quat_to_euler(euler_to_quat(a, order), order);
      for (int i = 0; i < 3; ++i) {
        REQUIRE(from_mat[i] == Approx(a[i]).margin(1e-8));
        REQUIRE(from_quat[i] == Approx(a[i]).margin(1e-8));
      }
    }
}

TEST_CASE("angles out of range come back as the same rotation in range") {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> any(-720, 720);
  for (const auto& order : kOrders)
    for (int n = 0; n < 200; ++n) {
      const dvec3 a(any(rng), any(rng), any(rng));
      const dmat3 m = euler_to_mat(a, order);
      const dvec3 b = mat_to_euler(m, order);
      REQUIRE(b[1] >= -90.0);
      REQUIRE(b[1] <= 90.0);
      for (int i : {0, 2}) {
        REQUIRE(b[i] > -180.0);
        REQUIRE(b[i] <= 180.0);
      }
      REQUIRE(max_abs_diff(euler_to_mat(b, order), m) < 1e-9);
    }
}

TEST_CASE("near and at gimbal lock the rotation survives and the last angle is 0 when locked") {
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> outer(-179.9, 179.9);
  for (const auto& order : kOrders)
    for (double middle : {90.0, -90.0, 90.0 - 1e-3, -90.0 + 1e-5, 90.0 - 1e-7, 89.999999999})
      for (int n = 0; n < 20; ++n) {
        const dvec3 a(outer(rng), middle, outer(rng));
        const dmat3 m = euler_to_mat(a, order);
        const dvec3 b = mat_to_euler(m, order);
        REQUIRE(max_abs_diff(euler_to_mat(b, order), m) < 1e-7);
        REQUIRE(max_abs_diff(euler_to_mat(quat_to_euler(mat_to_quat(m), order), order), m) <
                1e-7);
        if (std::abs(middle) == 90.0) {
          CHECK(b[2] == 0.0);
          CHECK(std::abs(b[1]) == Approx(90.0));
        }
      }
}

TEST_CASE("quaternions and matrices agree") {
  std::mt19937 rng(5);
  for (int n = 0; n < 500; ++n) {
    const dquat q = random_quat(rng);
    const dmat3 m = quat_to_mat(q);
    // Matrix and quaternion rotate a vector the same way.
    const dvec3 v(0.3, -1.2, 2.5);
    const dvec3 mv = m * v, qv = q * v;
    for (int i = 0; i < 3; ++i) REQUIRE(mv[i] == Approx(qv[i]).margin(1e-12));
    // Orthonormal with determinant 1.
    REQUIRE(max_abs_diff(glm::transpose(m) * m, dmat3(1.0)) < 1e-12);
    REQUIRE(glm::determinant(m) == Approx(1.0));
    // Back to the quaternion, w >= 0.
    const dquat back = mat_to_quat(m);
    REQUIRE(back.w >= 0.0);
    REQUIRE(quat_distance(back, q) < 1e-12);
    // Hamilton product composes like matrix product.
    const dquat p = random_quat(rng);
    REQUIRE(max_abs_diff(quat_to_mat(q * p), m * quat_to_mat(p)) < 1e-12);
  }
  // Each branch of Shepperd's method: rotations by 180 degrees about each axis.
  for (Axis a : {Axis::X, Axis::Y, Axis::Z}) {
    const dquat q = axis_quat(a, 180.0);
    REQUIRE(quat_distance(mat_to_quat(quat_to_mat(q)), q) < 1e-12);
  }
}

TEST_CASE("6D is TST's row-interleaved first two columns and round trips") {
  const dmat3 m = euler_to_mat({30, -40, 75}, {Axis::Z, Axis::Y, Axis::X});
  const auto six = mat_to_6d(m);
  // m[c][r] in GLM is row r, column c of the maths.
  CHECK(six[0] == m[0][0]);  // R00
  CHECK(six[1] == m[1][0]);  // R01
  CHECK(six[2] == m[0][1]);  // R10
  CHECK(six[3] == m[1][1]);  // R11
  CHECK(six[4] == m[0][2]);  // R20
  CHECK(six[5] == m[1][2]);  // R21
  CHECK(max_abs_diff(mat_from_6d(six.data()), m) < 1e-12);

  std::mt19937 rng(6);
  std::normal_distribution<double> noise(0.0, 0.2);
  for (int n = 0; n < 200; ++n) {
    const dmat3 r = quat_to_mat(random_quat(rng));
    auto s = mat_to_6d(r);
    REQUIRE(max_abs_diff(mat_from_6d(s.data()), r) < 1e-12);
    for (double& v : s) v += noise(rng);
    const dmat3 g = mat_from_6d(s.data());
    REQUIRE(max_abs_diff(glm::transpose(g) * g, dmat3(1.0)) < 1e-12);
    REQUIRE(glm::determinant(g) == Approx(1.0));
    // Gram-Schmidt keeps the direction of the first column.
    const dvec3 c0 = glm::normalize(dvec3(s[0], s[2], s[4]));
    for (int i = 0; i < 3; ++i) REQUIRE(g[0][i] == Approx(c0[i]).margin(1e-12));
  }
  const double zeros[6] = {0, 0, 0, 0, 0, 0};
  CHECK(mat_from_6d(zeros) == dmat3(1.0));
  const double parallel[6] = {1, 2, 0, 0, 0, 0};  // both columns along x
  CHECK(mat_from_6d(parallel) == dmat3(1.0));
}

TEST_CASE("yaw turns +X to (cos, 0, -sin) about +Y") {
  for (double theta : {0.0, 0.3, 1.5, -2.0, 3.1}) {
    const dvec3 v = yaw_mat(theta) * dvec3(1, 0, 0);
    CHECK(v.x == Approx(std::cos(theta)).margin(1e-12));
    CHECK(v.y == Approx(0.0).margin(1e-12));
    CHECK(v.z == Approx(-std::sin(theta)).margin(1e-12));
    CHECK(max_abs_diff(quat_to_mat(yaw_quat(theta)), yaw_mat(theta)) < 1e-12);
    // The feature definition inverts it: θ = atan2(−f_z, f_x).
    CHECK(std::atan2(-v.z, v.x) == Approx(theta).margin(1e-12));
  }
}

TEST_CASE("catmull_rom passes through its middle rotations and joins segments without a kink") {
  SECTION("even steps about one axis: about that axis, at constant speed within a hundredth of a step") {
    for (double t : {0.0, 0.25, 0.5, 0.9, 1.0}) {
      const dquat q = catmull_rom(axis_quat(Axis::X, 0.0), axis_quat(Axis::X, 40.0), -axis_quat(Axis::X, 80.0),
                                  axis_quat(Axis::X, 120.0), t);
      CHECK(turn_angle(q, axis_quat(Axis::X, 40.0 + 40.0 * t)) * 180.0 / kPi < 0.4);
      CHECK(std::abs(q.y) + std::abs(q.z) < 1e-12);
    }
  }
  // Rotations about different axes, some given with the other sign.
  const std::vector<dquat> knots{axis_quat(Axis::Y, -30.0), axis_quat(Axis::X, 20.0) * axis_quat(Axis::Z, 15.0),
                                 -(axis_quat(Axis::Z, 50.0) * axis_quat(Axis::Y, 10.0)), axis_quat(Axis::X, 70.0),
                                 axis_quat(Axis::Y, 60.0) * axis_quat(Axis::X, 40.0)};
  SECTION("points: through the middle two, and evenly spaced points on a line give the line") {
    const dvec3 a(0, 0, 0), b(1, 2, 0), c(3, 1, 1), d(4, 4, 2);
    CHECK(glm::length(catmull_rom(a, b, c, d, 0.0) - b) < 1e-12);
    CHECK(glm::length(catmull_rom(a, b, c, d, 1.0) - c) < 1e-12);
    const dvec3 step(0.5, -1.0, 2.0);
    CHECK(glm::length(catmull_rom(a, a + step, a + 2.0 * step, a + 3.0 * step, 0.3) - (a + 1.3 * step)) < 1e-12);
    // Its velocity at b is the mean of the steps on either side.
    const double h = 1e-6;
    CHECK(glm::length((catmull_rom(a, b, c, d, h) - b) / h - 0.5 * (c - a)) < 1e-4);
  }
  SECTION("through b at 0 and c at 1") {
    CHECK(turn_angle(catmull_rom(knots[0], knots[1], knots[2], knots[3], 0.0), knots[1]) < 1e-9);
    CHECK(turn_angle(catmull_rom(knots[0], knots[1], knots[2], knots[3], 1.0), knots[2]) < 1e-9);
  }
  SECTION("the rate of turn at a knot is the same from either segment; slerp's is not") {
    const double h = 1e-5;
    // Angular velocity at knots[2]: leaving it on the segment (1, 2, 3, 4), arriving on (0, 1, 2, 3).
    const auto rate = [](const dquat& from, const dquat& to, double dt) {
      return turn_angle(from, to) / dt;
    };
    const dquat at = catmull_rom(knots[1], knots[2], knots[3], knots[4], 0.0);
    const dquat after = catmull_rom(knots[1], knots[2], knots[3], knots[4], h);
    const dquat before = catmull_rom(knots[0], knots[1], knots[2], knots[3], 1.0 - h);
    // The two half-steps are one step of the curve: their rotations compose along one direction.
    const double speed_after = rate(at, after, h), speed_before = rate(before, at, h);
    CHECK(speed_after == Approx(speed_before).epsilon(1e-3));
    CHECK(turn_angle(before * glm::conjugate(at), at * glm::conjugate(after)) < 1e-3 * turn_angle(before, at));
    const double slerp_after = rate(knots[2], slerp_shorter_arc(knots[2], knots[3], h), h);
    const double slerp_before = rate(slerp_shorter_arc(knots[1], knots[2], 1.0 - h), knots[2], h);
    CHECK(std::abs(slerp_after - slerp_before) > 0.1 * slerp_before);
  }
}

TEST_CASE("slerp_shorter_arc is LaFAN1's") {
  const dquat a = axis_quat(Axis::Y, 10.0);
  const dquat b = axis_quat(Axis::Y, 130.0);
  SECTION("endpoints") {
    CHECK(quat_distance(slerp_shorter_arc(a, b, 0.0), a) < 1e-12);
    CHECK(quat_distance(slerp_shorter_arc(a, b, 1.0), b) < 1e-12);
  }
  SECTION("constant angular speed along the arc") {
    const dquat m = slerp_shorter_arc(a, b, 0.25);
    CHECK(quat_distance(m, axis_quat(Axis::Y, 40.0)) < 1e-12);
  }
  SECTION("the end is negated to take the shorter arc") {
    const dquat m = slerp_shorter_arc(a, -b, 0.5);
    CHECK(glm::length(m - axis_quat(Axis::Y, 70.0)) < 1e-12);  // same sign as the start
  }
  SECTION("unnormalised ends are normalised and the result is unit") {
    const dquat m = slerp_shorter_arc(3.0 * a, 0.5 * b, 0.5);
    CHECK(glm::length(m) == Approx(1.0));
    CHECK(quat_distance(m, axis_quat(Axis::Y, 70.0)) < 1e-12);
  }
  SECTION("LERP (renormalised) when 1 - dot < 0.01") {
    const dquat c = axis_quat(Axis::Y, 10.0 + 15.0);  // dot = cos(7.5°) > 0.99
    const dquat m = slerp_shorter_arc(a, c, 0.3);
    CHECK(glm::length(m - glm::normalize(0.7 * a + 0.3 * c)) < 1e-15);
  }
  SECTION("rotations 180 degrees apart in rotation space are handled by the sign flip") {
    const dquat m = slerp_shorter_arc(dquat(1, 0, 0, 0), dquat(-1, 0, 0, 0), 0.5);
    CHECK(quat_distance(m, dquat(1, 0, 0, 0)) < 1e-12);
  }
}

TEST_CASE("make_continuous is the sequential sign chain") {
  // A slow rotation sampled with random signs: the chain must give the smooth one back.
  std::mt19937 rng(7);
  std::vector<dquat> smooth, q;
  for (int i = 0; i < 400; ++i) {
    smooth.push_back(axis_quat(Axis::Z, 3.0 * i));  // passes 360° where w changes sign
    q.push_back(rng() % 2 ? -smooth.back() : smooth.back());
  }
  make_continuous(q.data(), static_cast<int>(q.size()), 1, smooth[0]);
  for (std::size_t i = 0; i < q.size(); ++i) REQUIRE(glm::length(q[i] - smooth[i]) < 1e-15);
  for (std::size_t i = 1; i < q.size(); ++i) REQUIRE(glm::dot(q[i - 1], q[i]) > 0.0);

  SECTION("without a reference the first element is kept") {
    std::vector<dquat> r = {-smooth[0], smooth[1], -smooth[2]};
    make_continuous(r.data(), 3, 1);
    CHECK(r[0] == -smooth[0]);
    CHECK(r[1] == -smooth[1]);
    CHECK(r[2] == -smooth[2]);
  }
  SECTION("the stride walks interleaved storage and leaves the rest alone") {
    const dquat other = axis_quat(Axis::X, 50.0);
    std::vector<dquat> r = {smooth[0], -other, -smooth[1], -other, smooth[2], -other};
    make_continuous(r.data(), 3, 2);
    CHECK(r[2] == smooth[1]);
    CHECK(r[4] == smooth[2]);
    CHECK(r[1] == -other);
    CHECK(r[5] == -other);
  }
  SECTION("the reference decides the first sign") {
    std::vector<dquat> r = {-smooth[0]};
    make_continuous(r.data(), 1, 1, smooth[0]);
    CHECK(r[0] == smooth[0]);
  }
}
