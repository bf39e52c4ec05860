// The Bandai Namco protocol on clips of any rig and frame rate (benchmark.hpp): windows of 65
// frames at a stride of 40, 10 context frames and L = 5, 15, 30, 45, all in 30 fps frames and
// converted to each clip's own (round(n · fps / 30)); scored on the clips' own frames and their
// mapped joints, L2P with statistics from the clips themselves (windows of 50 at 20). Clips of
// one skeleton and rate are scored together and the groups merged, each weighed by its
// windows; FS, KA and RS in model units (cm) per 30 fps frame. The SILK rows go through the
// retargeting measured on each group's first clip.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>

#include "silk/benchmark.hpp"
#include "silk/bvh.hpp"
#include "silk/error.hpp"
#include "silk/ik.hpp"
#include "silk/inbetween.hpp"
#include "silk/kinematics.hpp"

namespace silk {
namespace {

// A count of 30 fps frames in frames of a clip with `rate` clip frames per model frame.
int clip_frames(int model_frames, double rate) { return static_cast<int>(std::lround(model_frames * rate)); }

struct Group {
  std::vector<std::string> paths;
  std::vector<Clip> clips;
  BodyMapping mapping;
};

}  // namespace

BenchmarkResult benchmark_clips(const std::vector<std::string>& paths, std::shared_ptr<const SilkModel> model, int threads,
                                const Progress& progress) {
  if (paths.empty()) throw Error("benchmark clips needs at least one clip");
  // Clips of one skeleton and frame rate are windowed and scored together.
  std::vector<Group> groups;
  for (std::size_t i = 0; i < paths.size(); ++i) {
    Clip clip = read_bvh_file(paths[i]);
    make_rotations_continuous(clip.local);
    Group* group = nullptr;
    for (Group& g : groups)
      if (g.clips.front().skeleton.names() == clip.skeleton.names() &&
          g.clips.front().skeleton.parents() == clip.skeleton.parents() &&
          std::abs(g.clips.front().frame_time - clip.frame_time) < 1e-9)
        group = &g;
    if (!group) {
      groups.emplace_back();
      group = &groups.back();
      try {
        group->mapping = map_skeleton(clip);
      } catch (const Error& e) {
        throw Error(paths[i] + ": " + e.what());
      }
      if (std::abs(group->mapping.up.y - 1.0) > 1e-9)
        throw Error(paths[i] + ": the benchmark turns windows about +Y, and this clip's up axis is another");
    }
    group->paths.push_back(paths[i]);
    group->clips.push_back(std::move(clip));
    if (progress) progress("reading clips", static_cast<int>(i + 1), static_cast<int>(paths.size()));
  }

  const Protocol bandai;  // the Bandai Namco protocol, in 30 fps frames
  BenchmarkResult merged;
  merged.protocol = "clips";
  merged.default_method = model ? default_silk_method() : "interp";
  std::map<std::string, std::map<int, Scores>> sums;  // method -> L -> window-weighted sums
  std::vector<std::string> order;
  std::map<int, double> truth_fs, truth_ka, truth_rs;
  for (const Group& g : groups) {
    const Clip& first = g.clips.front();
    const double rate = 1.0 / (30.0 * first.frame_time);  // clip frames per model frame
    Protocol protocol;
    protocol.name = "clips";
    protocol.context = clip_frames(bandai.context, rate);
    protocol.lengths.clear();
    std::map<int, int> label;  // the clip's L -> the protocol's L
    for (int L : bandai.lengths) {
      const int own = clip_frames(L + 1, rate) - 1;
      protocol.lengths.push_back(own);
      label[own] = L;
    }
    // Rounded to the clip's frames, a gap may take a model frame more than its L (at 20 fps,
    // L = 45 is 30 frames, keys 1.55 s apart against 1.53): the network is sized for the
    // longest the clip's gaps take.
    int model_gap = bandai.lengths.back();
    for (int own : protocol.lengths) model_gap = std::max(model_gap, model_gap_length(Gap{0, own + 1}, first.frame_time));
    protocol.stats_window = clip_frames(bandai.stats_window, rate);
    protocol.stats_offset = clip_frames(bandai.stats_offset, rate);
    protocol.test_window = clip_frames(bandai.test_window, rate);
    protocol.test_offset = clip_frames(bandai.test_offset, rate);

    // RMIB's windows start at i with i + W < frames: a group without a clip that long would
    // have no window to score.
    int longest = 0;
    for (const Clip& c : g.clips) longest = std::max(longest, c.frames());
    if (longest <= protocol.test_window) {
      std::string names;
      for (const std::string& p : g.paths) names += (names.empty() ? "" : ", ") + p;
      throw Error(names + ": " + (g.clips.size() == 1 ? "" : "at most ") + std::to_string(longest) +
                  " frames, too short for the benchmark, whose windows need clips of at least " +
                  std::to_string(bandai.test_window + 1) + " frames at 30 fps" +
                  (protocol.test_window == bandai.test_window
                       ? std::string()
                       : " (" + std::to_string(protocol.test_window + 1) + " at this clip's rate)"));
    }

    Dataset data;
    data.skeleton = first.skeleton;
    data.profile.name = "mapped";
    data.profile.hip = g.mapping.hips;
    data.profile.forward = g.mapping.forward;
    for (const std::string& p : g.paths) data.names.push_back(std::filesystem::path(p).filename().string());
    data.clips = g.clips;
    for (const BodyMapping::Part& part : g.mapping.parts)
      if (std::find(data.scored.begin(), data.scored.end(), part.joint) == data.scored.end()) data.scored.push_back(part.joint);
    std::sort(data.scored.begin(), data.scored.end());

    // Units: model units (cm) per clip unit, from the legs, with or without a model.
    std::shared_ptr<const Retarget> retarget;
    double scale = 1.0;
    if (model) {
      retarget = retarget_for(*model, first, &g.mapping);
      scale = retarget->scale();
    }
    for (FootJoint foot : skating_joints(ik_rig(first.skeleton, g.mapping, sampled_global(first, 1 << 20)))) {
      foot.margin = kSkatingHeight / scale;  // the margin is 2.5 cm whatever the clip's units
      data.feet.push_back(foot);
    }

    const BenchmarkStats stats = compute_stats(data, protocol);
    const std::vector<Poses> windows = test_windows(data, protocol, stats);
    if (windows.empty()) continue;
    std::vector<std::pair<std::string, Method>> methods = baseline_methods(data.profile);
    if (model)
      for (auto& m : silk_methods(model, data.skeleton, model_gap, threads, retarget,
                                  first.frame_time))
        methods.push_back(std::move(m));
    const BenchmarkResult r = evaluate(data, windows, stats, protocol, methods, progress);

    // Merged per 30 fps frame and in model units: FS is a speed, KA an acceleration, RS an
    // angle per frame.
    const double w = r.windows;
    merged.windows += r.windows;
    for (const MethodScores& m : r.methods) {
      if (!sums.count(m.method)) order.push_back(m.method);
      for (const auto& [own, s] : m.by_length) {
        Scores& t = sums[m.method][label.at(own)];
        t.l2p += w * s.l2p, t.l2q += w * s.l2q, t.npss += w * s.npss;
        t.foot_skating += w * s.foot_skating * scale * rate;
        t.key_acceleration += w * s.key_acceleration * scale * rate * rate;
        t.rotation_step += w * s.rotation_step * rate;
        t.pop_rate += w * s.pop_rate;
        t.bone_length_error = std::max(t.bone_length_error, s.bone_length_error * scale);
      }
    }
    for (const auto& [own, v] : r.truth_foot_skating) truth_fs[label.at(own)] += w * v * scale * rate;
    for (const auto& [own, v] : r.truth_key_acceleration) truth_ka[label.at(own)] += w * v * scale * rate * rate;
    for (const auto& [own, v] : r.truth_rotation_step) truth_rs[label.at(own)] += w * v * rate;
  }
  if (merged.windows == 0)
    throw Error("no test windows: every clip is shorter than 66 frames at 30 fps (2.2 s)");
  const double n = merged.windows;
  for (const std::string& name : order) {
    MethodScores m{name, {}};
    for (auto [L, s] : sums[name]) {
      s.l2p /= n, s.l2q /= n, s.npss /= n, s.foot_skating /= n, s.key_acceleration /= n, s.rotation_step /= n, s.pop_rate /= n;
      m.by_length[L] = s;
    }
    merged.methods.push_back(std::move(m));
  }
  for (auto& [L, v] : truth_fs) merged.truth_foot_skating[L] = v / n;
  for (auto& [L, v] : truth_ka) merged.truth_key_acceleration[L] = v / n;
  for (auto& [L, v] : truth_rs) merged.truth_rotation_step[L] = v / n;
  return merged;
}

}  // namespace silk
