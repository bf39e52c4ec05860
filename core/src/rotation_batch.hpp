// Many rotations at once: the 6D decoding and the matrix-to-quaternion step of rotation.hpp,
// laid out by entry so that the loops over rotations vectorise. Each rotation costs a few
// square roots and divisions in a chain; one at a time, a reconstruction waits on their
// latency, while side by side they fill the vector units. Not public API.
#pragma once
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

namespace silk {

/// n rotation matrices by entry: entry(r, c)[k] is entry (row r, column c) of matrix k.
class MatrixBatch {
 public:
  explicit MatrixBatch(int n = 0) { resize(n); }
  void resize(int n) {
    n_ = n;
    entries_.assign(static_cast<std::size_t>(9) * static_cast<std::size_t>(n), 0.0);
  }
  int size() const { return n_; }
  double* entry(int r, int c) { return entries_.data() + static_cast<std::size_t>(3 * r + c) * n_; }
  const double* entry(int r, int c) const { return entries_.data() + static_cast<std::size_t>(3 * r + c) * n_; }
  dmat3 matrix(int k) const;  // matrix k as a dmat3

 private:
  int n_ = 0;
  std::vector<double> entries_;
};

/// mat_from_6d of n 6D rotations, the k-th at six[k] (pointers, so the rows may lie anywhere),
/// into `out` (resized to n): the same Gram-Schmidt, the identity where it degenerates.
void batch_from_6d(const double* const* six, int n, MatrixBatch& out);

/// mat_to_quat of every matrix of the batch (Shepperd's method, w ≥ 0), into q[0, n).
void batch_to_quat(const MatrixBatch& m, dquat* q);

}  // namespace silk
