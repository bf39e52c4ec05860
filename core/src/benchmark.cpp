// The benchmarks (benchmark.hpp, docs/benchmarks.md).
//
// Protocol: every clip gets the sign chain once, then windows i = 0, off, 2·off, ... while
// i + W < frames. Each window is mean-centred (hips xz averaged over all its frames) and
// turned so that the hips face +X at the last context frame. Statistics (L2P's σ and the
// bone offsets) come from the training clips at W = 50, off = 20; test windows are W = 65,
// off = 40. For each L, a method fills frames [10, 10 + L) of the first 10 + L + 2 frames of
// every test window, and L2P, L2Q and NPSS score those frames.
#include "silk/benchmark.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <numeric>
#include <sstream>

#include <nlohmann/json.hpp>

#include "silk/baselines.hpp"
#include "silk/bvh.hpp"
#include "silk/error.hpp"
#include "silk/ik.hpp"
#include "silk/kinematics.hpp"
#include "silk/metrics.hpp"

namespace silk {
namespace {

std::string file_name(const std::string& path) { return std::filesystem::path(path).filename().string(); }

std::string stem(const std::string& path) { return std::filesystem::path(path).stem().string(); }

// Files are taken in sorted name order: the statistics' offsets come from the first window.
void sort_by_name(std::vector<std::string>& paths) {
  std::sort(paths.begin(), paths.end(), [](const std::string& a, const std::string& b) {
    const std::string na = file_name(a), nb = file_name(b);
    return na != nb ? na < nb : a < b;
  });
}

bool same_skeleton(const Skeleton& a, const Skeleton& b) {
  return a.names() == b.names() && a.parents() == b.parents();
}

Clip read_continuous(const std::string& path) {
  Clip clip = read_bvh_file(path);
  make_rotations_continuous(clip.local);
  return clip;
}

void check_skeleton(const Skeleton& expected, const Clip& clip, const std::string& path,
                    const std::string& first) {
  if (!same_skeleton(expected, clip.skeleton))
    throw Error(path + ": its skeleton differs from " + first +
                "'s; a benchmark needs one skeleton for all its clips");
}

// The joints whose local position changes from frame to frame in a benchmark window: the
// root (it carries the window's normalisation) and every joint down to the hip.
std::vector<bool> joints_on_hip_path(const Skeleton& skeleton, int hip) {
  std::vector<bool> on(skeleton.size(), false);
  for (int j = hip; j >= 0; j = skeleton.joints[j].parent) on[j] = true;
  return on;
}

// One window's frames [first, first + count) appended to `out` at frame `at`.
void copy_frames(const Poses& from, int first, int count, Poses& out, int at) {
  for (int f = 0; f < count; ++f)
    for (int j = 0; j < from.joints; ++j) {
      out.rotation(at + f, j) = from.rotation(first + f, j);
      out.position(at + f, j) = from.position(first + f, j);
    }
}

bool frames_equal(const Poses& a, const Poses& b, int f) {
  for (int j = 0; j < a.joints; ++j)
    if (a.rotation(f, j) != b.rotation(f, j) || a.position(f, j) != b.position(f, j)) return false;
  return true;
}

// What a method predicts: every joint's rotation and the hip's position in the gap. Blanking
// them with NaN makes sure the truth cannot leak into a method and that a method fills it all.
void blank_gap(Poses& w, int hip, int first, int end) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (int f = first; f < end; ++f) {
    for (int j = 0; j < w.joints; ++j) w.rotation(f, j) = dquat(nan, nan, nan, nan);
    w.position(f, hip) = dvec3(nan);
  }
}

bool gap_filled(const Poses& w, int hip, int first, int end) {
  for (int f = first; f < end; ++f) {
    for (int j = 0; j < w.joints; ++j) {
      const dquat& q = w.rotation(f, j);
      if (!std::isfinite(q.w + q.x + q.y + q.z)) return false;
    }
    const dvec3& p = w.position(f, hip);
    if (!std::isfinite(p.x + p.y + p.z)) return false;
  }
  return true;
}

}  // namespace

