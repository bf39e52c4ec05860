// The in-betweening benchmarks (docs/benchmarks.md): LaFAN1 exactly as RMIB's official code
// defines it, the same protocol on Bandai Namco with its fixed split, and on clips of any rig.
#pragma once
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "silk/clip.hpp"
#include "silk/inbetween.hpp"
#include "silk/profile.hpp"

namespace silk {

struct Protocol {
  std::string name;  // "lafan1" or "bandai"
  int context = kPaperContext;
  std::vector<int> lengths = {5, 15, 30, 45};
  int stats_window = 50, stats_offset = 20;
  int test_window = 65, test_offset = 40;
};

/// Start frames of the windows of a clip: i = 0, offset, ... while i + window < frames.
std::vector<int> window_starts(int frames, int window, int offset);

/// LaFAN1's subject of a file name: the token after the last underscore ("subject5").
std::string lafan1_subject(const std::string& file_name);

enum class BandaiSplit { Train, TestTakes, TestStyles };
/// The fixed split (docs/benchmarks.md) of a file named dataset-N_{content}_{style}_{ID}.bvh.
BandaiSplit bandai_split(const std::string& file_name);
std::string to_string(BandaiSplit split);          // "train", "test-takes", "test-styles"
BandaiSplit parse_bandai_split(const std::string& text);

/// RMIB's X-forward normalisation of one window of local poses: the root joint's transform is
/// moved so that the hips' mean ground position is the origin and the hips' forward axis
/// points along +X at `facing_frame`. Every other joint's local transform is unchanged.
void normalise_window(Poses& local, const Skeleton& skeleton, const SkeletonProfile& profile,
                      int facing_frame);

/// What the training clips give the benchmark.
struct BenchmarkStats {
  Skeleton skeleton;             // of the training clips: test clips must have the same
  std::vector<dvec3> mean, std;  // of every joint's global position (σ guarded: 0 -> 1)
  std::vector<dvec3> offsets;    // local positions of the first window's first frame
  long long windows = 0;
};

/// Gets told about long work: a short label, items done, items in all.
using Progress = std::function<void(const std::string& what, int done, int total)>;

/// Skeleton, profile and clips of a benchmark, read from `paths` in sorted name order. Every
/// clip must have the same skeleton as the first (joint names and parents).
struct Dataset {
  Skeleton skeleton;
  SkeletonProfile profile;
  std::vector<std::string> names;  // file names, sorted
  std::vector<Clip> clips;         // rotations made continuous over the whole clip
  std::vector<FootJoint> feet;     // foot skating's joints (none: FS is 0)
  std::vector<int> scored;         // the joints L2P, L2Q and NPSS read (empty: all)
};
Dataset load_dataset(std::vector<std::string> paths, const Progress& progress = {});

/// Statistics over the training windows of `paths` (read one file at a time).
BenchmarkStats compute_stats(std::vector<std::string> paths, const Protocol& protocol,
                             const Progress& progress = {});
/// The same over the clips of a dataset, with its profile.
BenchmarkStats compute_stats(const Dataset& data, const Protocol& protocol);

/// The normalised test windows of a dataset: local rotations of every joint; local positions
/// per frame for the root and the joints down to the hip, the statistics' offsets elsewhere.
std::vector<Poses> test_windows(const Dataset& test, const Protocol& protocol,
                                const BenchmarkStats& stats);

/// An in-betweening method as the benchmark calls it: fill frames [context, target) of the
/// window's local poses, reading only frames before `context`, the target and the frame
/// after it. Frames outside the gap must be left as they are.
using Method = std::function<void(Poses& window, int context, int target)>;

struct Scores {
  double l2p = 0, l2q = 0, npss = 0;
  // Foot skating (metrics.hpp, cm/frame) of the frames [C − 1, C + L) of every window (the
  // last context frame gives the first transition frame's speed), on the profile's feet
  // (ik.hpp skating_joints); 0 for a skeleton without feet. And the bone-length error.
  double foot_skating = 0, bone_length_error = 0;
  // KA: key_acceleration (metrics.hpp) averaged over both keys of every window.
  double key_acceleration = 0;
  // RS: rotation_step (metrics.hpp, degrees) of the transitions from the last context frame
  // to the target, averaged over windows.
  double rotation_step = 0;
  // POP: the share of windows (0..1) whose largest local rotation step (as RS) exceeds the
  // ground truth's own largest in that window by more than kPopMargin: a flip or a spin.
  double pop_rate = 0;
};
/// Degrees a window's largest rotation step may exceed the capture's before it counts as a pop.
constexpr double kPopMargin = 30.0;
struct MethodScores {
  std::string method;
  std::map<int, Scores> by_length;
};
struct BenchmarkResult {
  std::string protocol;
  int windows = 0;
  std::vector<MethodScores> methods;
  std::map<int, double> truth_foot_skating;       // the ground truth's own, per L
  std::map<int, double> truth_key_acceleration;  // likewise
  std::map<int, double> truth_rotation_step;     // likewise
  std::string default_method;  // the row a user gets by default (default_silk_method) when scored, else "interp"
};

/// Scores every method at every length of the protocol.
BenchmarkResult evaluate(const Dataset& test, const std::vector<Poses>& windows,
                         const BenchmarkStats& stats, const Protocol& protocol,
                         const std::vector<std::pair<std::string, Method>>& methods,
                         const Progress& progress = {});

/// The two official baselines as Methods ("zerov", "interp") for this skeleton.
std::vector<std::pair<std::string, Method>> baseline_methods(const SkeletonProfile& profile);

/// The in-betweening pipeline as a Method: each window is a clip whose frames before `context`
/// and the target are keys, filled by `inbetweener` exactly as `silk inbetween` fills a gap.
Method inbetweener_method(std::shared_ptr<Inbetweener> inbetweener, const Skeleton& skeleton,
                          double frame_time = 1.0 / 30.0);

/// A SILK row's name: "silk", then "+mirror" with mirror averaging and "+" the IK setting
/// unless it is off ("silk+mirror+limbs+feet").
std::string silk_method_name(IkMode ik, bool mirror);
/// The row a user gets by default: silk_method_name(kDefaultIkMode, kDefaultMirror).
std::string default_silk_method();

/// The model's rows, each in-betweened as `silk inbetween --ik ... --mirror ...` does: "silk"
/// (IK off, one pass: the network alone, as the Python evaluation scores it), "silk+mirror"
/// (IK off, mirror averaged), then one per IK setting on the default mirroring
/// ("silk+mirror+limbs", "silk+mirror+limbs+feet"). `max_gap`: the longest gap the windows
/// hold, in model frames (the protocol's longest L, or more where its gaps, rounded to a
/// clip's frames, take longer).
/// A skeleton other than the model's goes through `retarget` (inbetween.hpp), at `frame_time`.
std::vector<std::pair<std::string, Method>> silk_methods(std::shared_ptr<const SilkModel> model, const Skeleton& skeleton,
                                                         int max_gap, int threads = 1, std::shared_ptr<const Retarget> retarget = nullptr,
                                                         double frame_time = 1.0 / 30.0);

/// The Bandai Namco protocol on clips of any humanoid rig and frame rate, counted in 30 fps
/// frames and scored on the clips' own frames (docs/benchmarks.md): zerov, interp and, with a
/// model (null: none), every SILK row through the retargeting.
BenchmarkResult benchmark_clips(const std::vector<std::string>& paths, std::shared_ptr<const SilkModel> model, int threads = 1,
                                const Progress& progress = {});

/// Methods × lengths for L2Q, L2P and NPSS, each cell with its ratio to "interp", then foot
/// skating (FS, cm/frame), key acceleration (KA, cm/frame²) and rotation step (RS, degrees),
/// each with the ground truth's own as a last row.
std::string format_table(const BenchmarkResult& result);
/// The result as JSON text, indented by two spaces: {"protocol", "windows", "default_method",
/// "methods": {name: {"L2P": {"5": x, ...}, "L2Q", "NPSS", "FS", "KA", "RS",
/// "POP", "bone_length_error"}}, "ground_truth": {"FS", "KA", "RS"}}.
std::string to_json(const BenchmarkResult& result);

}  // namespace silk
