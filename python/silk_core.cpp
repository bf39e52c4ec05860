// silk_core: the SILK core for the PyTorch trainer (pybind11). Every motion feature is computed
// here, by the same C++ functions the CLI, the benchmark and the wasm module use; Python only
// moves arrays and trains. Poses and raw features are float64 arrays, network tokens float32.
// A failure of the core (silk::Error) is raised as ValueError with the core's message.
//
//   read_bvh(path) -> Clip: .names .parents .offsets (J,3) .frame_time .frames
//                   .rotations (F,J,4) local, w x y z   .positions (F,J,3) local   .profile
//   Profile: .name .known .hip .forward (3,) .message        builtin_profile_names() -> [str]
//   window_starts(frames, window, offset) -> [int]           (i + window < frames, as RMIB)
//   bandai_split(file_name) -> "train" | "test-takes" | "test-styles"
//   lafan1_subject(file_name) -> "subject5"
//   static_size(J) = 9J+4 = output_size(J),  input_size(J) = 18J+8
//
//   FeatureStats(input_mean, input_std, output_mean, output_std)   .to_dict()  .from_dict(d)
//   TrainingSet(paths, window=42, offset=5, context=10, dtype="float32", mirror=False, arm_turns=0,
//               seed=0, progress=None)
//       .statics (N, window, 9J+4) relative to each window's frame context-1
//       .files  .window_file (N,)  .window_start (N,)  .window_mirrored  .window_arms_turned
//       .names .parents .offsets .profile
//       .feature_stats(mode, indices=None) -> FeatureStats
//   feature_stats(statics, mode, context=10, indices=None) -> FeatureStats
//   model_inputs(statics, missing, mode, stats, start=0, context=10) -> (B, C+M+1, 18J+8) float32
//   model_targets(statics, missing, stats, start=0, context=10, output='absolute') -> (B, C+M+1, 9J+4)
//
//   Benchmark(train_paths, test_paths, protocol="bandai")  (the CLI's `silk benchmark`)
//       .windows .lengths .context .joints .files
//       .model_inputs(L, mode, stats) -> (S, C+L+1, 18J+8) float32, one row per test window
//       .model_targets(L, stats, output='absolute') -> (S, C+L+1, 9J+4) float32, the ground truth's output
//       .score(L, outputs (S, C+L+1, 9J+4), stats, output='absolute') -> {"L2P", "L2Q", "NPSS"}
//       .evaluate({name: (stats, {L: outputs}[, output])}, baselines=True) -> Result
//       .baselines() -> Result (zerov, interp)
//   Result: .table() (the CLI's table)  .json() (the CLI's --json text)  .to_dict()
//
// Training windows: statics are relative to each window's frame context-1; model_inputs and
// model_targets crop frames [start, start + C+M+2) of each window (start: an int or one per
// window) and re-reference the crop to its own frame start+C-1, so a random crop inside a
// longer window (models/train/README.md, "Training choices") costs nothing extra. Missing tokens of the input are 0.
// Benchmark scores go through apply_model_output and silk::evaluate, the CLI's code, so a
// model's outputs score here exactly as the CLI will score the same outputs.
//
// Velocity modes are "paper" or "causal" (features.hpp); the paper mode reads the first
// missing frame, so it is usable only where that frame is recorded (model_io.hpp). Output
// modes are "absolute" (the paper's) or "interpolation-residual" (features.hpp).
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <utility>
#include <vector>


#include "common.hpp"  // core/src: require()
#include "silk/benchmark.hpp"
#include "silk/bvh.hpp"
#include "silk/error.hpp"
#include "silk/features.hpp"
#include "silk/kinematics.hpp"
#include "silk/mapping.hpp"
#include "silk/mirror.hpp"
#include "silk/model_io.hpp"
#include "silk/profile.hpp"

namespace py = pybind11;
using namespace pybind11::literals;
using silk::require;