std::vector<int> window_starts(int frames, int window, int offset) {
  if (window <= 0 || offset <= 0) throw Error("window length and offset must be positive");
  std::vector<int> starts;
  for (int i = 0; i + window < frames; i += offset) starts.push_back(i);  // strict, as RMIB
  return starts;
}

std::string lafan1_subject(const std::string& path) {
  // The subject is the last underscore-separated word "subjectN" of the name: the original
  // files end with it (walk1_subject5), trimmed excerpts add a suffix (walk1_subject1__frames0-1799).
  const std::string s = stem(path);
  std::string subject;
  for (std::size_t begin = 0; begin <= s.size();) {
    const std::size_t end = std::min(s.find('_', begin), s.size());
    const std::string word = s.substr(begin, end - begin);
    if (word.size() > 7 && word.compare(0, 7, "subject") == 0 &&
        std::all_of(word.begin() + 7, word.end(), [](unsigned char c) { return std::isdigit(c); }))
      subject = word;
    begin = end + 1;
  }
  if (subject.empty())
    throw Error(file_name(path) + ": a LaFAN1 file name holds _subjectN (like walk1_subject5.bvh)");
  return subject;
}

BandaiSplit bandai_split(const std::string& path) {
  // dataset-N_{content}_{style}_{ID}: content may hold hyphens, never underscores.
  const std::string s = stem(path);
  std::vector<std::string> parts;
  std::stringstream ss(s);
  for (std::string part; std::getline(ss, part, '_');) parts.push_back(part);
  const bool id_ok = parts.size() == 4 && !parts[3].empty() &&
                     std::all_of(parts[3].begin(), parts[3].end(), [](char c) { return c >= '0' && c <= '9'; });
  if (!id_ok || (parts[0] != "dataset-1" && parts[0] != "dataset-2"))
    throw Error(file_name(path) +
                ": a Bandai Namco file name has the form dataset-N_{content}_{style}_{ID}.bvh "
                "(pass other clips with --test-files)");
  if (parts[0] == "dataset-1") {
    const std::string& style = parts[2];
    return style == "angry" || style == "childish" ? BandaiSplit::TestStyles : BandaiSplit::Train;
  }
  return std::stoi(parts[3]) % 10 == 1 ? BandaiSplit::TestTakes : BandaiSplit::Train;
}

std::string to_string(BandaiSplit split) {
  switch (split) {
    case BandaiSplit::Train: return "train";
    case BandaiSplit::TestTakes: return "test-takes";
    case BandaiSplit::TestStyles: return "test-styles";
  }
  return "?";
}

BandaiSplit parse_bandai_split(const std::string& text) {
  for (BandaiSplit s : {BandaiSplit::Train, BandaiSplit::TestTakes, BandaiSplit::TestStyles})
    if (text == to_string(s)) return s;
  throw Error("unknown split '" + text + "': expected test-takes, test-styles or train");
}

void normalise_window(Poses& local, const Skeleton& skeleton, const SkeletonProfile& profile,
                      int facing_frame) {
  const Poses global = forward_kinematics(skeleton, local);
  const int hip = profile.hip;
  double mx = 0, mz = 0;
  for (int f = 0; f < local.frames; ++f) {
    mx += global.position(f, hip).x;
    mz += global.position(f, hip).z;
  }
  mx /= local.frames;
  mz /= local.frames;

  // RMIB builds the shortest arc from +X to the ground-projected forward axis; for two
  // horizontal vectors that is the yaw below (and it stays defined when forward is -X).
  const dvec3 f = global.rotation(facing_frame, hip) * profile.forward;
  const dquat turn_back = glm::inverse(yaw_quat(std::atan2(-f.z, f.x)));

  // The root's local transform is its global one, so moving it moves the whole window.
  for (int t = 0; t < local.frames; ++t) {
    local.rotation(t, 0) = turn_back * local.rotation(t, 0);
    local.position(t, 0) = turn_back * (local.position(t, 0) - dvec3(mx, 0.0, mz));
  }
}

