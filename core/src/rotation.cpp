// Rotations: Euler angles, quaternions, matrices, 6D.
//
// GLM stores a matrix column-major and indexes it m[column][row]. Every formula below is
// written in the maths' row/column order through at(m, row, col), so it reads like the paper
// and never depends on that storage. Quaternions are built with dquat(w, x, y, z) and read
// through .w .x .y .z, never through their memory layout.
#include "silk/rotation.hpp"

#include "rotation_batch.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdio>

namespace silk {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDegToRad = kPi / 180.0;
constexpr double kRadToDeg = 180.0 / kPi;

double& at(dmat3& m, int row, int col) { return m[col][row]; }
double at(const dmat3& m, int row, int col) { return m[col][row]; }

int index(Axis a) { return static_cast<int>(a); }

dvec3 unit(Axis a) {
  dvec3 v(0.0);
  v[index(a)] = 1.0;
  return v;
}

dmat3 axis_mat(Axis axis, double degrees) {
  // Right-handed rotation about one axis: for X, (y, z) turns by +θ, and cyclically.
  const int i = index(axis), j = (i + 1) % 3, k = (i + 2) % 3;
  const double c = std::cos(degrees * kDegToRad), s = std::sin(degrees * kDegToRad);
  dmat3 m(1.0);
  at(m, j, j) = c;
  at(m, j, k) = -s;
  at(m, k, j) = s;
  at(m, k, k) = c;
  return m;
}

// atan2 in degrees, folded into (-180, 180]: atan2(-0, x<0) gives -180.
double angle_deg(double y, double x) {
  const double a = std::atan2(y, x) * kRadToDeg;
  return a <= -180.0 ? a + 360.0 : a;
}

// q / |q|, also where |q|² overflows or underflows: GLM's normalize turns a quaternion of norm
// 1e200 into zero and one of norm 1e-170 into the identity. Those are scaled first; any other
// quaternion is normalised exactly as GLM does. The zero quaternion gives the identity.
dquat unit_quat(const dquat& q) { return unit_quat_select(q); }

}  // namespace

dquat axis_quat(Axis axis, double degrees) {
  const double h = 0.5 * degrees * kDegToRad;
  const dvec3 v = std::sin(h) * unit(axis);
  return dquat(std::cos(h), v.x, v.y, v.z);
}

dquat euler_to_quat(const dvec3& angles, const EulerOrder& order) {
  return axis_quat(order[0], angles[0]) * axis_quat(order[1], angles[1]) *
         axis_quat(order[2], angles[2]);
}

dmat3 euler_to_mat(const dvec3& angles, const EulerOrder& order) {
  return axis_mat(order[0], angles[0]) * axis_mat(order[1], angles[1]) *
         axis_mat(order[2], angles[2]);
}

// General Tait-Bryan decomposition of R = R_i(a) R_j(b) R_k(c) for the axes (i, j, k) of
// `order`. With s = +1 when (i, j, k) is a cyclic permutation of (X, Y, Z) and -1 otherwise:
//   R_ik = s sin b,   R_jk = -s sin a cos b,   R_kk = cos a cos b,
//                     R_ij = -s cos b sin c,   R_ii = cos b cos c.
// (For XYZ: R_02 = sin b, R_12 = -sin a cos b, R_22 = cos a cos b, R_01 = -cos b sin c.)
// At gimbal lock (cos b = 0) only a ± c is defined; we set c = 0, so R = R_i(a) R_j(b), whose
// column j is R_i(a) e_j = cos a e_j + s sin a e_k: a = atan2(s R_kj, R_jj).
dvec3 mat_to_euler(const dmat3& m, const EulerOrder& order) {
  const int i = index(order[0]), j = index(order[1]), k = index(order[2]);
  const double s = (j == (i + 1) % 3) ? 1.0 : -1.0;
  const double cos_b = std::hypot(at(m, i, i), at(m, i, j));  // |cos b| >= 0: b in [-90, 90]
  const double b = angle_deg(s * at(m, i, k), cos_b);
  // Below sqrt(machine epsilon) the atan2s of a and c would divide rounding noise by cos b;
  // the locked branch instead errs by O(cos b): both stay near 1e-8.
  if (cos_b < 1e-8) return {angle_deg(s * at(m, k, j), at(m, j, j)), b, 0.0};
  const double a = angle_deg(-s * at(m, j, k), at(m, k, k));
  const double c = angle_deg(-s * at(m, i, j), at(m, i, i));
  return {a, b, c};
}

dvec3 quat_to_euler(const dquat& q, const EulerOrder& order) {
  return mat_to_euler(quat_to_mat(q), order);
}

dmat3 quat_to_mat(const dquat& q_in) {
  const dquat q = unit_quat(q_in);
  const double w = q.w, x = q.x, y = q.y, z = q.z;
  dmat3 m;
  quat_columns(q, m[0], m[1]);  // GLM's m[column]
  at(m, 0, 2) = 2 * (x * z + w * y);
  at(m, 1, 2) = 2 * (y * z - w * x);
  at(m, 2, 2) = 1 - 2 * (x * x + y * y);
  return m;
}