namespace {

// ---- arrays ------------------------------------------------------------------------------

using Doubles = py::array_t<double, py::array::c_style | py::array::forcecast>;
using Floats = py::array_t<float, py::array::c_style | py::array::forcecast>;

// A NumPy array that owns `values` (no copy: a training set's statics are gigabytes).
template <class T>
py::array_t<T> owned_array(std::vector<T>&& values, const std::vector<py::ssize_t>& shape) {
  auto* heap = new std::vector<T>(std::move(values));
  py::capsule owner(heap, [](void* p) { delete static_cast<std::vector<T>*>(p); });
  return py::array_t<T>(shape, heap->data(), owner);
}

py::array_t<double> vec3_array(const std::vector<silk::dvec3>& v) {
  std::vector<double> out;
  out.reserve(v.size() * 3);
  for (const silk::dvec3& p : v) out.insert(out.end(), {p.x, p.y, p.z});
  return owned_array(std::move(out), {static_cast<py::ssize_t>(v.size()), 3});
}

py::array_t<double> vector_array(const std::vector<double>& v) {
  return owned_array(std::vector<double>(v), {static_cast<py::ssize_t>(v.size())});
}

std::vector<double> array_vector(const Doubles& a, const char* name) {
  require(a.ndim() == 1, std::string(name) + " must be a 1-D array");
  return std::vector<double>(a.data(), a.data() + a.size());
}

std::vector<silk::dvec3> header_offsets(const silk::Skeleton& skeleton) {
  std::vector<silk::dvec3> out;
  for (const silk::Joint& j : skeleton.joints) out.push_back(j.offset);
  return out;
}

// ---- clips and profiles --------------------------------------------------------------------

struct PyClip {
  silk::Clip clip;
};

py::array_t<double> rotations_array(const silk::Poses& p) {
  std::vector<double> out;
  out.reserve(p.rotations.size() * 4);
  for (const silk::dquat& q : p.rotations) out.insert(out.end(), {q.w, q.x, q.y, q.z});  // glm stores x y z w
  return owned_array(std::move(out), {p.frames, p.joints, 4});
}

py::array_t<double> positions_array(const silk::Poses& p) {
  std::vector<double> out;
  out.reserve(p.positions.size() * 3);
  for (const silk::dvec3& v : p.positions) out.insert(out.end(), {v.x, v.y, v.z});
  return owned_array(std::move(out), {p.frames, p.joints, 3});
}

// ---- feature statistics --------------------------------------------------------------------

silk::FeatureStats make_stats(const Doubles& input_mean, const Doubles& input_std,
                              const Doubles& output_mean, const Doubles& output_std) {
  silk::FeatureStats s{array_vector(input_mean, "input_mean"), array_vector(input_std, "input_std"),
                       array_vector(output_mean, "output_mean"), array_vector(output_std, "output_std")};
  require(s.input_mean.size() == s.input_std.size() && s.output_mean.size() == s.output_std.size(),
          "feature statistics need one mean and one std per feature");
  for (const auto* v : {&s.input_mean, &s.output_mean})
    for (double x : *v) require(std::isfinite(x), "feature statistics hold a non-finite mean");
  for (const auto* v : {&s.input_std, &s.output_std})
    for (double x : *v) require(std::isfinite(x) && x > 0, "feature statistics hold a std that is not positive and finite");
  return s;
}

py::dict stats_dict(const silk::FeatureStats& s) {
  return py::dict("input_mean"_a = vector_array(s.input_mean), "input_std"_a = vector_array(s.input_std),
                  "output_mean"_a = vector_array(s.output_mean), "output_std"_a = vector_array(s.output_std));
}

silk::FeatureStats stats_from_dict(const py::dict& d) {
  for (const char* key : {"input_mean", "input_std", "output_mean", "output_std"})
    require(d.contains(key), std::string("feature statistics need '") + key + "'");
  return make_stats(d["input_mean"].cast<Doubles>(), d["input_std"].cast<Doubles>(),
                    d["output_mean"].cast<Doubles>(), d["output_std"].cast<Doubles>());
}

// ---- windows to tokens, batched ------------------------------------------------------------

// A batch of windows' static rows, (B, frames, 9J + 4), float32 or float64: a training set's
// float32 statics are read as they are, never copied whole to float64.
struct StaticsBatch {
  py::array array;  // C-contiguous, float32 or float64
  bool single = false;
  int batch = 0, frames = 0, joints = 0;