Dataset load_dataset(std::vector<std::string> paths, const Progress& progress) {
  sort_by_name(paths);
  Dataset data;
  for (std::size_t i = 0; i < paths.size(); ++i) {
    Clip clip = read_continuous(paths[i]);
    if (i == 0) {
      data.skeleton = clip.skeleton;
      data.profile = match_profile(clip.skeleton);
      // Foot skating's joints and their standing heights, from the mapping and the first clip.
      try {
        data.feet = skating_joints(ik_rig(data.skeleton, map_skeleton(clip), sampled_global(clip, 1 << 20)));
      } catch (const Error&) {
        data.feet.clear();  // no feet found: FS is 0
      }
    } else {
      check_skeleton(data.skeleton, clip, paths[i], paths[0]);
    }
    data.names.push_back(file_name(paths[i]));
    data.clips.push_back(std::move(clip));
    if (progress) progress("reading test clips", static_cast<int>(i + 1), static_cast<int>(paths.size()));
  }
  return data;
}

namespace {

// Sums of every joint's global position and its square over the statistics windows.
struct StatsSums {
  BenchmarkStats stats;
  std::vector<dvec3> sum, sum_sq;
  long long samples = 0;

  void add(const Clip& clip, const SkeletonProfile& profile, const Protocol& protocol) {
    if (sum.empty()) {
      stats.skeleton = clip.skeleton;
      sum.assign(clip.skeleton.size(), dvec3(0.0));
      sum_sq.assign(clip.skeleton.size(), dvec3(0.0));
    }
    for (int start : window_starts(clip.frames(), protocol.stats_window, protocol.stats_offset)) {
      Poses window = clip.local.slice(start, protocol.stats_window);
      normalise_window(window, clip.skeleton, profile, protocol.context - 1);
      if (stats.windows == 0)
        for (int j = 0; j < clip.skeleton.size(); ++j) stats.offsets.push_back(window.position(0, j));
      const Poses global = forward_kinematics(clip.skeleton, window);
      for (int f = 0; f < global.frames; ++f)
        for (int j = 0; j < global.joints; ++j) {
          const dvec3& p = global.position(f, j);
          sum[j] += p;
          sum_sq[j] += p * p;
        }
      samples += global.frames;
      ++stats.windows;
    }
  }

  BenchmarkStats finish(const Protocol& protocol) {
    if (stats.windows == 0)
      throw Error("the training clips are too short for a single statistics window of " +
                  std::to_string(protocol.stats_window + 1) + " frames");
    for (std::size_t j = 0; j < sum.size(); ++j) {
      const dvec3 mean = sum[j] / double(samples);
      dvec3 sd = glm::sqrt(glm::max(sum_sq[j] / double(samples) - mean * mean, dvec3(0.0)));  // ddof = 0
      // A coordinate that never moves (Bandai Namco's joint_Root height) scores 0 either way.
      for (int k = 0; k < 3; ++k)
        if (sd[k] < 1e-9) sd[k] = 1.0;
      stats.mean.push_back(mean);
      stats.std.push_back(sd);
    }
    return stats;
  }
};

}  // namespace

BenchmarkStats compute_stats(std::vector<std::string> paths, const Protocol& protocol,
                             const Progress& progress) {
  if (paths.empty()) throw Error("no training clips to compute the benchmark statistics from");
  sort_by_name(paths);
  Skeleton skeleton;
  SkeletonProfile profile;
  StatsSums sums;
  for (std::size_t i = 0; i < paths.size(); ++i) {
    const Clip clip = read_continuous(paths[i]);
    if (i == 0) {
      skeleton = clip.skeleton;
      profile = match_profile(skeleton);
    } else {
      check_skeleton(skeleton, clip, paths[i], paths[0]);
    }
    sums.add(clip, profile, protocol);
    if (progress) progress("statistics from training clips", static_cast<int>(i + 1), static_cast<int>(paths.size()));
  }
  return sums.finish(protocol);
}

