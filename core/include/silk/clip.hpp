// Skeleton, poses and clips: the data every other module works on.
#pragma once
#include <string>
#include <vector>

#include "silk/rotation.hpp"

namespace silk {

/// One BVH channel: a translation or a rotation along one axis.
struct Channel {
  enum class Kind { Position, Rotation };
  Kind kind;
  Axis axis;
  bool operator==(const Channel& o) const { return kind == o.kind && axis == o.axis; }
};

struct Joint {
  std::string name;
  int parent = -1;                // index of the parent joint; -1 for the root
  dvec3 offset{0.0};              // OFFSET in the parent's frame
  std::vector<Channel> channels;  // in file order: 0, 3 or 6 of them
  bool has_end_site = false;
  dvec3 end_site{0.0};            // OFFSET of the End Site, when there is one
};

/// Joints in file (depth-first) order, so a parent always comes before its children.
struct Skeleton {
  std::vector<Joint> joints;

  int size() const { return static_cast<int>(joints.size()); }
  /// Index of the joint called `name`, or -1.
  int find(const std::string& name) const;
  std::vector<int> parents() const;
  std::vector<std::string> names() const;
  /// True when `ancestor` is `joint` or lies on the path from `joint` to the root.
  bool is_ancestor(int ancestor, int joint) const;
};

/// A transform per joint per frame, frame-major: element f * joints + j. Local poses are
/// relative to the parent joint; global poses are in the world.
struct Poses {
  int frames = 0;
  int joints = 0;
  std::vector<dquat> rotations;
  std::vector<dvec3> positions;

  Poses() = default;
  Poses(int frame_count, int joint_count);
  dquat& rotation(int f, int j) { return rotations[index(f, j)]; }
  const dquat& rotation(int f, int j) const { return rotations[index(f, j)]; }
  dvec3& position(int f, int j) { return positions[index(f, j)]; }
  const dvec3& position(int f, int j) const { return positions[index(f, j)]; }
  /// Frames [first, first + count) as their own Poses.
  Poses slice(int first, int count) const;

 private:
  std::size_t index(int f, int j) const { return static_cast<std::size_t>(f) * joints + j; }
};

/// The frame times a clip may have, in seconds: from 100,000 frames a second to one frame an
/// hour. No capture lies outside them, and inside them every count of frames on the model's
/// 30 fps time stays far from the limits of an int.
inline constexpr double kShortestFrameTime = 1e-5;
inline constexpr double kLongestFrameTime = 3600.0;
/// Whether a clip may have this frame time (NaN and infinity may not).
inline bool usable_frame_time(double seconds) {
  return seconds >= kShortestFrameTime && seconds <= kLongestFrameTime;
}

/// A motion clip: the skeleton and its local poses. A joint's local position is its
/// position channels where it has them (BVH position channels replace the OFFSET) and its
/// OFFSET otherwise; its local rotation is the product of its rotation channels.
struct Clip {
  Skeleton skeleton;
  double frame_time = 1.0 / 30.0;  // seconds
  Poses local;

  int frames() const { return local.frames; }
};

}  // namespace silk
