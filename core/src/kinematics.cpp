// Forward kinematics and its inverse (RMIB's quat_fk and quat_ik), one forward loop over the joints: the
// skeleton lists parents before their children, so a parent's global pose is always ready.
#include "silk/kinematics.hpp"

#include <algorithm>

#include <cstddef>
#include <string>

#include "rotation_batch.hpp"
#include "silk/error.hpp"

namespace silk {
namespace {

void check_shape(const Skeleton& skeleton, const Poses& poses, const char* what) {
  if (poses.joints != skeleton.size())
    throw Error(std::string(what) + ": the poses have " + std::to_string(poses.joints) +
                " joints but the skeleton has " + std::to_string(skeleton.size()));
  const std::size_t n = static_cast<std::size_t>(poses.frames) * poses.joints;
  if (poses.rotations.size() != n || poses.positions.size() != n)
    throw Error(std::string(what) + ": the poses hold " + std::to_string(poses.rotations.size()) +
                " rotations and " + std::to_string(poses.positions.size()) +
                " positions, expected " + std::to_string(n) + " of each");
}

// Frames [first, end): G_j = G_p · L_j, P_j = P_p + G_p · o_j. Joint by joint, every frame at
// once: a joint's frames are independent of each other, so the loop over them vectorises.
void fk_frames(const Skeleton& skeleton, const Poses& local, int first, int end, Poses& global) {
  const int J = local.joints;
  const dquat* lr = local.rotations.data();
  const dvec3* lp = local.positions.data();
  dquat* gr = global.rotations.data();
  dvec3* gp = global.positions.data();
  for (int j = 0; j < J; ++j) {
    const int p = skeleton.joints[j].parent;
    if (p < 0) {
      for (int f = first; f < end; ++f) gr[f * J + j] = lr[f * J + j], gp[f * J + j] = lp[f * J + j];
      continue;
    }
    SILK_INDEPENDENT_ITERATIONS
    for (int f = first; f < end; ++f) {
      const dquat parent = gr[f * J + p];
      gr[f * J + j] = parent * lr[f * J + j];
      gp[f * J + j] = gp[f * J + p] + parent * lp[f * J + j];
    }
  }
}

void check_frames(const Poses& local, int first, int end, const Poses& global) {
  if (first < 0 || end > local.frames || first > end || global.frames != local.frames || global.joints != local.joints)
    throw Error("forward_kinematics_frames: frames [" + std::to_string(first) + ", " + std::to_string(end) +
                ") or the global poses do not fit the local ones");
}

}  // namespace

Poses forward_kinematics(const Skeleton& skeleton, const Poses& local) {
  check_shape(skeleton, local, "forward_kinematics");
  Poses global(local.frames, local.joints);
  fk_frames(skeleton, local, 0, local.frames, global);
  return global;
}

void forward_kinematics_frames(const Skeleton& skeleton, const Poses& local, int first, int end, Poses& global) {
  check_shape(skeleton, local, "forward_kinematics_frames");
  check_frames(local, first, end, global);
  fk_frames(skeleton, local, first, end, global);
}

std::vector<int> subtree_joints(const Skeleton& skeleton, const std::vector<int>& roots) {
  // Parents come first, so a joint is in a subtree when it is a root or its parent is in one.
  std::vector<char> in(static_cast<std::size_t>(skeleton.size()), 0);
  std::vector<int> joints;
  for (int j = 0; j < skeleton.size(); ++j) {
    const int p = skeleton.joints[static_cast<std::size_t>(j)].parent;
    in[static_cast<std::size_t>(j)] = std::find(roots.begin(), roots.end(), j) != roots.end() ||
                                      (p >= 0 && p < j && in[static_cast<std::size_t>(p)]);
    if (in[static_cast<std::size_t>(j)]) joints.push_back(j);
  }
  return joints;
}

Poses global_to_local(const Skeleton& skeleton, const Poses& global) {
  check_shape(skeleton, global, "global_to_local");
  Poses local(global.frames, global.joints);
  for (int f = 0; f < global.frames; ++f)
    for (int j = 0; j < global.joints; ++j) {
      const int p = skeleton.joints[j].parent;
      if (p < 0) {
        local.rotation(f, j) = global.rotation(f, j);
        local.position(f, j) = global.position(f, j);
      } else {
        // L_j = G_p⁻¹ · G_j,  o_j = G_p⁻¹ (P_j − P_p). Rotations are unit quaternions (as
        // FK's q · v assumes too), so the inverse is the conjugate.
        const dquat inv = glm::conjugate(global.rotation(f, p));
        local.rotation(f, j) = inv * global.rotation(f, j);
        local.position(f, j) = inv * (global.position(f, j) - global.position(f, p));
      }
    }
  return local;
}

void make_rotations_continuous(Poses& local) {
  // Joint j's rotations over time sit `joints` elements apart in the frame-major storage.
  for (int j = 0; j < local.joints; ++j)
    make_continuous(local.rotations.data() + j, local.frames, local.joints);
}

Poses sampled_global(const Clip& clip, int most) {
  const int F = clip.frames(), n = std::min(F, std::max(1, most));
  Poses local(n, clip.local.joints);
  for (int i = 0; i < n; ++i) {
    const int f = n == 1 ? 0 : static_cast<int>((static_cast<long long>(i) * (F - 1)) / (n - 1));
    for (int j = 0; j < local.joints; ++j) {
      local.rotation(i, j) = clip.local.rotation(f, j);
      local.position(i, j) = clip.local.position(f, j);
    }
  }
  return forward_kinematics(clip.skeleton, local);
}

}  // namespace silk
