// The LaFAN1 benchmark metrics and the sign fix for predictions (docs/benchmarks.md, "Metrics").
#include "silk/metrics.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <string>

#include "silk/error.hpp"
#include "silk/rotation.hpp"

namespace silk {
namespace {

std::size_t count(const Poses& p) {
  return static_cast<std::size_t>(p.frames) * static_cast<std::size_t>(p.joints);
}

// Every metric compares frame by frame and joint by joint, so the two inputs must agree in
// shape, hold data for that shape, and not be empty (a mean over no frames is undefined).
void require_same_shape(const Poses& truth, const Poses& prediction, const char* metric) {
  const std::string name(metric);
  if (truth.frames != prediction.frames || truth.joints != prediction.joints)
    throw Error(name + ": the truth has " + std::to_string(truth.frames) + " frames of " +
                std::to_string(truth.joints) + " joints but the prediction has " +
                std::to_string(prediction.frames) + " frames of " +
                std::to_string(prediction.joints) + " joints.");
  if (truth.frames <= 0 || truth.joints <= 0)
    throw Error(name + ": there are no frames to score.");
  if (truth.rotations.size() != count(truth) || prediction.rotations.size() != count(prediction))
    throw Error(name + ": a pose's rotation count does not match its frames times joints.");
}

double squared_distance(const dquat& a, const dquat& b) {
  const double dw = a.w - b.w, dx = a.x - b.x, dy = a.y - b.y, dz = a.z - b.z;
  return dw * dw + dx * dx + dy * dy + dz * dz;
}

// The four components of a quaternion as NPSS dimensions; their order does not matter.
double component(const dquat& q, int c) {
  switch (c) {
    case 0: return q.w;
    case 1: return q.x;
    case 2: return q.y;
    default: return q.z;
  }
}

// cos(2π m / L) for m = 0..L−1: every cosine the length-L DFT needs, since
// cos(2π k t / L) = cos(2π ((k t) mod L) / L).
std::vector<double> cos_table(int L) {
  const double pi = std::acos(-1.0);
  std::vector<double> table(static_cast<std::size_t>(L));
  for (int m = 0; m < L; ++m)
    table[m] = std::cos(2.0 * pi * static_cast<double>(m) / static_cast<double>(L));
  return table;
}

// The cumulative normalised power spectrum C of x[0..L) (RMIB's fast_npss): F_k = Re DFT(x)_k =
// Σ_t x_t cos(2π k t / L), P_k = F_k², C_k = Σ_{i ≤ k} P_i / Σ_i P_i. Returns Σ_k P_k.
// For real x, F_{L−k} = F_k, so only k ≤ L/2 is summed. A signal with no power has no
// spectrum to normalise: C is then left 0 everywhere.
double cumulative_spectrum(const std::vector<double>& x, const std::vector<double>& table,
                           std::vector<double>& c) {
  const int L = static_cast<int>(x.size());
  for (int k = 0; k <= L / 2; ++k) {
    double f = 0.0;
    for (int t = 0, m = 0; t < L; ++t, m = (m + k) % L) f += x[t] * table[m];  // m = k t mod L
    c[k] = f * f;
  }
  for (int k = L / 2 + 1; k < L; ++k) c[k] = c[L - k];
  double power = 0.0;
  for (int k = 0; k < L; ++k) power += c[k];
  double cumulative = 0.0;
  for (int k = 0; k < L; ++k) {
    cumulative += power > 0.0 ? c[k] / power : 0.0;
    c[k] = cumulative;
  }
  return power;
}

}  // namespace

double l2q(const Poses& truth, const Poses& prediction) {
  require_same_shape(truth, prediction, "L2Q");
  double sum = 0.0;
  for (int f = 0; f < truth.frames; ++f) {
    double d2 = 0.0;  // squared distance of the frame's 4J-vectors
    for (int j = 0; j < truth.joints; ++j)
      d2 += squared_distance(prediction.rotation(f, j), truth.rotation(f, j));
    sum += std::sqrt(d2);
  }
  return sum / static_cast<double>(truth.frames);
}

double l2p(const Poses& truth, const Poses& prediction, const std::vector<dvec3>& std) {
  require_same_shape(truth, prediction, "L2P");
  if (truth.positions.size() != count(truth) || prediction.positions.size() != count(prediction))
    throw Error("L2P: a pose's position count does not match its frames times joints.");
  if (std.size() != static_cast<std::size_t>(truth.joints))
    throw Error("L2P: " + std::to_string(std.size()) + " standard deviations given for " +
                std::to_string(truth.joints) + " joints.");
  for (const dvec3& s : std)
    for (int i = 0; i < 3; ++i)
      if (!(s[i] > 0.0) || !std::isfinite(s[i]))
        throw Error("L2P: every standard deviation must be positive and finite.");
  double sum = 0.0;
  for (int f = 0; f < truth.frames; ++f) {
    double d2 = 0.0;  // squared norm of the frame's z-scored 3J-vector difference
    for (int j = 0; j < truth.joints; ++j) {
      const dvec3 z = (prediction.position(f, j) - truth.position(f, j)) / std[j];
      d2 += z.x * z.x + z.y * z.y + z.z * z.z;
    }
    sum += std::sqrt(d2);
  }
  return sum / static_cast<double>(truth.frames);
}

double npss(const Poses& truth, const Poses& prediction, int window_length) {
  require_same_shape(truth, prediction, "NPSS");
  const int L = window_length;
  if (L <= 0) throw Error("NPSS: the window length must be positive.");
  if (truth.frames % L != 0)
    throw Error("NPSS: " + std::to_string(truth.frames) + " frames are not a whole number of " +
                std::to_string(L) + "-frame windows.");
  const std::vector<double> table = cos_table(L);
  std::vector<double> x(L), x_hat(L), c(L), c_hat(L);
  double weighted_emd = 0.0, total_weight = 0.0;
  for (int s = 0; s < truth.frames / L; ++s)
    for (int j = 0; j < truth.joints; ++j)
      for (int comp = 0; comp < 4; ++comp) {
        for (int t = 0; t < L; ++t) {
          x[t] = component(truth.rotation(s * L + t, j), comp);
          x_hat[t] = component(prediction.rotation(s * L + t, j), comp);
        }
        // The weight is the truth's total power: a dimension without any contributes nothing.
        const double weight = cumulative_spectrum(x, table, c);
        if (weight == 0.0) continue;
        cumulative_spectrum(x_hat, table, c_hat);
        double emd = 0.0;
        for (int k = 0; k < L; ++k) emd += std::abs(c_hat[k] - c[k]);
        weighted_emd += weight * emd;
        total_weight += weight;
      }
  // Unit quaternions always have power (their first frame is not all zero), so this only
  // rejects inputs that are not rotations.
  if (total_weight == 0.0) throw Error("NPSS: the truth has no power in any dimension.");
  return weighted_emd / total_weight;
}

void align_signs(Poses& prediction, const std::vector<dquat>& reference) {
  if (reference.size() != static_cast<std::size_t>(prediction.joints))
    throw Error("align_signs: " + std::to_string(reference.size()) +
                " reference rotations given for " + std::to_string(prediction.joints) +
                " joints.");
  if (prediction.rotations.size() != count(prediction))
    throw Error("align_signs: the rotation count does not match frames times joints.");
  if (prediction.frames == 0) return;
  // Frame-major storage: one joint's rotations are `joints` apart.
  for (int j = 0; j < prediction.joints; ++j)
    make_continuous(&prediction.rotations[static_cast<std::size_t>(j)], prediction.frames,
                    prediction.joints, reference[j]);
}

double skating_weight(double h, double margin) { return h < margin ? 2.0 - std::exp2(h / margin) : 0.0; }

// Per foot joint j and frame t, s_j(t) = v_j(t) (2 − 2^(h_j(t)/H)) if h_j(t) < H, else 0, with
// v_j(t) = |P_j,xz(t) − P_j,xz(t − 1)| the horizontal speed, h_j(t) = P_j,y(t) − ground_j the
// height above the joint's standing height and H its margin: a foot on the ground counts with
// its full speed, one H above it not at all, one below its standing height up to 2×. FS is the
// plain mean over every (foot joint, frame) pair, airborne frames included (they count 0):
//   FS = Σ_{w,t,j} s_j(t) / (S (window_length − 1) #feet).
// Two choices of ours: h is measured from each joint's standing height (the literature's clips
// put the toe at about y = 0, ours the ankle several cm up), and the mean runs over all pairs,
// not the touching ones only, so FS also falls when feet are on the ground less often. A
// window's first frame only gives the speed of its second: the benchmark passes the last
// context frame there, so a jump into the gap counts.
double foot_skating(const Poses& global, int window_length, const std::vector<FootJoint>& feet) {
  if (window_length < 2) throw Error("foot skating: a window needs at least two frames for a speed.");
  if (global.frames % window_length != 0)
    throw Error("foot skating: " + std::to_string(global.frames) + " frames are not whole windows of " +
                std::to_string(window_length) + ".");
  if (global.positions.size() != count(global))
    throw Error("foot skating: the position count does not match frames times joints.");
  for (const FootJoint& foot : feet)
    if (foot.joint < 0 || foot.joint >= global.joints)
      throw Error("foot skating: foot joint " + std::to_string(foot.joint) + " is not one of the " +
                  std::to_string(global.joints) + " joints.");
  if (feet.empty()) return 0.0;
  for (const FootJoint& foot : feet)
    if (!(foot.margin > 0.0)) throw Error("foot skating: the contact margin H must be positive.");
  double sum = 0.0;
  long long pairs = 0;
  for (int w = 0; w < global.frames / window_length; ++w)
    for (int t = w * window_length + 1; t < (w + 1) * window_length; ++t)
      for (const FootJoint& foot : feet) {
        ++pairs;
        const dvec3& p = global.position(t, foot.joint);
        const double weight = skating_weight(p.y - foot.ground, foot.margin);
        if (weight == 0.0) continue;  // s = 0 at or above H
        const dvec3& q = global.position(t - 1, foot.joint);
        sum += std::hypot(p.x - q.x, p.z - q.z) * weight;  // v (2 − 2^(h/H))
      }
  return pairs > 0 ? sum / static_cast<double>(pairs) : 0.0;
}

double key_acceleration(const Poses& global, int frame) {
  if (frame < 1 || frame + 1 >= global.frames)
    throw Error("key acceleration: frame " + std::to_string(frame) + " needs a frame before and after it in " +
                std::to_string(global.frames) + " frames.");
  if (global.positions.size() != count(global))
    throw Error("key acceleration: the position count does not match frames times joints.");
  double largest = 0.0;
  for (int j = 0; j < global.joints; ++j)
    largest = std::max(largest, glm::length(global.position(frame + 1, j) - 2.0 * global.position(frame, j) +
                                            global.position(frame - 1, j)));
  return largest;
}

// A sign flip of a quaternion is no step (turn_angle). A joint that spins in one frame (a limb
// whose IK flips its bend plane) shows here however briefly, while positions barely see a bone
// twisting about itself.
double rotation_step(const Poses& local, int first, int last) {
  if (first < 0 || first > last || last >= local.frames)
    throw Error("rotation step: frames " + std::to_string(first) + " to " + std::to_string(last) +
                " are not within the " + std::to_string(local.frames) + " frames.");
  if (local.rotations.size() != count(local))
    throw Error("rotation step: the rotation count does not match frames times joints.");
  double largest = 0.0;
  for (int f = first; f < last; ++f)
    for (int j = 0; j < local.joints; ++j) largest = std::max(largest, turn_angle(local.rotation(f, j), local.rotation(f + 1, j)));
  return largest * 180.0 / 3.14159265358979323846;
}

double bone_length_error(const Poses& global, const std::vector<int>& parents, const std::vector<dvec3>& offsets,
                         const std::vector<bool>& moving) {
  const std::size_t J = static_cast<std::size_t>(global.joints);
  if (parents.size() != J || offsets.size() != J || moving.size() != J)
    throw Error("bone-length error: parents, offsets and moving need one entry per joint (" + std::to_string(J) + ").");
  if (global.positions.size() != count(global))
    throw Error("bone-length error: the position count does not match frames times joints.");
  double worst = 0.0;
  for (int f = 0; f < global.frames; ++f)
    for (std::size_t j = 0; j < J; ++j) {
      const int p = parents[j];
      if (p < 0 || moving[j]) continue;
      const double length = glm::length(global.position(f, static_cast<int>(j)) - global.position(f, p));
      worst = std::max(worst, std::abs(length - glm::length(offsets[j])));
    }
  return worst;
}

}  // namespace silk