// Shepperd's method, written once with selects so that batches of it vectorise
// (rotation_batch.hpp); the square root it divides by is always of a well-conditioned number.
dquat mat_to_quat(const dmat3& m) { return mat_to_quat_select(m); }

std::array<double, 6> mat_to_6d(const dmat3& m) {
  return {at(m, 0, 0), at(m, 0, 1), at(m, 1, 0), at(m, 1, 1), at(m, 2, 0), at(m, 2, 1)};
}

dmat3 mat_from_6d(const double* six) {
  return mat_from_columns_select(dvec3(six[0], six[2], six[4]), dvec3(six[1], six[3], six[5]));  // row-interleaved
}

std::string axis_name(const dvec3& v) {
  for (int k = 0; k < 3; ++k)
    if (std::abs(std::abs(v[k]) - 1.0) < 1e-9) return std::string(v[k] > 0 ? "+" : "-") + "XYZ"[k];
  char text[96];
  std::snprintf(text, sizeof text, "(%.3f, %.3f, %.3f)", v.x, v.y, v.z);
  return text;
}

dmat3 yaw_mat(double radians) { return yaw_mat(std::cos(radians), std::sin(radians)); }

dmat3 yaw_mat(double c, double s) {
  dmat3 m(1.0);
  at(m, 0, 0) = c;
  at(m, 0, 2) = s;
  at(m, 2, 0) = -s;
  at(m, 2, 2) = c;
  return m;
}

dquat yaw_quat(double radians) {
  return dquat(std::cos(0.5 * radians), 0.0, std::sin(0.5 * radians), 0.0);
}

double turn_angle(const dquat& a, const dquat& b) {
  const dquat q = glm::conjugate(a) * b;
  return 2.0 * std::atan2(std::sqrt(q.x * q.x + q.y * q.y + q.z * q.z), std::abs(q.w));
}

// LaFAN1's utils.quat_slerp, preceded by the normalisation of benchmarks.py and followed by
// its renormalisation.
// q = (|v||w| + v·w, v × w) normalised: half the angle between them about v × w.
dquat shortest_arc(const dvec3& v, const dvec3& w) { return shortest_arc_select(v, w); }

dquat slerp_shorter_arc(const dquat& a_in, const dquat& b_in, double t) {
  const dquat a = unit_quat(a_in);  // a zero quaternion counts as the identity
  dquat b = unit_quat(b_in);
  double d = glm::dot(a, b);
  if (d < 0.0) {
    d = -d;
    b = -b;
  }
  double wa, wb;
  if (1.0 - d < 0.01) {
    wa = 1.0 - t;
    wb = t;
  } else {
    const double omega = std::acos(d), sin_omega = std::sin(omega);
    wa = std::sin((1.0 - t) * omega) / sin_omega;
    wb = std::sin(t * omega) / sin_omega;
  }
  return glm::normalize(wa * a + wb * b);
}

namespace {

// The uniform Catmull-Rom weights of p0..p3 at t in [0, 1] (between p1 and p2):
// P(t) = ½ [2 p1 + (p2 − p0) t + (2 p0 − 5 p1 + 4 p2 − p3) t² + (−p0 + 3 p1 − 3 p2 + p3) t³].
std::array<double, 4> catmull_rom_weights(double t) {
  const double t2 = t * t, t3 = t2 * t;
  return {0.5 * (-t + 2.0 * t2 - t3), 0.5 * (2.0 - 5.0 * t2 + 3.0 * t3), 0.5 * (t + 4.0 * t2 - 3.0 * t3),
          0.5 * (-t2 + t3)};
}

}  // namespace

dquat catmull_rom(const dquat& a, const dquat& b, const dquat& c, const dquat& d, double t) {
  // Each quaternion on the side of the one before (q and −q are one rotation), so the four lie
  // along one arc of the unit sphere in R⁴.
  const dquat q0 = glm::dot(a, b) < 0.0 ? -a : a;
  const dquat q2 = glm::dot(c, b) < 0.0 ? -c : c;
  const dquat q3 = glm::dot(d, q2) < 0.0 ? -d : d;
  const auto w = catmull_rom_weights(t);
  return unit_quat(w[0] * q0 + w[1] * b + w[2] * q2 + w[3] * q3);
}

dvec3 catmull_rom(const dvec3& a, const dvec3& b, const dvec3& c, const dvec3& d, double t) {
  const auto w = catmull_rom_weights(t);
  return w[0] * a + w[1] * b + w[2] * c + w[3] * d;
}

void make_continuous(dquat* q, int count, int stride, dquat reference) {
  for (int i = 0; i < count; ++i) {
    dquat& cur = q[static_cast<std::ptrdiff_t>(i) * stride];
    if (glm::dot(reference, cur) < 0.0) cur = -cur;
    // A zero (or NaN) quaternion has no sign to pass on: the chain goes on from the last one
    // that had, rather than leaving every later quaternion unchained.
    if (glm::dot(cur, cur) > 0.0 || !(glm::dot(reference, reference) > 0.0)) reference = cur;
  }
}

void make_continuous(dquat* q, int count, int stride) {
  if (count > 0) make_continuous(q, count, stride, q[0]);
}

}  // namespace silk