  // Frames [first, first + count) of window b, in double.
  std::vector<double> rows(int b, int first, int count) const {
    const auto S = static_cast<std::size_t>(silk::FeatureLayout{joints}.static_size());
    const std::size_t begin = (static_cast<std::size_t>(b) * frames + first) * S;
    const std::size_t end = begin + static_cast<std::size_t>(count) * S;
    if (single) {
      const float* x = static_cast<const float*>(array.data());
      return std::vector<double>(x + begin, x + end);
    }
    const double* x = static_cast<const double*>(array.data());
    return std::vector<double>(x + begin, x + end);
  }
};

StaticsBatch statics_batch(const py::array& statics) {
  StaticsBatch s;
  s.single = statics.dtype().equal(py::dtype::of<float>());
  if (s.single)
    s.array = py::array_t<float, py::array::c_style | py::array::forcecast>::ensure(statics);
  else
    s.array = Doubles::ensure(statics);
  require(s.array && s.array.ndim() == 3, "statics must be a float array (windows, frames, 9J+4)");
  const auto width = s.array.shape(2);
  require(width >= 13 && (width - 4) % 9 == 0, "the last axis of statics must hold 9J+4 features");
  s.batch = static_cast<int>(s.array.shape(0));
  s.frames = static_cast<int>(s.array.shape(1));
  s.joints = static_cast<int>((width - 4) / 9);
  return s;
}

// One start frame per window: an int for all, or a sequence of B ints.
std::vector<int> crop_starts(const py::object& start, int batch) {
  if (py::isinstance<py::int_>(start)) return std::vector<int>(static_cast<std::size_t>(batch), start.cast<int>());
  std::vector<int> starts = start.cast<std::vector<int>>();
  require(static_cast<int>(starts.size()) == batch, "start needs one frame per window (" + std::to_string(batch) + ")");
  return starts;
}

// Frames [start, start + shape.frames()) of window b, relative to the crop's last context frame.
std::vector<double> cropped_statics(const StaticsBatch& s, int b, int start, const silk::WindowShape& shape) {
  require(start >= 0 && start + shape.frames() <= s.frames,
          "a crop of " + std::to_string(shape.frames()) + " frames at frame " + std::to_string(start) +
              " does not fit windows of " + std::to_string(s.frames) + " frames");
  std::vector<double> rows = s.rows(b, start, shape.frames());
  silk::rebase_statics(rows.data(), shape.frames(), silk::FeatureLayout{s.joints}, shape.context - 1);
  return rows;
}

silk::WindowShape batch_shape(int context, int missing) {
  require(context >= 1 && missing >= 0, "context must be at least 1 and missing at least 0");
  return {context, missing};
}

py::array_t<float> model_inputs(const py::array& statics, int missing, const std::string& mode,
                                const silk::FeatureStats& stats, const py::object& start, int context) {
  const StaticsBatch s = statics_batch(statics);
  const silk::WindowShape shape = batch_shape(context, missing);
  const silk::VelocityMode m = silk::parse_velocity_mode(mode);
  const std::vector<int> starts = crop_starts(start, s.batch);
  const silk::FeatureLayout layout{s.joints};
  const std::size_t per_window = static_cast<std::size_t>(shape.tokens()) * layout.input_size();
  std::vector<float> out(per_window * s.batch);
  {
    py::gil_scoped_release released;
    for (int b = 0; b < s.batch; ++b) {
      const std::vector<float> x =
          silk::normalised_input(cropped_statics(s, b, starts[b], shape), layout, shape, m, stats);
      std::copy(x.begin(), x.end(), out.begin() + static_cast<std::ptrdiff_t>(per_window * b));
    }
  }
  return owned_array(std::move(out), {s.batch, shape.tokens(), layout.input_size()});
}

py::array_t<float> model_targets(const py::array& statics, int missing, const silk::FeatureStats& stats,
                                 const py::object& start, int context, const std::string& output) {
  const StaticsBatch s = statics_batch(statics);
  const silk::WindowShape shape = batch_shape(context, missing);
  const silk::OutputMode mode = silk::parse_output_mode(output);
  const std::vector<int> starts = crop_starts(start, s.batch);
  const silk::FeatureLayout layout{s.joints};
  const std::size_t per_window = static_cast<std::size_t>(shape.tokens()) * layout.output_size();
  std::vector<float> out(per_window * s.batch);
  {
    py::gil_scoped_release released;
    for (int b = 0; b < s.batch; ++b) {
      const std::vector<float> y =
          silk::normalised_output(cropped_statics(s, b, starts[b], shape), layout, shape, stats, mode);
      std::copy(y.begin(), y.end(), out.begin() + static_cast<std::ptrdiff_t>(per_window * b));
    }
  }
  return owned_array(std::move(out), {s.batch, shape.tokens(), layout.output_size()});
}

// Statistics over whole windows: every token of a window of W frames (C context, W − C − 2
// missing, the target), as the trainer sees them with every frame known.
silk::FeatureStats feature_stats(const py::array& statics, const std::string& mode, int context,
                                 const py::object& indices) {
  const StaticsBatch s = statics_batch(statics);
  const silk::VelocityMode m = silk::parse_velocity_mode(mode);
  require(s.frames >= context + 2, "windows of " + std::to_string(s.frames) + " frames are shorter than " +
                                       std::to_string(context) + " context frames, a target and one more");
  const silk::WindowShape shape{context, s.frames - context - 2};
  std::vector<int> which;
  if (indices.is_none())
    for (int b = 0; b < s.batch; ++b) which.push_back(b);
  else
    which = indices.cast<std::vector<int>>();
  const silk::FeatureLayout layout{s.joints};
  py::gil_scoped_release released;
  silk::FeatureStatsAccumulator acc(layout);
  for (int b : which) {
    require(b >= 0 && b < s.batch, "window index " + std::to_string(b) + " is out of range");
    silk::accumulate_window(acc, cropped_statics(s, b, 0, shape), layout, shape, m);
  }
  return acc.finish();
}

// ---- training set --------------------------------------------------------------------------

struct TrainingSet {
  std::vector<std::string> files;
  silk::Skeleton skeleton;
  silk::SkeletonProfile profile;
  int window = 0, offset = 0, context = 0;
  py::array statics;
  py::array_t<int> window_file, window_start;
  py::array_t<bool> window_mirrored, window_arms_turned;
};

// The files' shared mirror, measured on up to kMirrorSample of them spread over the list: Q_j
// is the rig's, and one take's asymmetry (a run's swinging arms) would decide it alone.
constexpr std::size_t kMirrorSample = 64;

silk::MirrorRig training_mirror(const std::vector<std::string>& paths) {
  std::vector<silk::Clip> sample;
  const std::size_t n = std::min(paths.size(), kMirrorSample);
  for (std::size_t k = 0; k < n; ++k) sample.push_back(silk::read_bvh_file(paths[k * paths.size() / n]));
  return silk::mirror_rig(sample, silk::map_skeleton(sample.front()));
}

// Arm turns: takes whose arms are held as the captures never hold them (CMU's subject 131
// gestures at chest height, elbows bent; the shipped network's arm rotations there err 1.1-1.6
// times as much as interpolation's, and on validation takes whose upper arms are turned by 20 and 40
// degrees they rise from 0.27 to 0.40 and 0.68 times). Each upper arm of the take turns by one
// constant rotation in its parent's axes, about an axis uniform on the sphere by an angle
// uniform in [0, max_degrees]: the arm moves as a whole about the shoulder, the elbow and the
// hand move as captured. The turn is drawn from the seed and the file's index alone, so a run
// that resumes reads the same takes.
silk::Clip arms_turned(const silk::Clip& clip, const silk::BodyMapping& mapping, double max_degrees,
                       std::uint64_t seed) {
  std::mt19937_64 draw(seed);
  std::normal_distribution<double> normal;
  std::uniform_real_distribution<double> uniform(0.0, max_degrees * std::acos(-1.0) / 180.0);
  silk::Clip turned = clip;
  for (int side = 0; side < 2; ++side) {
    silk::dvec3 axis;
    do axis = silk::dvec3(normal(draw), normal(draw), normal(draw));
    while (glm::length(axis) < 1e-6);
    const silk::dquat turn = glm::angleAxis(uniform(draw), glm::normalize(axis));
    const int arm = mapping.side(side).upper_arm;
    for (int f = 0; f < turned.frames(); ++f) turned.local.rotation(f, arm) = turn * turned.local.rotation(f, arm);
  }
  return turned;
}

bool same_skeleton(const silk::Skeleton& a, const silk::Skeleton& b) {
  return a.names() == b.names() && a.parents() == b.parents();
}

template <class T>
TrainingSet read_training_set(const std::vector<std::string>& paths, int window, int offset, int context,
                              bool mirror, double arm_turns, std::uint64_t seed, const py::object& progress) {
  require(!paths.empty(), "a training set needs at least one file");
  require(context >= 1 && window >= context + 2,
          "a training window needs its " + std::to_string(context) + " context frames, a target and one more frame");
  require(arm_turns >= 0.0 && arm_turns <= 180.0, "arm_turns is an angle in degrees from 0 to 180");
  TrainingSet set;
  set.files = paths;
  set.window = window;
  set.offset = offset;
  set.context = context;
  const silk::WindowShape shape{context, window - context - 2};
  std::vector<T> statics;
  std::vector<int> file_of, start_of;
  std::vector<char> mirrored_of, turned_of;
  {
    py::gil_scoped_release released;
    const silk::MirrorRig rig = mirror ? training_mirror(paths) : silk::MirrorRig{};
    silk::BodyMapping mapping;
    for (std::size_t i = 0; i < paths.size(); ++i) {
      silk::Clip clip = silk::read_bvh_file(paths[i]);
      silk::make_rotations_continuous(clip.local);
      if (i == 0) {
        set.skeleton = clip.skeleton;
        set.profile = silk::match_profile(clip.skeleton);
        if (arm_turns > 0.0) mapping = silk::map_skeleton(clip);
      } else {
        require(same_skeleton(set.skeleton, clip.skeleton),
                paths[i] + ": its skeleton differs from " + paths[0] + "'s; a training set needs one skeleton");
      }
      const silk::Clip mirrored = mirror ? silk::mirror_clip(clip, rig) : silk::Clip{};
      const silk::Clip turned = arm_turns > 0.0 ? arms_turned(clip, mapping, arm_turns, seed * 1000003 + i) : silk::Clip{};
      std::vector<const silk::Clip*> takes{&clip};
      if (mirror) takes.push_back(&mirrored);
      if (arm_turns > 0.0) takes.push_back(&turned);
      for (const silk::Clip* take : takes) {
        for (int start : silk::window_starts(take->frames(), window, offset)) {
          const std::vector<double> rows =
              silk::window_statics(take->local.slice(start, window), set.skeleton, set.profile, shape);
          statics.insert(statics.end(), rows.begin(), rows.end());
          file_of.push_back(static_cast<int>(i));
          start_of.push_back(start);
          mirrored_of.push_back(take == &mirrored);
          turned_of.push_back(take == &turned);
        }
      }
      if (!progress.is_none()) {
        py::gil_scoped_acquire held;
        progress(i + 1, paths.size());
      }
    }
  }
  const auto n = static_cast<py::ssize_t>(file_of.size());
  const int width = silk::FeatureLayout{set.skeleton.size()}.static_size();
  set.statics = owned_array(std::move(statics), {n, window, width});
  set.window_file = owned_array(std::move(file_of), {n});
  set.window_start = owned_array(std::move(start_of), {n});
  set.window_mirrored = py::array_t<bool>(n);
  std::copy(mirrored_of.begin(), mirrored_of.end(), set.window_mirrored.mutable_data());
  set.window_arms_turned = py::array_t<bool>(n);
  std::copy(turned_of.begin(), turned_of.end(), set.window_arms_turned.mutable_data());
  return set;
}

// ---- benchmark -----------------------------------------------------------------------------

struct Benchmark {
  silk::Protocol protocol;
  std::vector<std::string> test_files;
  silk::BenchmarkStats stats;
  silk::Dataset test;
  std::vector<silk::Poses> windows;
};

silk::Protocol protocol_named(const std::string& name) {
  require(name == "bandai" || name == "lafan1", "unknown benchmark protocol '" + name + "': expected bandai or lafan1");
  silk::Protocol p;
  p.name = name;
  return p;
}

void check_length(const Benchmark& b, int L) {
  require(L >= 1 && b.protocol.context + L + 2 <= b.protocol.test_window,
          "transition length " + std::to_string(L) + " does not fit a test window of " +
              std::to_string(b.protocol.test_window) + " frames");
}

// What a network is shown for test window s at length L: the window with its gap blanked (NaN),
// except the first missing frame in paper mode, which that mode reads by definition. The
// blanking is a second guard beside model_input's own: a leak would give NaN, not a score.
std::vector<float> benchmark_input(const Benchmark& b, int s, int L, silk::VelocityMode mode,
                                   const silk::FeatureStats& stats) {
  const silk::WindowShape shape{b.protocol.context, L};
  silk::Poses w = b.windows[static_cast<std::size_t>(s)].slice(0, shape.frames());
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (int f = shape.context + (mode == silk::VelocityMode::Paper ? 1 : 0); f < shape.target(); ++f)
    for (int j = 0; j < w.joints; ++j) {
      w.rotation(f, j) = silk::dquat(nan, nan, nan, nan);
      w.position(f, j) = silk::dvec3(nan);
    }
  return silk::model_input(w, b.test.skeleton, b.test.profile, shape, mode, stats);
}

py::array_t<float> benchmark_inputs(const Benchmark& b, int L, const std::string& mode,
                                    const silk::FeatureStats& stats) {
  check_length(b, L);
  const silk::VelocityMode m = silk::parse_velocity_mode(mode);
  const silk::WindowShape shape{b.protocol.context, L};
  const int S = static_cast<int>(b.windows.size());
  const silk::FeatureLayout layout{b.test.skeleton.size()};
  const std::size_t per_window = static_cast<std::size_t>(shape.tokens()) * layout.input_size();
  std::vector<float> out(per_window * S);
  {
    py::gil_scoped_release released;
    for (int s = 0; s < S; ++s) {
      const std::vector<float> x = benchmark_input(b, s, L, m, stats);
      std::copy(x.begin(), x.end(), out.begin() + static_cast<std::ptrdiff_t>(per_window * s));
    }
  }
  return owned_array(std::move(out), {S, shape.tokens(), layout.input_size()});
}

// The ground truth's normalised output for every test window: what a perfect network gives.
py::array_t<float> benchmark_targets(const Benchmark& b, int L, const silk::FeatureStats& stats,
                                     const std::string& output) {
  check_length(b, L);
  const silk::OutputMode mode = silk::parse_output_mode(output);
  const silk::WindowShape shape{b.protocol.context, L};
  const int S = static_cast<int>(b.windows.size());
  const silk::FeatureLayout layout{b.test.skeleton.size()};
  const std::size_t per_window = static_cast<std::size_t>(shape.tokens()) * layout.output_size();
  std::vector<float> out(per_window * S);
  {
    py::gil_scoped_release released;
    for (int s = 0; s < S; ++s) {
      const std::vector<double> statics = silk::window_statics(b.windows[static_cast<std::size_t>(s)],
                                                               b.test.skeleton, b.test.profile, shape);
      const std::vector<float> y = silk::normalised_output(statics, layout, shape, stats, mode);
      std::copy(y.begin(), y.end(), out.begin() + static_cast<std::ptrdiff_t>(per_window * s));
    }
  }
  return owned_array(std::move(out), {S, shape.tokens(), layout.output_size()});
}

// A model's outputs for every test window at some lengths, checked against the benchmark.
struct ModelOutputs {
  silk::FeatureStats stats;
  std::map<int, Floats> by_length;
  silk::OutputMode mode = silk::OutputMode::Absolute;
};

void check_outputs(const Benchmark& b, const ModelOutputs& m) {
  const silk::FeatureLayout layout{b.test.skeleton.size()};
  for (const auto& [L, a] : m.by_length) {
    check_length(b, L);
    const py::ssize_t tokens = b.protocol.context + L + 1;
    require(a.ndim() == 3 && a.shape(0) == static_cast<py::ssize_t>(b.windows.size()) && a.shape(1) == tokens &&
                a.shape(2) == layout.output_size(),
            "outputs for L = " + std::to_string(L) + " must have the shape (" + std::to_string(b.windows.size()) +
                ", " + std::to_string(tokens) + ", " + std::to_string(layout.output_size()) + ")");
  }
}

// The benchmark method of a model whose outputs were computed beforehand (by PyTorch, say).
// evaluate() calls a method once per test window, in window order, for each length; the call
// count at a length names the window, and the window's context frames are compared with it,
// so a mix-up fails loudly. The poses come from apply_model_output, as for a live model.
silk::Method precomputed_method(const Benchmark& b, const ModelOutputs& m, const std::string& name) {
  auto calls = std::make_shared<std::map<int, int>>();
  return [&b, &m, name, calls](silk::Poses& w, int context, int target) {
    const int L = target - context;
    const auto found = m.by_length.find(L);
    require(found != m.by_length.end(), "model '" + name + "' has no outputs for L = " + std::to_string(L));
    const int s = (*calls)[L]++;
    require(s < static_cast<int>(b.windows.size()), "model '" + name + "' was asked for more windows than it has");
    const silk::Poses& truth = b.windows[static_cast<std::size_t>(s)];
    for (int f = 0; f < context; ++f)
      for (int j = 0; j < w.joints; ++j)
        require(w.rotation(f, j) == truth.rotation(f, j) && w.position(f, j) == truth.position(f, j),
                "model '" + name + "': the benchmark's windows came in an unexpected order");
    const silk::WindowShape shape{context, L};
    const float* rows = found->second.data() + static_cast<std::size_t>(s) * shape.tokens() *
                                                   silk::FeatureLayout{w.joints}.output_size();
    silk::apply_model_output(w, b.test.skeleton, b.test.profile, shape, rows, m.stats, m.mode);
  };
}

silk::BenchmarkResult run_benchmark(const Benchmark& b, const std::map<std::string, ModelOutputs>& models,
                                    bool baselines, std::vector<int> lengths) {
  std::vector<std::pair<std::string, silk::Method>> methods;
  if (baselines) methods = silk::baseline_methods(b.test.profile);
  for (const auto& [name, m] : models) {
    check_outputs(b, m);
    methods.emplace_back(name, precomputed_method(b, m, name));
  }
  silk::Protocol protocol = b.protocol;
  if (!lengths.empty()) protocol.lengths = std::move(lengths);
  for (const auto& [name, m] : models)  // before the baselines spend their time
    for (int L : protocol.lengths)
      require(m.by_length.count(L) == 1, "model '" + name + "' has no outputs for L = " + std::to_string(L));
  py::gil_scoped_release released;
  return silk::evaluate(b.test, b.windows, b.stats, protocol, methods);
}

std::map<std::string, ModelOutputs> models_from(const py::dict& models) {
  std::map<std::string, ModelOutputs> out;
  for (const auto& [key, value] : models) {
    const auto t = value.cast<py::tuple>();
    require(t.size() == 2 || t.size() == 3, "each model is (FeatureStats, {L: outputs}[, output mode])");
    ModelOutputs m{t[0].cast<silk::FeatureStats>(), t[1].cast<std::map<int, Floats>>()};
    if (t.size() == 3) m.mode = silk::parse_output_mode(t[2].cast<std::string>());
    out.emplace(key.cast<std::string>(), std::move(m));
  }
  return out;
}

py::object json_to_python(const std::string& text) {
  return py::module_::import("json").attr("loads")(text);
}

}  // namespace

