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

// The loops below are branch-free (every condition a select) and read and write arrays that
// do not overlap, so that the compiler vectorises them; their arithmetic is mat_from_6d's and
// mat_to_quat's, step for step.

void batch_from_6d(const double* const* six, int n, MatrixBatch& out) {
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
  constexpr double kHuge = 1e150, kTiny = 1e-12, kMax = std::numeric_limits<double>::max();
  SILK_INDEPENDENT_ITERATIONS
  for (int k = 0; k < n; ++k) {
    double ax = m00[k], ay = m10[k], az = m20[k], bx = m01[k], by = m11[k], bz = m21[k];
    // Only directions matter: a column whose squared length would overflow is scaled down.
    const double ma = std::max(std::max(std::abs(ax), std::abs(ay)), std::abs(az));
    const double sa = ((ma > kHuge) & (ma <= kMax)) ? 1.0 / ma : 1.0;
    ax *= sa, ay *= sa, az *= sa;
    const double mb = std::max(std::max(std::abs(bx), std::abs(by)), std::abs(bz));
    const double sb = ((mb > kHuge) & (mb <= kMax)) ? 1.0 / mb : 1.0;
    bx *= sb, by *= sb, bz *= sb;
    const double a_len = std::sqrt(ax * ax + ay * ay + az * az), ia = 1.0 / a_len;
    const double c0x = ax * ia, c0y = ay * ia, c0z = az * ia;
    const double d = c0x * bx + c0y * by + c0z * bz;
    const double px = bx - d * c0x, py = by - d * c0y, pz = bz - d * c0z;
    const double b_len = std::sqrt(px * px + py * py + pz * pz), ib = 1.0 / b_len;
    const double c1x = px * ib, c1y = py * ib, c1z = pz * ib;
    const bool ok = (a_len > kTiny) & (b_len > kTiny);  // false for NaN too: the identity
    m00[k] = ok ? c0x : 1.0, m10[k] = ok ? c0y : 0.0, m20[k] = ok ? c0z : 0.0;
    m01[k] = ok ? c1x : 0.0, m11[k] = ok ? c1y : 1.0, m21[k] = ok ? c1z : 0.0;
    m02[k] = ok ? c0y * c1z - c0z * c1y : 0.0;
    m12[k] = ok ? c0z * c1x - c0x * c1z : 0.0;
    m22[k] = ok ? c0x * c1y - c0y * c1x : 1.0;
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
    const double m00 = e00[k], m11 = e11[k], m22 = e22[k], trace = m00 + m11 + m22;
    // Shepperd's case: the largest of 4w², 4x², 4y², 4z², as mat_to_quat picks it.
    const bool cw = trace >= m00 && trace >= m11 && trace >= m22;
    const bool cx = !cw && m00 >= m11 && m00 >= m22;
    const bool cy = !cw && !cx && m11 >= m22;
    const double t = cw ? 1.0 + trace : cx ? 1.0 + m00 - m11 - m22 : cy ? 1.0 - m00 + m11 - m22 : 1.0 - m00 - m11 + m22;
    const double r = 2.0 * std::sqrt(std::max(0.0, t)), s = 1.0 / r, big = 0.25 * r;
    const double a = (e21[k] - e12[k]) * s, b = (e02[k] - e20[k]) * s, c = (e10[k] - e01[k]) * s;
    const double d = (e01[k] + e10[k]) * s, e = (e02[k] + e20[k]) * s, f = (e12[k] + e21[k]) * s;
    double w = cw ? big : cx ? a : cy ? b : c;
    double x = cw ? a : cx ? big : cy ? d : e;
    double y = cw ? b : cx ? d : cy ? big : f;
    double z = cw ? c : cx ? e : cy ? f : big;
    // glm::normalize: the identity for a zero quaternion; then w ≥ 0.
    const double len = std::sqrt(w * w + x * x + y * y + z * z), il = 1.0 / len;
    const bool zero = len <= 0.0;
    w = zero ? 1.0 : w * il, x = zero ? 0.0 : x * il, y = zero ? 0.0 : y * il, z = zero ? 0.0 : z * il;
    const double sign = w < 0.0 ? -1.0 : 1.0;
    ow[k] = sign * w, ox[k] = sign * x, oy[k] = sign * y, oz[k] = sign * z;
  }
  for (int k = 0; k < n; ++k) q[k] = dquat(ow[k], ox[k], oy[k], oz[k]);
}

}  // namespace silk
