// The in-betweening pipeline: a clip and a set of keys -> the clip with every gap between two
// keys filled by SILK, interpolation or zero velocity. Gaps are filled first to last, each as
// one window of the network: the context frames before it as filled so far (frame 0 repeated
// before the clip begins), the key after it as the target, and the input's frame after the
// target (past the clip's end, the target again). Frames outside the gaps are returned exactly
// as they came. Other rigs and frame rates reach the model through the mapping and the
// retargeting: docs/retargeting.md.
#pragma once
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "silk/clip.hpp"
#include "silk/ik.hpp"
#include "silk/mapping.hpp"
#include "silk/mirror.hpp"
#include "silk/model_file.hpp"
#include "silk/model_io.hpp"
#include "silk/retarget.hpp"

namespace silk {

enum class InbetweenMethod { Silk, Interp, Zero };
std::string to_string(InbetweenMethod method);
InbetweenMethod parse_inbetween_method(const std::string& text);  // "silk" | "interp" | "zero"

/// Parses keys such as "0-9,40,80" (frames from 0, inclusive ranges, increasing) for a clip of
/// `frames` frames. Throws silk::Error naming the offending item: a non-number, a backward range,
/// a frame outside the clip, keys out of order or repeated, fewer than two keys.
std::vector<int> parse_keys(const std::string& text, int frames);

struct Gap {
  int start_key = 0;  // a: the last key before the gap
  int target = 0;     // b: the key after it; the gap is frames (a, b)
  int length() const { return target - start_key - 1; }
};

/// The frame rate the model works at: clips of other rates are resampled to it.
constexpr double kModelFps = 30.0;
/// The longest gap SILK fills unless told otherwise, in model frames (4 s).
constexpr int kDefaultMaxGap = 120;
/// Whether SILK averages each gap with its mirror's unless told otherwise (InbetweenOptions).
constexpr bool kDefaultMirror = true;

/// The gap's length on the model's time, for a clip of `frame_time` seconds per frame: keys a
/// and b are round((b − a) · 30 · frame_time) model frames apart. The limit on gaps is in these.
int model_gap_length(const Gap& gap, double frame_time);

/// Throws silk::Error unless the keys are increasing frames of a clip of `frames` frames.
void check_keys(const std::vector<int>& keys, int frames);

/// The gaps between consecutive keys (keys sorted, unique).
std::vector<Gap> find_gaps(const std::vector<int>& keys);

struct InbetweenOptions {
  InbetweenMethod method = InbetweenMethod::Silk;
  // Required for Silk. Shared: an Inbetweener made from these options reads it on every run,
  // and keeps it alive itself instead of its caller having to.
  std::shared_ptr<const SilkModel> model;
  // The longest gap SILK fills. Its relative positional encoding is a function of the offset,
  // so it runs past the 30 frames it was trained on; the paper evaluates 45. Beyond this the
  // user is told to add a key.
  int max_gap = kDefaultMaxGap;
  // Leave a gap longer than max_gap as it is (InbetweenResult::skipped) instead of refusing
  // the keys: the page fills what it can while it says which gaps it left.
  bool skip_long_gaps = false;
  int threads = 1;  // for the network's matrix products
  // IK after the network (ik.hpp), for Silk only: off, limbs (each limb's end toward the
  // network's predicted position) or limbs+feet (and feet locked during contacts).
  IkMode ik = kDefaultIkMode;
  // Mirror averaging, for Silk only: each gap in-betweened twice, as given and mirrored left
  // for right (mirror.hpp, on the model's skeleton), the second mirrored back and the two
  // averaged before the IK. Two network passes; the average errs less than one pass in nearly
  // every cell of every data set scored (the model card's "mirror averaging" row). A model
  // whose skeleton has no mirror (its sides do not pair) runs one pass.
  bool mirror = kDefaultMirror;
  // The clip's mapping onto the body parts, for SILK on a skeleton other than the model's:
  // null to find it (map_skeleton); a given mapping also sends the model's own skeleton
  // through the retargeting.
  const BodyMapping* mapping = nullptr;
  // A retargeting prepared for the clip's skeleton (Retarget), reused across runs instead of
  // measuring the clip again: the benchmark's windows, the npm package's clip.mapping.
  std::shared_ptr<const Retarget> retarget;
};

struct InbetweenResult {
  Clip clip;
  std::vector<Gap> gaps;  // the gaps filled
  std::vector<bool> filled;  // per frame: true where the clip was in-betweened
  // How the clip reached the model: empty when it is the model's skeleton at 30 fps, else one
  // line ("retargeted onto the model's skeleton (scale 0.93), 120 fps resampled to 30").
  std::string retargeting;
  std::vector<Gap> skipped;  // gaps longer than max_gap, left as they are (skip_long_gaps)
};

/// True when SILK runs on the clip without retargeting: the model's skeleton (its joint names
/// and parents, its bones within 10 degrees and 0.7-1.4 times the model's) at 30 fps.
bool fits_directly(const SilkModel& model, const Clip& clip);

/// The retargeting of the clip's skeleton onto the model's: `mapping` or, when null, the one
/// map_skeleton finds. Throws silk::Error saying why SILK cannot run on a skeleton that is
/// not a humanoid.
std::shared_ptr<const Retarget> retarget_for(const SilkModel& model, const Clip& clip, const BodyMapping* mapping = nullptr);

/// Fills gaps again and again with one method: the network and its buffers are made once, and
/// what SILK measures on a clip (its retargeting, the IK's feet) is kept for the next run on it.
/// Throws silk::Error when Silk has no model or one whose velocity mode cannot take new keys.
class Inbetweener {
 public:
  explicit Inbetweener(const InbetweenOptions& options);
  ~Inbetweener();
  Inbetweener(Inbetweener&&) noexcept;
  Inbetweener& operator=(Inbetweener&&) noexcept;