BenchmarkStats compute_stats(const Dataset& data, const Protocol& protocol) {
  StatsSums sums;
  for (const Clip& clip : data.clips) sums.add(clip, data.profile, protocol);
  return sums.finish(protocol);
}

std::vector<Poses> test_windows(const Dataset& test, const Protocol& protocol, const BenchmarkStats& stats) {
  if (!same_skeleton(stats.skeleton, test.skeleton))
    throw Error(test.names.front() + ": its skeleton differs from the training clips' (" +
                std::to_string(test.skeleton.size()) + " joints against " +
                std::to_string(stats.skeleton.size()) + ")");
  const std::vector<bool> moving = joints_on_hip_path(test.skeleton, test.profile.hip);
  std::vector<Poses> windows;
  for (const Clip& clip : test.clips)
    for (int start : window_starts(clip.frames(), protocol.test_window, protocol.test_offset)) {
      Poses window = clip.local.slice(start, protocol.test_window);
      normalise_window(window, test.skeleton, test.profile, protocol.context - 1);
      for (int f = 0; f < window.frames; ++f)
        for (int j = 0; j < window.joints; ++j)
          if (!moving[j]) window.position(f, j) = stats.offsets[j];
      windows.push_back(std::move(window));
    }
  return windows;
}

BenchmarkResult evaluate(const Dataset& test, const std::vector<Poses>& windows, const BenchmarkStats& stats,
                         const Protocol& protocol, const std::vector<std::pair<std::string, Method>>& methods,
                         const Progress& progress) {
  BenchmarkResult result;
  result.protocol = protocol.name;
  result.windows = static_cast<int>(windows.size());
  if (windows.empty()) throw Error("no test windows: every test clip is shorter than " +
                                   std::to_string(protocol.test_window + 1) + " frames");
  const int C = protocol.context;
  const int J = test.skeleton.size();
  const int S = result.windows;
  int done = 0;
  const int total = static_cast<int>(methods.size() * protocol.lengths.size());
  const std::vector<FootJoint>& feet = test.feet;
  // The joints L2P, L2Q and NPSS read: the mapped ones of a clip of another rig, else all.
  std::vector<int> scored = test.scored;
  if (scored.empty())
    for (int j = 0; j < J; ++j) scored.push_back(j);
  const int K = static_cast<int>(scored.size());
  std::vector<dvec3> scored_std;
  for (int j : scored) scored_std.push_back(stats.std[j]);
  const auto select = [&](const Poses& from, int first, int count, Poses& out, int at) {
    for (int f = 0; f < count; ++f)
      for (int k = 0; k < K; ++k) {
        out.rotation(at + f, k) = from.rotation(first + f, scored[k]);
        out.position(at + f, k) = from.position(first + f, scored[k]);
      }
  };
  const std::vector<bool> moving = joints_on_hip_path(test.skeleton, test.profile.hip);
  const std::vector<int> parents = test.skeleton.parents();
  // KA: both keys of every window, the last context frame and the target.
  const auto mean_key_acceleration = [](const std::vector<Poses>& globals, int context, int L) {
    double sum = 0.0;
    for (const Poses& g : globals) sum += key_acceleration(g, context - 1) + key_acceleration(g, context + L);
    return sum / (2.0 * static_cast<double>(globals.size()));
  };
  // The scored joints of every frame (RS reads local poses, so fingers that capture noise
  // spins in do not decide it).
  const auto only_scored = [&](const Poses& from) {
    Poses out(from.frames, K);
    select(from, 0, from.frames, out, 0);
    return out;
  };
  // RS: the transitions [C − 1 → C, ..., C + L − 1 → C + L] of every window's local poses.
  const auto window_rotation_step = [&](const Poses& local, int L) { return rotation_step(only_scored(local), C - 1, C + L); };
  std::map<int, std::vector<double>> truth_steps;  // per L, per window: the capture's own RS

  // Foot skating reads frames [C − 1, C + L): L + 1 frames per window.
  const auto skating_frames = [&](const std::vector<Poses>& globals, int L) {
    Poses out(S * (L + 1), J);
    for (int s = 0; s < S; ++s) copy_frames(globals[static_cast<std::size_t>(s)], C - 1, L + 1, out, s * (L + 1));
    return out;
  };
  for (int L : protocol.lengths) {
    if (C + L + 2 > protocol.test_window) continue;  // refused below
    std::vector<Poses> truths;
    for (int s = 0; s < S; ++s) truths.push_back(forward_kinematics(test.skeleton, windows[s].slice(0, C + L + 2)));
    std::vector<double>& steps = truth_steps[L];
    for (const Poses& w : windows) steps.push_back(window_rotation_step(w, L));
    result.truth_rotation_step[L] = std::accumulate(steps.begin(), steps.end(), 0.0) / S;
    result.truth_foot_skating[L] = feet.empty() ? 0.0 : foot_skating(skating_frames(truths, L), L + 1, feet);
    result.truth_key_acceleration[L] = mean_key_acceleration(truths, C, L);
  }

  for (const auto& [name, method] : methods) {
    MethodScores scores{name, {}};
    for (int L : protocol.lengths) {
      if (C + L + 2 > protocol.test_window)
        throw Error("transition length " + std::to_string(L) + " does not fit a test window of " +
                    std::to_string(protocol.test_window) + " frames");
      Poses truth(S * L, K), prediction(S * L, K);
      std::vector<Poses> filled_globals;
      double step_sum = 0.0;
      int pops = 0;
      double bone_error = 0.0;
      std::vector<dquat> reference(J);
      for (int s = 0; s < S; ++s) {
        const Poses window = windows[s].slice(0, C + L + 2);
        Poses filled = window;
        blank_gap(filled, test.profile.hip, C, C + L);
        method(filled, C, C + L);
        const double step = window_rotation_step(filled, L);
        step_sum += step;
        pops += step > truth_steps.at(L)[static_cast<std::size_t>(s)] + kPopMargin;
        for (int f = 0; f < window.frames; ++f)
          if ((f < C || f >= C + L) && !frames_equal(window, filled, f))
            throw Error("method '" + name + "' changed frame " + std::to_string(f) +
                        ", which lies outside the gap it was asked to fill");
        if (!gap_filled(filled, test.profile.hip, C, C + L))
          throw Error("method '" + name + "' left part of the gap unfilled (or not finite)");
        const Poses truth_global = forward_kinematics(test.skeleton, window);
        filled_globals.push_back(forward_kinematics(test.skeleton, filled));
        Poses predicted_global = filled_globals.back().slice(C, L);
        bone_error = std::max(bone_error, bone_length_error(predicted_global, parents, stats.offsets, moving));
        for (int j = 0; j < J; ++j) reference[j] = truth_global.rotation(C - 1, j);
        align_signs(predicted_global, reference);
        select(truth_global, C, L, truth, s * L);
        select(predicted_global, 0, L, prediction, s * L);
      }
      scores.by_length[L] = {l2p(truth, prediction, scored_std), l2q(truth, prediction), npss(truth, prediction, L),
                             feet.empty() ? 0.0 : foot_skating(skating_frames(filled_globals, L), L + 1, feet),
                             bone_error, mean_key_acceleration(filled_globals, C, L), step_sum / S,
                             static_cast<double>(pops) / S};
      if (progress) progress("scoring", ++done, total);
    }
    result.methods.push_back(std::move(scores));
  }
  // The row a user gets by default: SILK with the default IK where it was scored.
  result.default_method = "interp";
  for (const MethodScores& m : result.methods)
    if (m.method == default_silk_method()) result.default_method = m.method;
  return result;
}

