#include "rotation_batch.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace silk {

dmat3 MatrixBatch::matrix(int k) const {
  dmat3 m;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) m[c][r] = entry(r, c)[k];  // GLM's m[column][row]
  return m;
}

void MatrixBatch::set(int k, const dmat3& m) {
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) entry(r, c)[k] = m[c][r];
}

// The loops below call the select forms of mat_from_6d and mat_to_quat (the very functions
// those call) over arrays that do not overlap, so that the compiler vectorises them.

void batch_from_6d(const double* const* six, int n, MatrixBatch& out, double* span) {
  out.resize(n);
  double *m00 = out.entry(0, 0), *m10 = out.entry(1, 0), *m20 = out.entry(2, 0);
  double *m01 = out.entry(0, 1), *m11 = out.entry(1, 1), *m21 = out.entry(2, 1);
  double *m02 = out.entry(0, 2), *m12 = out.entry(1, 2), *m22 = out.entry(2, 2);
  // The 6D rows by entry first: column 0 (a) into the first column's arrays, column 1 (b) into
  // the second's, each overwritten in place by its Gram-Schmidt column.
  for (int k = 0; k < n; ++k) {
    const double* r = six[k];
    m00[k] = r[0], m01[k] = r[1], m10[k] = r[2], m11[k] = r[3], m20[k] = r[4], m21[k] = r[5];
  }
  if (span) {
    SILK_INDEPENDENT_ITERATIONS
    for (int k = 0; k < n; ++k)
      span[k] = glm::length(glm::cross(dvec3(m00[k], m10[k], m20[k]), dvec3(m01[k], m11[k], m21[k])));
  }
  SILK_INDEPENDENT_ITERATIONS
  for (int k = 0; k < n; ++k) {
    const dmat3 r = mat_from_columns_select(dvec3(m00[k], m10[k], m20[k]), dvec3(m01[k], m11[k], m21[k]));
    m00[k] = r[0][0], m10[k] = r[0][1], m20[k] = r[0][2];
    m01[k] = r[1][0], m11[k] = r[1][1], m21[k] = r[1][2];
    m02[k] = r[2][0], m12[k] = r[2][1], m22[k] = r[2][2];
  }
}

void batch_to_quat(const MatrixBatch& m, dquat* q) {
  const int n = m.size();
  const double *e00 = m.entry(0, 0), *e01 = m.entry(0, 1), *e02 = m.entry(0, 2);
  const double *e10 = m.entry(1, 0), *e11 = m.entry(1, 1), *e12 = m.entry(1, 2);
  const double *e20 = m.entry(2, 0), *e21 = m.entry(2, 1), *e22 = m.entry(2, 2);
  std::vector<double> out(static_cast<std::size_t>(4) * n);
  double *ow = out.data(), *ox = ow + n, *oy = ox + n, *oz = oy + n;
  SILK_INDEPENDENT_ITERATIONS
  for (int k = 0; k < n; ++k) {
    const dmat3 matrix(dvec3(e00[k], e10[k], e20[k]), dvec3(e01[k], e11[k], e21[k]), dvec3(e02[k], e12[k], e22[k]));
    const dquat r = mat_to_quat_select(matrix);
    ow[k] = r.w, ox[k] = r.x, oy[k] = r.y, oz[k] = r.z;
  }
  for (int k = 0; k < n; ++k) q[k] = dquat(ow[k], ox[k], oy[k], oz[k]);
}

}  // namespace silk