  /// Fills every gap between the keys. Throws silk::Error when the keys are not increasing
  /// frames of the clip, the clip's skeleton is not the model's, or a gap is longer than
  /// options.max_gap (unless options.skip_long_gaps).
  InbetweenResult run(const Clip& clip, const std::vector<int>& keys);
  /// The same with this run's mapping and retargeting in place of the options' (each null:
  /// found from the clip, as there): one engine serves clips of many rigs, each with its
  /// Retarget measured once (the npm package keeps one per clip).
  InbetweenResult run(const Clip& clip, const std::vector<int>& keys, const BodyMapping* mapping,
                      std::shared_ptr<const Retarget> retarget);
  /// The options it was made with: its model among them, for retargetings measured outside.
  const InbetweenOptions& options() const { return options_; }

 private:
  struct Network;
  struct Measured;  // the last clip a run measured, and what it measured
  InbetweenOptions options_;
  std::unique_ptr<Network> network_;
  std::unique_ptr<Measured> measured_;
};

/// One SILK run split at the network, for a network that runs outside the core (the npm
/// package's ONNX Runtime backend, whose runs are asynchronous): the checks, windows and
/// reconstruction of Inbetweener::run, one network pass at a time.
///   InbetweenSteps steps(model, clip, keys, options);
///   while (!steps.done()) { output = network(steps.tokens()); steps.apply(output); }
///   InbetweenResult result = steps.take_result();
/// `model` and `clip` must outlive it. Of `options` it reads max_gap, skip_long_gaps, ik,
/// mirror, mapping and retarget (not method, model or threads). Each gap takes one pass, two
/// with options.mirror, then the IK, as in Inbetweener::run.
class InbetweenSteps {
 public:
  /// Throws silk::Error as Inbetweener's constructor and run() do for the Silk method.
  InbetweenSteps(const SilkModel& model, const Clip& clip, const std::vector<int>& keys,
                 const InbetweenOptions& options = {});
  ~InbetweenSteps();

  bool done() const { return next_ >= result_.gaps.size(); }
  /// The current pass's network input: token_count() rows of the model's d_in floats.
  const std::vector<float>& tokens() const { return tokens_; }
  int token_count() const;
  /// Takes the network's output for tokens() (token_count() rows of the model's d_out floats):
  /// the current gap is filled after its last pass, and the next gap's first pass comes up.
  void apply(const float* output_rows);
  /// The clip as filled so far: every gap once done().
  const InbetweenResult& result() const { return result_; }
  InbetweenResult take_result() { return std::move(result_); }

 private:
  friend class Inbetweener;
  // What a run measures on its clip before the first gap, from the clip alone: how it reaches
  // the model (retarget, null when it fits directly), the IK's limbs and feet on it, and the
  // mirror of the model's skeleton (null without mirror averaging).
  struct Setup {
    std::shared_ptr<const Retarget> retarget;
    IkRig rig;
    double floor = 0.0;  // the model's floor_height
    std::shared_ptr<const MirrorRig> mirror;
  };
  static Setup measure(const SilkModel& model, const Clip& clip, const InbetweenOptions& options,
                       const BodyMapping* mapping, std::shared_ptr<const Retarget> retarget);
  // The run on a clip measured already, its keys and max_gap checked.
  InbetweenSteps(const SilkModel& model, const Clip& clip, const std::vector<int>& keys,
                 const InbetweenOptions& options, Setup setup);
  void prepare();  // the window and tokens of gap next_
  void prepare_mirrored(const Skeleton& skeleton, const WindowShape& shape);  // and its mirror's
  void take_retargeted_gap();  // the clip's gap frames from the model's window
  // The window's tokens and features_ (model_input), of the window lowered first where it stands
  // above the floor: a window standing there (window_lift) is lowered onto it for the network
  // and the IK, and raised back before its gap is taken.
  void window_tokens(const Skeleton& skeleton, const WindowShape& shape);
  void lower_window(const Skeleton& skeleton, const WindowShape& shape);  // by window_lift of features_
  void raise_window(const Skeleton& skeleton, const WindowShape& shape);

  const SilkModel& model_;
  const Clip& input_;
  SkeletonProfile profile_;
  // The retargeting path (null for a clip that fits directly): the model's rig, the clip's
  // retargeting, and the current window's model frames and their step in clip frames.
  std::shared_ptr<const Retarget> retarget_;
  int missing_ = 0;
  double step_ = 1.0;
  IkMode ik_;
  IkRig rig_;
  InbetweenResult result_;
  std::size_t next_ = 0;
  Poses window_;
  double floor_ = 0.0;              // the model's floor_height
  double lift_ = 0.0;               // window_lift of window_: how far it is lowered for the network
  std::vector<dvec3> hip_position_;  // window_'s hip local positions before it was lowered
  std::vector<float> tokens_;
  WindowFeatures features_;  // what the tokens measured on window_, for its reconstruction
  std::vector<dvec3> predicted_;  // the network's global positions of the gap, for IK
  // Mirror averaging: the mirror of window_ and what its tokens measured, whether the current
  // pass is its (tokens_ then holds its tokens), and the network's output of the first pass.
  std::shared_ptr<const MirrorRig> mirror_;
  Poses mirrored_;
  std::vector<float> mirrored_tokens_;
  WindowFeatures mirrored_features_;
  bool mirrored_pass_ = false;
  std::vector<float> first_output_;
};

/// Inbetweener(options).run(clip, keys).
InbetweenResult inbetween(const Clip& clip, const std::vector<int>& keys, const InbetweenOptions& options);

}  // namespace silk