std::vector<std::pair<std::string, Method>> baseline_methods(const SkeletonProfile& profile) {
  const int hip = profile.hip;
  return {
      {"zerov", [hip](Poses& w, int context, int target) { fill_zero_velocity(w, hip, context - 1, target); }},
      {"interp", [hip](Poses& w, int context, int target) { fill_interpolation(w, hip, context - 1, target); }},
  };
}

std::vector<std::pair<std::string, Method>> silk_methods(std::shared_ptr<const SilkModel> model, const Skeleton& skeleton,
                                                         int max_gap, int threads, std::shared_ptr<const Retarget> retarget,
                                                         double frame_time) {
  std::vector<std::pair<std::string, Method>> methods;
  const std::pair<IkMode, bool> rows[] = {{IkMode::Off, false}, {IkMode::Off, true}, {IkMode::Limbs, kDefaultMirror},
                                          {IkMode::LimbsFeet, kDefaultMirror}};
  for (const auto& [ik, mirror] : rows) {
    InbetweenOptions options;
    options.model = model;
    options.max_gap = max_gap;
    options.threads = threads;
    options.ik = ik;
    options.mirror = mirror;
    options.retarget = retarget;
    methods.emplace_back(silk_method_name(ik, mirror),
                         inbetweener_method(std::make_shared<Inbetweener>(options), skeleton, frame_time));
  }
  return methods;
}

