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

 private:
  int n_ = 0;
  std::unique_ptr<double[]> entries_;
};

/// mat_from_6d of n 6D rotations, the k-th at six[k] (pointers, so the rows may lie anywhere),
/// into `out` (resized to n): the same Gram-Schmidt, the identity where it degenerates.
void batch_from_6d(const double* const* six, int n, MatrixBatch& out);

/// mat_to_quat of every matrix of the batch (Shepperd's method, w ≥ 0), into q[0, n).
void batch_to_quat(const MatrixBatch& m, dquat* q);

}  // namespace silk
