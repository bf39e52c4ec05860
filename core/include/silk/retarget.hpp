// Retargeting between a clip's skeleton and the model's, through an anatomical frame per mapped
// joint measured from the motion (never the zero pose): rotations, bone directions and the hips'
// translation onto the other skeleton and back. The derivation: docs/retargeting.md.
#pragma once
#include <memory>
#include <vector>

#include "silk/clip.hpp"
#include "silk/mapping.hpp"

namespace silk {

struct SilkModel;

/// The model's side: its skeleton (joints, parents, offsets), mapping and reference poses.
struct ModelRig {
  Skeleton skeleton;
  BodyMapping mapping;
  Poses poses;  // global poses in root space: the model file's reference poses, else its mean pose
  double ankle_ground = 0.0;  // the standing height of its ankles (builtin_ankle_height), 0 if unknown
};
/// Throws silk::Error when the model's skeleton is not a humanoid the mapping finds.
ModelRig model_rig(const SilkModel& model);

class Retarget {
 public:
  /// Measures the clip's frames from its motion. The result serves every clip of the same
  /// skeleton (windows of the clip, other takes of the rig).
  Retarget(const Clip& clip, const BodyMapping& mapping, std::shared_ptr<const ModelRig> model);

  /// One local pose of the clip's skeleton (rotations and positions of every joint) to one
  /// of the model's, in the model's units.
  void to_model(const dquat* rotations, const dvec3* positions, dquat* model_rotations, dvec3* model_positions) const;

  /// One local pose of the model's skeleton back onto the clip's: `rotations`, `positions` hold
  /// the clip's pose to start from and receive the result. Unmapped joints, and mapped ones the
  /// clip never moves, keep their rotation, but those between two mapped ones (extra spine,
  /// twist bones) share the model's turn evenly.
  void from_model(const dquat* model_rotations, const dvec3* model_positions, dquat* rotations, dvec3* positions) const;

  /// True when from_model reads the joint's input rotation: it does not cover the joint, the
  /// clip holds the joint (not the hips) still in every frame: the rig does not move it, or
  /// the joint ends a chain of joints that share its turn.
  bool reads_start(int clip_joint) const { return reads_start_[static_cast<std::size_t>(clip_joint)]; }

  /// Model units per clip unit (the legs' length ratio).
  double scale() const { return scale_; }
  const BodyMapping& mapping() const { return mapping_; }
  const Skeleton& clip_skeleton() const { return clip_skeleton_; }
  const ModelRig& model() const { return *model_; }
  /// The clip's sampled frames retargeted onto the model's skeleton, as global poses.
  const Poses& model_samples() const { return model_samples_; }

 private:
  // Joints the mapping leaves between two linked joints, above → joints → below (extra spine
  // joints, twist bones); those that turn in the clip and lie on no other chain share.
  struct Share {
    int above = -1, below = -1;
    std::vector<int> joints;    // top to bottom
    std::vector<bool> shares;   // per joint
    // Per joint: for a twist bone (its child stays in line in the clip: it only turns about
    // its bone), that bone's direction in its own axes: it takes the twist of its share only.
    std::vector<dvec3> twist_axis;
    int sharing = 0;
  };
  void share_turn(const Share& share, const dquat& above, const dquat& below, dquat* rotations) const;

  struct Link {
    int model = -1, clip = -1;  // the joint on either side
    int model_next = -1, clip_next = -1;  // the part its bone points to, for the swing (-1: none)
    dquat offset{1, 0, 0, 0};   // O_j: model local axes -> clip local axes
    bool build_turned = false;  // O_j carries the build's elevation (Role::Build): no swing
  };
  Skeleton clip_skeleton_;
  std::shared_ptr<const ModelRig> model_;
  BodyMapping mapping_;
  std::vector<Link> links_;           // in the model's joint order
  std::vector<Share> shares_;
  std::vector<bool> reads_start_;     // per clip joint
  std::vector<bool> still_;           // per clip joint: mapped, not the hips, the same in every frame
  std::vector<int> link_of_clip_;     // clip joint -> link index or -1
  std::vector<int> link_of_model_;    // model joint -> link index or -1
  std::vector<dquat> model_rest_local_;  // unmapped model joints: their mean local rotation
  std::vector<dvec3> model_offsets_;
  dquat up_{1, 0, 0, 0};              // W
  double scale_ = 1.0;
  double lift_ = 0.0;
  Poses model_samples_;  // model units the hips rise so the clip's feet stand as the model's do
  int clip_mover_ = -1;               // the clip joint whose position channels move the hips
};

}  // namespace silk