std::string silk_method_name(IkMode ik, bool mirror) {
  return std::string("silk") + (mirror ? "+mirror" : "") + (ik == IkMode::Off ? "" : "+" + to_string(ik));
}

std::string default_silk_method() { return silk_method_name(kDefaultIkMode, kDefaultMirror); }

Method inbetweener_method(std::shared_ptr<Inbetweener> inbetweener, const Skeleton& skeleton, double frame_time) {
  return [inbetweener, clip = Clip{skeleton, frame_time, {}}](Poses& window, int context, int target) mutable {
    std::vector<int> keys;
    for (int k = 0; k < context; ++k) keys.push_back(k);
    keys.push_back(target);
    clip.local = window;
    const InbetweenResult r = inbetweener->run(clip, keys);
    copy_frames(r.clip.local, context, target - context, window, context);
  };
}

std::string format_table(const BenchmarkResult& result) {
  const MethodScores* interp = nullptr;
  for (const auto& m : result.methods)
    if (m.method == "interp") interp = &m;
  std::ostringstream out;
  out << result.protocol << " benchmark, " << result.windows << " test windows"
      << (interp ? " (ratio to interp in brackets)" : "") << "\n";
  const struct {
    const char* name;
    double Scores::*field;
    const char* format;
  } metrics[] = {{"L2Q", &Scores::l2q, "%.4f"},
                 {"L2P", &Scores::l2p, "%.4f"},
                 {"NPSS", &Scores::npss, "%.5f"},
                 {"FS", &Scores::foot_skating, "%.4f"},
                 {"KA", &Scores::key_acceleration, "%.4f"},
                 {"RS", &Scores::rotation_step, "%.2f"},
                 {"POP", &Scores::pop_rate, "%.3f"}};
  for (const auto& metric : metrics) {
    char cell[64];
    std::snprintf(cell, sizeof cell, "\n%-23s", metric.name);
    out << cell;
    if (!result.methods.empty())
      for (const auto& [L, s] : result.methods.front().by_length) {
        std::snprintf(cell, sizeof cell, "%18s", ("L=" + std::to_string(L)).c_str());
        out << cell;
      }
    out << "\n";
    for (const auto& m : result.methods) {
      std::snprintf(cell, sizeof cell, "%-23s", m.method.c_str());
      out << cell;
      for (const auto& [L, s] : m.by_length) {
        char value[32], ratio[32] = "";
        std::snprintf(value, sizeof value, metric.format, s.*metric.field);
        if (interp && interp->by_length.count(L)) {
          const double base = interp->by_length.at(L).*metric.field;
          if (base > 0) std::snprintf(ratio, sizeof ratio, " (%.2fx)", s.*metric.field / base);
        }
        std::snprintf(cell, sizeof cell, "%18s", (std::string(value) + ratio).c_str());
        out << cell;
      }
      out << "\n";
    }
    const std::map<int, double>* truth = metric.field == &Scores::foot_skating       ? &result.truth_foot_skating
                                         : metric.field == &Scores::key_acceleration ? &result.truth_key_acceleration
                                         : metric.field == &Scores::rotation_step    ? &result.truth_rotation_step
                                                                                     : nullptr;
    if (truth && !truth->empty()) {
      std::snprintf(cell, sizeof cell, "%-23s", "ground truth");
      out << cell;
      for (const auto& [L, own] : *truth) {
        char value[32];
        std::snprintf(value, sizeof value, metric.format, own);
        std::snprintf(cell, sizeof cell, "%18s", value);
        out << cell;
      }
      out << "\n";
    }
  }
  out << "\nFS: foot skating (Zhang et al. 2018), the mean over ankles, toes and frames of v (2 - 2^(h/H))\n"
         "for h < H = 2.5, else 0: v the horizontal speed (units/frame; cm for Bandai Namco), h the height\n"
         "above the joint's standing height\n"
         "KA: key acceleration, the mean over both keys of every window (last context frame, target) of\n"
         "the largest joint acceleration |P(t+1) - 2P(t) + P(t-1)| (units/frame^2): a pop at a key\n"
         "RS: rotation step, the mean over windows of the largest change of any joint's local rotation\n"
         "from one frame to the next (degrees), last context frame to target: a joint that spins, a pop\n"
         "POP: the share of windows whose largest such step exceeds the capture's own largest in that\n"
         "window by more than 30 degrees: a flip or a spin the capture does not have\n";
  return out.str();
}

