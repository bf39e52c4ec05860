// The batched rotation steps (core/src/rotation_batch.hpp) against the one-at-a-time functions
// they vectorise: the same rotations, degenerate rows included, whatever the batch's size.
#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "rotation_batch.hpp"
#include "silk/rotation.hpp"

using namespace silk;

namespace {

// 6D rows of every kind the network gives: rotations, unnormalised and skewed columns,
// collapsed, parallel, huge and non-finite ones.
std::vector<std::vector<double>> rows_of_every_kind() {
  std::mt19937 rng(11);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::vector<std::vector<double>> rows;
  for (int n = 0; n < 300; ++n) {
    std::vector<double> r(6);
    for (double& x : r) x = normal(rng) * (n % 3 == 0 ? 1e-3 : n % 3 == 1 ? 1.0 : 40.0);
    rows.push_back(r);
  }
  const double inf = std::numeric_limits<double>::infinity(), nan = std::numeric_limits<double>::quiet_NaN();
  rows.push_back({0, 0, 0, 0, 0, 0});                      // collapsed
  rows.push_back({1, 2, 0, 0, 0, 0});                      // the columns parallel
  rows.push_back({1e-13, 1, 0, 0, 0, 0});                  // a column below the threshold
  rows.push_back({1e200, 0, 0, 1e200, 0, 0});              // squared lengths that overflow
  rows.push_back({3e307, 1, -3e307, 2, 1e300, 0});         // near the largest double
  rows.push_back({inf, 0, 0, 1, 0, 0});
  rows.push_back({nan, 0, 0, 1, 0, 0});
  rows.push_back({1, 0, 0, 1, 0, 0});                      // the identity
  return rows;
}

bool same(double a, double b) { return a == b || (std::isnan(a) && std::isnan(b)); }

}  // namespace

TEST_CASE("batch_from_6d decodes each row as mat_from_6d does") {
  const std::vector<std::vector<double>> rows = rows_of_every_kind();
  std::vector<const double*> six;
  for (const auto& r : rows) six.push_back(r.data());
  MatrixBatch batch;
  batch_from_6d(six.data(), static_cast<int>(six.size()), batch);
  REQUIRE(batch.size() == static_cast<int>(rows.size()));
  for (std::size_t k = 0; k < rows.size(); ++k) {
    const dmat3 one = mat_from_6d(rows[k].data()), many = batch.matrix(static_cast<int>(k));
    for (int c = 0; c < 3; ++c)
      for (int r = 0; r < 3; ++r) {
        INFO("row " << k << " entry (" << r << ", " << c << ")");
        // The same arithmetic; the scaling of an overflowing column may round differently.
        if (std::isfinite(one[c][r])) REQUIRE(many[c][r] == Approx(one[c][r]).margin(1e-15));
        else REQUIRE(same(many[c][r], one[c][r]));
      }
  }
}

TEST_CASE("batch_to_quat takes each matrix to mat_to_quat's quaternion, w >= 0") {
  std::mt19937 rng(12);
  std::uniform_real_distribution<double> angle(-180.0, 180.0);
  std::vector<dmat3> matrices;
  for (int n = 0; n < 300; ++n)
    matrices.push_back(euler_to_mat({angle(rng), angle(rng), angle(rng)}, {Axis::Z, Axis::Y, Axis::X}));
  // Each of Shepperd's cases: half turns about each axis, and the identity.
  for (Axis a : {Axis::X, Axis::Y, Axis::Z}) matrices.push_back(quat_to_mat(axis_quat(a, 180.0)));
  matrices.push_back(dmat3(1.0));
  matrices.push_back(dmat3(0.0));  // not a rotation: the identity, as glm::normalize gives it
  MatrixBatch batch(static_cast<int>(matrices.size()));
  for (std::size_t k = 0; k < matrices.size(); ++k)
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) batch.entry(r, c)[k] = matrices[k][c][r];
  std::vector<dquat> q(matrices.size());
  batch_to_quat(batch, q.data());
  for (std::size_t k = 0; k < matrices.size(); ++k) {
    INFO("matrix " << k);
    const dquat one = mat_to_quat(matrices[k]);
    REQUIRE(q[k].w >= 0.0);
    for (int i = 0; i < 4; ++i) REQUIRE(q[k][i] == Approx(one[i]).margin(1e-15));
  }
}

TEST_CASE("the shortest arc turns v onto w, the identity for a zero vector, half a turn when opposite") {
  std::mt19937 rng(13);
  std::normal_distribution<double> normal(0.0, 1.0);
  for (int n = 0; n < 200; ++n) {
    const dvec3 v(normal(rng), normal(rng), normal(rng)), w(normal(rng), normal(rng), normal(rng));
    const dquat q = shortest_arc(v, w);
    REQUIRE(glm::length(q) == Approx(1.0));
    const dvec3 turned = q * glm::normalize(v), target = glm::normalize(w);
    for (int i = 0; i < 3; ++i) REQUIRE(turned[i] == Approx(target[i]).margin(1e-12));
    // The turn is about v × w: the axis stays put.
    const dvec3 axis = glm::normalize(glm::cross(v, w)), kept = q * axis;
    for (int i = 0; i < 3; ++i) REQUIRE(kept[i] == Approx(axis[i]).margin(1e-12));
  }
  const dquat none = shortest_arc(dvec3(0.0), dvec3(1, 2, 3));
  REQUIRE(none == dquat(1, 0, 0, 0));
  for (const dvec3& v : {dvec3(1, 0, 0), dvec3(0, 2, 0), dvec3(0.2, -0.5, 3)}) {
    const dquat half = shortest_arc(v, -v);
    REQUIRE(std::abs(half.w) < 1e-12);                                  // 180 degrees
    REQUIRE(std::abs(glm::dot(dvec3(half.x, half.y, half.z), v)) < 1e-12);  // about a perpendicular
    const dvec3 turned = half * v;
    for (int i = 0; i < 3; ++i) REQUIRE(turned[i] == Approx(-v[i]).margin(1e-12));
  }
}
