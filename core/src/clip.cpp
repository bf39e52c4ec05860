// Skeleton and Poses helpers.
#include "silk/clip.hpp"

#include <string>

#include "silk/error.hpp"

namespace silk {

int Skeleton::find(const std::string& name) const {
  for (int j = 0; j < size(); ++j)
    if (joints[j].name == name) return j;
  return -1;
}

std::vector<int> Skeleton::parents() const {
  std::vector<int> out;
  out.reserve(joints.size());
  for (const Joint& j : joints) out.push_back(j.parent);
  return out;
}

std::vector<std::string> Skeleton::names() const {
  std::vector<std::string> out;
  out.reserve(joints.size());
  for (const Joint& j : joints) out.push_back(j.name);
  return out;
}

bool Skeleton::is_ancestor(int ancestor, int joint) const {
  // At most size() steps up, so a malformed parent table (a cycle) cannot loop forever.
  for (int steps = 0; joint >= 0 && joint < size() && steps <= size(); ++steps) {
    if (joint == ancestor) return true;
    joint = joints[joint].parent;
  }
  return false;
}

Poses::Poses(int frame_count, int joint_count) : frames(frame_count), joints(joint_count) {
  if (frame_count < 0 || joint_count < 0)
    throw Error("Poses: expected counts of 0 or more, found " + std::to_string(frame_count) +
                " frames and " + std::to_string(joint_count) + " joints");
  const std::size_t n = static_cast<std::size_t>(frame_count) * static_cast<std::size_t>(joint_count);
  rotations.assign(n, dquat(1.0, 0.0, 0.0, 0.0));
  positions.assign(n, dvec3(0.0));
}

Poses Poses::slice(int first, int count) const {
  if (first < 0 || count < 0 || first > frames - count)
    throw Error("Poses::slice: frames [" + std::to_string(first) + ", " +
                std::to_string(static_cast<long long>(first) + count) + ") are outside the " +
                std::to_string(frames) + " frames there are");
  Poses out;
  out.frames = count;
  out.joints = joints;
  const auto begin = static_cast<std::ptrdiff_t>(index(first, 0));
  const auto end = static_cast<std::ptrdiff_t>(index(first + count, 0));
  out.rotations.assign(rotations.begin() + begin, rotations.begin() + end);
  out.positions.assign(positions.begin() + begin, positions.begin() + end);
  return out;
}

}  // namespace silk