std::string to_json(const BenchmarkResult& result) {
  nlohmann::json methods = nlohmann::json::object();
  for (const auto& m : result.methods) {
    nlohmann::json l2p_j, l2q_j, npss_j, fs_j, ka_j, rs_j, pop_j, bone_j;
    for (const auto& [L, s] : m.by_length) {
      l2p_j[std::to_string(L)] = s.l2p;
      l2q_j[std::to_string(L)] = s.l2q;
      npss_j[std::to_string(L)] = s.npss;
      fs_j[std::to_string(L)] = s.foot_skating;
      ka_j[std::to_string(L)] = s.key_acceleration;
      rs_j[std::to_string(L)] = s.rotation_step;
      pop_j[std::to_string(L)] = s.pop_rate;
      bone_j[std::to_string(L)] = s.bone_length_error;
    }
    methods[m.method] = {{"L2P", l2p_j}, {"L2Q", l2q_j}, {"NPSS", npss_j}, {"FS", fs_j}, {"KA", ka_j},
                         {"RS", rs_j}, {"POP", pop_j}, {"bone_length_error", bone_j}};
  }
  nlohmann::json truth_fs = nlohmann::json::object(), truth_ka = nlohmann::json::object(),
                 truth_rs = nlohmann::json::object();
  for (const auto& [L, fs] : result.truth_foot_skating) truth_fs[std::to_string(L)] = fs;
  for (const auto& [L, ka] : result.truth_key_acceleration) truth_ka[std::to_string(L)] = ka;
  for (const auto& [L, rs] : result.truth_rotation_step) truth_rs[std::to_string(L)] = rs;
  const nlohmann::json out = {{"protocol", result.protocol},
                              {"windows", result.windows},
                              {"default_method", result.default_method},
                              {"methods", methods},
                              {"ground_truth", {{"FS", truth_fs}, {"KA", truth_ka}, {"RS", truth_rs}}}};
  return out.dump(2);
}

}  // namespace silk
