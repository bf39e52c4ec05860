// A trained SILK model: the .safetensors file written by models/train (its README, "The model file").
//
// Tensors: SilkTransformer's state_dict, float32. Metadata: one key, "config", a JSON object
// with the format and version, the preset, the network sizes, the feature layout and velocity
// mode, the skeleton (profile, hip, forward axis, joint names, parents, offsets), the
// normalisation statistics and a record of the training.
#pragma once
#include <string>
#include <string_view>
#include <vector>


#include "silk/clip.hpp"
#include "silk/features.hpp"
#include "silk/profile.hpp"
#include "silk/transformer.hpp"

namespace silk {

struct SilkModel {
  std::string source;  // the file it came from, for messages
  std::string preset;  // "tiny", "small", "paper", ...
  TransformerConfig network;
  VelocityMode velocity_mode = VelocityMode::Causal;
  OutputMode output_mode = OutputMode::Absolute;  // features.output_mode (absent: absolute)
  int context = kPaperContext;
  // The skeleton it was trained on.
  std::string profile_name;
  int hip = -1;
  dvec3 forward{0.0};
  std::vector<std::string> joints;
  std::vector<int> parents;
  std::vector<dvec3> offsets;
  FeatureStats stats;
  // Poses of its training motion, each a row of static features (9J + 4: root-space positions
  // and rotations), that the retargeting measures the model's skeleton on (retarget.hpp);
  // empty in files written before them: the statistics' mean pose stands in.
  std::vector<std::vector<double>> reference_poses;
  std::string training = "null";  // the config's free-form "training" record as JSON text
  TensorMap tensors;

  /// The profile the model's features were computed with, resolved for its own skeleton.
  SkeletonProfile profile() const;
  /// Where its training motion stands: the median over the reference poses (else the mean
  /// pose) of the lowest joint of the hip and below, in model units (Bandai Namco: a standing
  /// toe, 4.2 cm); infinity for a model made without either. window_lift lowers a body
  /// standing higher onto it.
  double floor_height() const;
};

/// Parses and checks a model file's bytes completely before anything uses it: the container
/// (safetensors.hpp), the config's presence and JSON, the format and version, the feature
/// layout and its version, the velocity and output modes, the sizes (d_in = 18J + 8,
/// d_out = 9J + 4, d_model a multiple of the heads), the skeleton (parents before children,
/// hip in range, a forward axis), the statistics (sizes, finite, std > 0), the reference poses
/// (rows of 9J + 4 finite numbers), and every tensor's shape. Each failure is one sentence that starts with `source_name`.
SilkModel parse_model_file(std::string_view bytes, const std::string& source_name);
SilkModel read_model_file(const std::string& path);

/// Refuses (silk::Error) a clip skeleton whose joint names or parents are not the model's.
void check_skeleton_fits(const SilkModel& model, const Skeleton& skeleton, const std::string& clip_name);

}  // namespace silk
