// Left/right mirroring of a humanoid clip: every frame reflected through the character's
// sagittal plane, the left side moving as the right side did and the other way round. The
// trainer doubles its data with it (docs/features.md, "Mirroring").
#pragma once
#include <vector>
#include "silk/clip.hpp"
#include "silk/mapping.hpp"

namespace silk {

/// How one skeleton mirrors: the joint each joint becomes and, per joint, the improper
/// rotation Q_j between its own axes and its partner's reflected ones (G'_{s(j)} = P G_j Q_j).
struct MirrorRig {
  std::vector<int> partner;    // s(j): the paired joint, j itself on the midline
  std::vector<dmat3> axes;     // Q_j, det −1
  dvec3 normal{1.0, 0.0, 0.0}; // P's plane normal in the world: horizontal
  int hips = -1;               // it and the joints above it take the reflected translation
};

/// Pairs the skeleton's joints through `mapping` (unmapped joints by their side in the name
/// and their place among their siblings) and measures every Q_j from the clips' motion (one
/// skeleton; the more motion, the less any one pose's asymmetry decides). Throws silk::Error
/// naming the joint when the two sides do not match.
MirrorRig mirror_rig(const std::vector<Clip>& clips, const BodyMapping& mapping);

/// Local poses of the skeleton mirrored. Joints keep their own bone offsets; the joints from
/// the root to the hips take the reflected translation. Mirroring twice gives the poses back.
Poses mirror_poses(const Skeleton& skeleton, const Poses& local, const MirrorRig& rig);

/// The clip mirrored (mirror_poses): the same skeleton, frame time and channels.
Clip mirror_clip(const Clip& clip, const MirrorRig& rig);

}  // namespace silk