PYBIND11_MODULE(silk_core, m) {
  m.doc() = "The SILK core (C++) for the PyTorch trainer: BVH reading, SILK features, network tokens "
            "and the in-betweening benchmarks. See the summary at the top of python/silk_core.cpp.";

  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const silk::Error& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    }
  });

  // ---- clips and profiles
  py::class_<silk::SkeletonProfile>(m, "Profile", "A skeleton profile: the hip joint and its local forward axis.")
      .def_readonly("name", &silk::SkeletonProfile::name, "'bandai-namco', 'lafan1', ... or 'heuristic'")
      .def_readonly("known", &silk::SkeletonProfile::known, "True for a built-in profile (a model can fit it)")
      .def_readonly("hip", &silk::SkeletonProfile::hip, "joint index of the hip")
      .def_property_readonly("forward", [](const silk::SkeletonProfile& p) { return vec3_array({p.forward}).attr("reshape")(3); },
                             "the hip's local axis that points where the character faces, (3,)")
      .def_readonly("message", &silk::SkeletonProfile::message, "for a heuristic profile: why no model fits")
      .def("__repr__", [](const silk::SkeletonProfile& p) {
        return "Profile(name='" + p.name + "', hip=" + std::to_string(p.hip) + ", known=" + (p.known ? "True" : "False") + ")";
      });

  py::class_<PyClip>(m, "Clip", "A BVH clip: skeleton and local poses (as read, signs untouched).")
      .def_property_readonly("names", [](const PyClip& c) { return c.clip.skeleton.names(); })
      .def_property_readonly("parents", [](const PyClip& c) { return c.clip.skeleton.parents(); }, "-1 for the root")
      .def_property_readonly("offsets", [](const PyClip& c) { return vec3_array(header_offsets(c.clip.skeleton)); },
                             "the header's OFFSETs, (J, 3)")
      .def_property_readonly("frame_time", [](const PyClip& c) { return c.clip.frame_time; }, "seconds")
      .def_property_readonly("frames", [](const PyClip& c) { return c.clip.frames(); })
      .def_property_readonly("rotations", [](const PyClip& c) { return rotations_array(c.clip.local); },
                             "local rotations, (F, J, 4) quaternions w x y z")
      .def_property_readonly("positions", [](const PyClip& c) { return positions_array(c.clip.local); },
                             "local positions, (F, J, 3): position channels, else the OFFSET")
      .def_property_readonly("profile", [](const PyClip& c) { return silk::match_profile(c.clip.skeleton); },
                             "the skeleton's profile (built-in by joint names, else heuristic)");

  m.def("read_bvh", [](const std::string& path) { return PyClip{silk::read_bvh_file(path)}; }, "path"_a,
        "Reads a BVH file. Raises ValueError naming the line for a malformed file.");
  m.def("builtin_profile_names", &silk::builtin_profile_names);
  m.def("window_starts", &silk::window_starts, "frames"_a, "window"_a, "offset"_a,
        "Start frames of a clip's windows: 0, offset, ... while start + window < frames (RMIB's rule).");
  m.def("bandai_split", [](const std::string& name) { return silk::to_string(silk::bandai_split(name)); }, "file_name"_a,
        "The Bandai Namco benchmark split of a file: 'train', 'test-takes' or 'test-styles'.");
  m.def("lafan1_subject", &silk::lafan1_subject, "file_name"_a, "LaFAN1's subject of a file name ('subject5').");
  m.def("static_size", [](int J) { return silk::FeatureLayout{J}.static_size(); }, "joints"_a, "9J + 4");
  m.def("output_size", [](int J) { return silk::FeatureLayout{J}.output_size(); }, "joints"_a, "9J + 4");
  m.def("input_size", [](int J) { return silk::FeatureLayout{J}.input_size(); }, "joints"_a, "18J + 8");

  // ---- feature statistics
  py::class_<silk::FeatureStats>(m, "FeatureStats",
                                 "z-score statistics of the input (18J+8) and output (9J+4) features; "
                                 "std is epsilon-guarded (min_std).")
      .def(py::init(&make_stats), "input_mean"_a, "input_std"_a, "output_mean"_a, "output_std"_a)
      .def_property_readonly("input_mean", [](const silk::FeatureStats& s) { return vector_array(s.input_mean); })
      .def_property_readonly("input_std", [](const silk::FeatureStats& s) { return vector_array(s.input_std); })
      .def_property_readonly("output_mean", [](const silk::FeatureStats& s) { return vector_array(s.output_mean); })
      .def_property_readonly("output_std", [](const silk::FeatureStats& s) { return vector_array(s.output_std); })
      .def_readonly_static("min_std", &silk::FeatureStats::kMinStd)
      .def("to_dict", &stats_dict, "{'input_mean', 'input_std', 'output_mean', 'output_std'}: float64 arrays")
      .def_static("from_dict", &stats_from_dict, "d"_a, "The inverse of to_dict.")
      .def(py::pickle(&stats_dict, &stats_from_dict));

  m.def("feature_stats", &feature_stats, "statics"_a, "mode"_a, "context"_a = silk::kPaperContext, "indices"_a = py::none(),
        "FeatureStats over whole windows (N, W, 9J+4) (or the windows at `indices`): every token's input "
        "features in velocity mode `mode` ('paper' | 'causal') and static rows, all frames known.");
  m.def("model_inputs", &model_inputs, "statics"_a, "missing"_a, "mode"_a, "stats"_a, "start"_a = 0, "context"_a = silk::kPaperContext,
        "The network's input for a batch: statics (B, F, 9J+4), of each window frames [start, start + "
        "context + missing + 2) re-referenced to its frame start + context - 1. Returns float32 "
        "(B, context + missing + 1, 18J+8), normalised, missing tokens 0. start: an int or B ints.");
  m.def("model_targets", &model_targets, "statics"_a, "missing"_a, "stats"_a, "start"_a = 0, "context"_a = silk::kPaperContext,
        "output"_a = "absolute",
        "The training target for the same crops as model_inputs: float32 (B, context + missing + 1, 9J+4), "
        "normalised static features of every token; the missing ones as the output mode says ('absolute' | "
        "'interpolation-residual', features.hpp).");

  // ---- training set
  py::class_<TrainingSet>(m, "TrainingSet",
                          "Every training window of some clips as static features, computed in C++.")
      .def(py::init([](const std::vector<std::string>& paths, int window, int offset, int context,
                       const py::object& dtype, bool mirror, double arm_turns, std::uint64_t seed,
                       const py::object& progress) {
             const py::dtype dt = py::dtype::from_args(dtype);
             if (dt.equal(py::dtype::of<float>()))
               return read_training_set<float>(paths, window, offset, context, mirror, arm_turns, seed, progress);
             require(dt.equal(py::dtype::of<double>()), "dtype must be float32 or float64");
             return read_training_set<double>(paths, window, offset, context, mirror, arm_turns, seed, progress);
           }),
           "paths"_a, "window"_a = 42, "offset"_a = 5, "context"_a = silk::kPaperContext, "dtype"_a = "float32",
           "mirror"_a = false, "arm_turns"_a = 0.0, "seed"_a = 0, "progress"_a = py::none(),
           "Reads the files in the given order (rotations made continuous; one skeleton for all) and "
           "takes windows of `window` frames at starts 0, offset, ... (start + window < frames). "
           "mirror: also every file's left/right mirror (mirror.hpp; the rig measured on up to 64 of the "
           "files), its windows after the file's own. arm_turns: also every file with each upper arm turned "
           "by a constant rotation of up to this many degrees about a random axis (drawn from seed and the "
           "file's index), its windows last. progress: None or a callable(done, total) called after "
           "each file.")
      .def_readonly("statics", &TrainingSet::statics,
                    "(N, window, 9J+4): static features of each window relative to its frame context-1")
      .def_readonly("files", &TrainingSet::files)
      .def_readonly("window_file", &TrainingSet::window_file, "(N,) index into files of each window")
      .def_readonly("window_start", &TrainingSet::window_start, "(N,) first frame of each window in its file")
      .def_readonly("window_mirrored", &TrainingSet::window_mirrored, "(N,) whether the window is of the file's mirror")
      .def_readonly("window_arms_turned", &TrainingSet::window_arms_turned,
                    "(N,) whether the window is of the file with its arms turned")
      .def_readonly("window", &TrainingSet::window)
      .def_readonly("offset", &TrainingSet::offset)
      .def_readonly("context", &TrainingSet::context)
      .def_readonly("profile", &TrainingSet::profile)
      .def_property_readonly("joints", [](const TrainingSet& t) { return t.skeleton.size(); })
      .def_property_readonly("names", [](const TrainingSet& t) { return t.skeleton.names(); })
      .def_property_readonly("parents", [](const TrainingSet& t) { return t.skeleton.parents(); })
      .def_property_readonly("offsets", [](const TrainingSet& t) { return vec3_array(header_offsets(t.skeleton)); },
                             "the first file's header OFFSETs, (J, 3)")
      .def("__len__", [](const TrainingSet& t) { return t.statics.shape(0); })
      .def("feature_stats",
           [](const TrainingSet& t, const std::string& mode, const py::object& indices) {
             return feature_stats(t.statics, mode, t.context, indices);
           },
           "mode"_a, "indices"_a = py::none(), "feature_stats(self.statics, mode, self.context, indices)");

  // ---- benchmark
  py::class_<silk::BenchmarkResult>(m, "Result", "Scores of methods at every length, as the CLI prints them.")
      .def("table", &silk::format_table, "The CLI's table (ratios to interp in brackets).")
      .def("json", [](const silk::BenchmarkResult& r) { return silk::to_json(r); }, "The CLI's --json text.")
      .def("to_dict", [](const silk::BenchmarkResult& r) { return json_to_python(silk::to_json(r)); },
           "{'protocol', 'windows', 'methods': {name: {'L2P': {'5': x, ...}, 'L2Q': ..., 'NPSS': ...}}}");

  py::class_<Benchmark>(m, "Benchmark",
                        "The in-betweening benchmark of `silk benchmark`: statistics from train_paths, test "
                        "windows from test_paths, scored by the same C++ code as the CLI.")
      .def(py::init([](const std::vector<std::string>& train_paths, const std::vector<std::string>& test_paths,
                       const std::string& protocol) {
             Benchmark b;
             b.protocol = protocol_named(protocol);
             b.test_files = test_paths;
             py::gil_scoped_release released;
             b.stats = silk::compute_stats(train_paths, b.protocol);
             b.test = silk::load_dataset(test_paths);
             b.windows = silk::test_windows(b.test, b.protocol, b.stats);
             require(!b.windows.empty(), "no test windows: every test clip is shorter than " +
                                             std::to_string(b.protocol.test_window + 1) + " frames");
             return b;
           }),
           "train_paths"_a, "test_paths"_a, "protocol"_a = "bandai")
      .def_property_readonly("windows", [](const Benchmark& b) { return b.windows.size(); }, "number of test windows S")
      .def_property_readonly("lengths", [](const Benchmark& b) { return b.protocol.lengths; })
      .def_property_readonly("context", [](const Benchmark& b) { return b.protocol.context; })
      .def_property_readonly("joints", [](const Benchmark& b) { return b.test.skeleton.size(); })
      .def_property_readonly("files", [](const Benchmark& b) { return b.test.names; }, "test file names, sorted")
      .def("model_inputs", &benchmark_inputs, "L"_a, "mode"_a, "stats"_a,
           "The network's input for every test window at transition length L: float32 (S, C+L+1, 18J+8). "
           "The gap is blanked before model_input sees it (in paper mode, but for its first frame).")
      .def("model_targets", &benchmark_targets, "L"_a, "stats"_a, "output"_a = "absolute",
           "The ground truth's normalised output for every test window at length L in output mode `output`: "
           "float32 (S, C+L+1, 9J+4) (a validation loss; score() of it is ~0).")
      .def("score",
           [](const Benchmark& b, int L, const Floats& outputs, const silk::FeatureStats& stats,
              const std::string& output) {
             std::map<std::string, ModelOutputs> models;
             models.emplace("model", ModelOutputs{stats, {{L, outputs}}, silk::parse_output_mode(output)});
             const silk::Scores s = run_benchmark(b, models, false, {L}).methods.at(0).by_length.at(L);
             return py::dict("L2P"_a = s.l2p, "L2Q"_a = s.l2q, "NPSS"_a = s.npss, "RS"_a = s.rotation_step,
                            "POP"_a = s.pop_rate);
           },
           "L"_a, "outputs"_a, "stats"_a, "output"_a = "absolute",
           "Scores the network's normalised outputs (S, C+L+1, 9J+4), meant as output mode `output` says, for "
           "every test window at length L: {'L2P', 'L2Q', 'NPSS', 'RS', 'POP'}, through apply_model_output and the CLI's "
           "evaluate().")
      .def("evaluate",
           [](const Benchmark& b, const py::dict& models, bool baselines) {
             return run_benchmark(b, models_from(models), baselines, {});
           },
           "models"_a, "baselines"_a = true,
           "Every length of the protocol for {name: (FeatureStats, {L: outputs}[, output mode])}, after the baselines "
           "zerov and interp when `baselines`: a Result (the CLI's table and JSON).")
      .def("baselines", [](const Benchmark& b) { return run_benchmark(b, {}, true, {}); },
           "zerov and interp at every length: a Result equal to `silk benchmark ... --json`.");
}
