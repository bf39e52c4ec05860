// Many rotations at once: the 6D decoding and the matrix-to-quaternion step of rotation.hpp,
// laid out by entry so that the loops over rotations vectorise. Each rotation costs a few
// square roots and divisions in a chain; one at a time, a reconstruction waits on their
// latency, while side by side they fill the vector units. Not public API.
#pragma once
#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <vector>

#include "silk/rotation.hpp"

// Before a loop whose iterations touch disjoint elements of arrays the compiler cannot tell
// apart (slices of one buffer): it vectorises without checking for overlaps at run time.
#if defined(__clang__)
#define SILK_INDEPENDENT_ITERATIONS _Pragma("clang loop vectorize(assume_safety)")
#elif defined(__GNUC__)
#define SILK_INDEPENDENT_ITERATIONS _Pragma("GCC ivdep")
#else
#define SILK_INDEPENDENT_ITERATIONS
#endif

// On a function a loop over many entries calls: inlined, so that the loop can vectorise.
#if defined(__GNUC__)
#define SILK_INLINE [[gnu::always_inline]] inline
#else
#define SILK_INLINE inline
#endif

namespace silk {

/// shortest_arc (rotation.hpp) with every case a select, so that a loop calling it vectorises:
/// (|v||w| + v·w, v × w) normalised; the identity when v or w is zero; half a turn about a
/// perpendicular (glm::angleAxis(π, ·): w = cos π/2 in double) when they are opposite.
inline dquat shortest_arc_select(const dvec3& v, const dvec3& w) {
  const double vv = glm::dot(v, v), lvw = std::sqrt(vv * glm::dot(w, w)), c = glm::dot(v, w);
  const dvec3 axis = glm::normalize(glm::cross(v, std::abs(v.x) < 0.6 * std::sqrt(vv) ? dvec3(1, 0, 0) : dvec3(0, 1, 0)));
  const dquat half_turn(6.123233995736766e-17, axis.x, axis.y, axis.z);
  const dquat arc = glm::normalize(dquat(lvw + c, glm::cross(v, w)));
  return !(lvw > 1e-12) ? dquat(1, 0, 0, 0) : c < (-1.0 + 1e-12) * lvw ? half_turn : arc;
}

/// q / |q| (rotation.cpp's unit_quat) with selects: one of squared norm beyond 1e±280 is scaled
/// by its largest component first; zero gives the identity, inf or NaN gives NaN.
SILK_INLINE dquat unit_quat_select(const dquat& q) {
  const double d = glm::dot(q, q);
  const double m = std::max(std::max(std::abs(q.w), std::abs(q.x)), std::max(std::abs(q.y), std::abs(q.z)));
  const bool scale = !((d > 1e-280) & (d < 1e280)) & (m > 0.0) & (m <= std::numeric_limits<double>::max());
  return glm::normalize(scale ? q * (1.0 / m) : q);
}

/// The first two columns of quat_to_mat(q) for a unit quaternion q: where the bones point
/// (column 0) and the 6D's second column.
SILK_INLINE void quat_columns(const dquat& q, dvec3& c0, dvec3& c1) {
  const double w = q.w, x = q.x, y = q.y, z = q.z;
  c0 = dvec3(1 - 2 * (y * y + z * z), 2 * (x * y + w * z), 2 * (x * z - w * y));
  c1 = dvec3(2 * (x * y - w * z), 1 - 2 * (x * x + z * z), 2 * (y * z + w * x));
}

/// mat_from_6d (rotation.hpp) with selects, from the 6D's two columns: Gram-Schmidt, a column
/// whose squared length would overflow scaled down first, the identity where it degenerates
/// (a column of length 1e-12 or less, or not finite).
SILK_INLINE dmat3 mat_from_columns_select(dvec3 a, dvec3 b) {
  constexpr double kHuge = 1e150, kTiny = 1e-12, kMax = std::numeric_limits<double>::max();
  const double ma = std::max(std::max(std::abs(a.x), std::abs(a.y)), std::abs(a.z));
  const double mb = std::max(std::max(std::abs(b.x), std::abs(b.y)), std::abs(b.z));
  a *= ((ma > kHuge) & (ma <= kMax)) ? 1.0 / ma : 1.0;
  b *= ((mb > kHuge) & (mb <= kMax)) ? 1.0 / mb : 1.0;
  const double a_len = glm::length(a);
  const dvec3 c0 = a * (1.0 / a_len);
  const dvec3 b_perp = b - glm::dot(c0, b) * c0;
  const double b_len = glm::length(b_perp);
  const dvec3 c1 = b_perp * (1.0 / b_len);
  const bool ok = (a_len > kTiny) & (b_len > kTiny);  // false for NaN too
  return ok ? dmat3(c0, c1, glm::cross(c0, c1)) : dmat3(1.0);  // GLM's constructor takes columns
}

/// mat_to_quat (rotation.hpp) with selects: Shepperd's method, the square root of the largest
/// of 4w², 4x², 4y², 4z² (read off the trace and diagonal), normalised as glm::normalize does,
/// w ≥ 0.
SILK_INLINE dquat mat_to_quat_select(const dmat3& m) {
  // GLM's m[column][row]: e_rc = m[c][r].
  const double m00 = m[0][0], m11 = m[1][1], m22 = m[2][2], trace = m00 + m11 + m22;
  const bool cw = trace >= m00 && trace >= m11 && trace >= m22;
  const bool cx = !cw && m00 >= m11 && m00 >= m22;
  const bool cy = !cw && !cx && m11 >= m22;
  const double t = cw ? 1.0 + trace : cx ? 1.0 + m00 - m11 - m22 : cy ? 1.0 - m00 + m11 - m22 : 1.0 - m00 - m11 + m22;
  const double r = 2.0 * std::sqrt(std::max(0.0, t)), s = 1.0 / r, big = 0.25 * r;
  const double a = (m[1][2] - m[2][1]) * s, b = (m[2][0] - m[0][2]) * s, c = (m[0][1] - m[1][0]) * s;
  const double d = (m[1][0] + m[0][1]) * s, e = (m[2][0] + m[0][2]) * s, f = (m[2][1] + m[1][2]) * s;
  const dquat q(cw ? big : cx ? a : cy ? b : c, cw ? a : cx ? big : cy ? d : e, cw ? b : cx ? d : cy ? big : f,
                cw ? c : cx ? e : cy ? f : big);
  const dquat unit = glm::normalize(q);  // the identity for a zero quaternion
  return unit.w < 0.0 ? -unit : unit;
}

/// n rotation matrices by entry: entry(r, c)[k] is entry (row r, column c) of matrix k.
class MatrixBatch {
 public:
  explicit MatrixBatch(int n = 0) { resize(n); }
  /// Room for n matrices, their entries left unset (whoever fills a batch writes every one).
  void resize(int n) {
    n_ = n;
    entries_.reset(new double[static_cast<std::size_t>(9) * static_cast<std::size_t>(n)]);
  }
  int size() const { return n_; }
  double* entry(int r, int c) { return entries_.get() + static_cast<std::size_t>(3 * r + c) * n_; }
  const double* entry(int r, int c) const { return entries_.get() + static_cast<std::size_t>(3 * r + c) * n_; }
  dmat3 matrix(int k) const;  // matrix k as a dmat3
  void set(int k, const dmat3& m);

 private:
  int n_ = 0;
  std::unique_ptr<double[]> entries_;
};

/// mat_from_6d of n 6D rotations, the k-th at six[k] (pointers, so the rows may lie anywhere),
/// into `out` (resized to n): the same Gram-Schmidt, the identity where it degenerates. With
/// `span` (n numbers), also how sure each is: |c1 × c2| of its two columns as given.
void batch_from_6d(const double* const* six, int n, MatrixBatch& out, double* span = nullptr);

/// mat_to_quat of every matrix of the batch (Shepperd's method, w ≥ 0), into q[0, n).
void batch_to_quat(const MatrixBatch& m, dquat* q);

}  // namespace silk
