// The zero-velocity and interpolation baselines of the LaFAN1 benchmark (RMIB's benchmark_interpolation).
#include "silk/baselines.hpp"

#include <cstddef>
#include <string>

#include "silk/error.hpp"

namespace silk {
namespace {

void require_gap(const Poses& local, int hip, int last_known, int target, const char* baseline) {
  const std::string name(baseline);
  if (hip < 0 || hip >= local.joints)
    throw Error(name + ": hip joint " + std::to_string(hip) + " is not one of the " +
                std::to_string(local.joints) + " joints.");
  if (last_known < 0 || target <= last_known || target >= local.frames)
    throw Error(name + ": the frames " + std::to_string(last_known) + " and " +
                std::to_string(target) + " must be increasing and within the " +
                std::to_string(local.frames) + " frames.");
  const std::size_t n =
      static_cast<std::size_t>(local.frames) * static_cast<std::size_t>(local.joints);
  if (local.rotations.size() != n || local.positions.size() != n)
    throw Error(name + ": the pose's data does not match its frames times joints.");
}

}  // namespace

void fill_zero_velocity(Poses& local, int hip, int last_known, int target) {
  require_gap(local, hip, last_known, target, "zero-velocity");
  for (int f = last_known + 1; f < target; ++f) {
    for (int j = 0; j < local.joints; ++j) local.rotation(f, j) = local.rotation(last_known, j);
    local.position(f, hip) = local.position(last_known, hip);
  }
}

void fill_interpolation(Poses& local, int hip, int last_known, int target) {
  require_gap(local, hip, last_known, target, "interpolation");
  const int L = target - last_known - 1;
  const double step = 1.0 / static_cast<double>(L + 1);
  const dvec3 p0 = local.position(last_known, hip);
  const dvec3 p1 = local.position(target, hip);
  for (int k = 1; k <= L; ++k) {
    // np.linspace(0, 1, L + 2, dtype=float32)[k]: k · (1 / (L + 1)) in float64, then rounded
    // to float32; the float32 weight then meets float64 poses.
    const double w = static_cast<double>(static_cast<float>(static_cast<double>(k) * step));
    const int f = last_known + k;
    for (int j = 0; j < local.joints; ++j)
      local.rotation(f, j) =
          slerp_shorter_arc(local.rotation(last_known, j), local.rotation(target, j), w);
    local.position(f, hip) = p0 + w * (p1 - p0);  // the official start + w · offset
  }
}

}  // namespace silk
