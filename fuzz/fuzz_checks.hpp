// The properties the fuzz harnesses check, shared with the Catch2 test that replays their
// findings (tests/native/test_fuzz_regressions.cpp): each check_* takes an input and returns
// "" when the core kept its contract on it, else a sentence saying how it broke it.
//
// The contract: a core function given arbitrary bytes returns, or throws a silk::Error whose
// message names the input. Any other exception, a crash, a hang or a huge allocation is a bug
// (the last three are caught by libFuzzer and the sanitizers, not here).
#pragma once
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <memory>
#include <new>
#include <string>
#include <string_view>
#include <typeinfo>
#include <vector>

#include "silk/bvh.hpp"
#include "silk/error.hpp"
#include "silk/inbetween.hpp"
#include "silk/kinematics.hpp"
#include "silk/mapping.hpp"
#include "silk/mirror.hpp"
#include "silk/model_file.hpp"
#include "silk/profile.hpp"
#include "silk/retarget.hpp"

namespace silk::fuzz {

// The name every harness gives its input; refusals must start with it.
inline const std::string kSource = "fuzz.bvh";

// Runs `call`. Returns true when it returned; false when it threw a silk::Error whose message
// starts with `prefix` (a clean refusal; with a prefix, also free of control bytes). Anything
// else is written to `problem`.
template <class F>
bool returns_or_refuses(const char* what, const std::string& prefix, std::string& problem, F&& call) {
  try {
    call();
    return true;
  } catch (const silk::Error& e) {
    const std::string_view message = e.what();
    if (message.substr(0, prefix.size()) != prefix)
      problem = std::string(what) + " threw a silk::Error that does not name the input: " +
                std::string(message.substr(0, 300));
    // A reader's refusal (one with a prefix) is one sentence a person can read: no control
    // bytes, which a NUL in a joint name would otherwise bring in and C APIs would cut at.
    else if (!prefix.empty() && std::any_of(message.begin() + static_cast<std::ptrdiff_t>(prefix.size()), message.end(), [](char c) {
               const auto u = static_cast<unsigned char>(c);
               return u < 0x20 || u == 0x7f;
             }))
      problem = std::string(what) + " threw a silk::Error with control bytes in its message";
  } catch (const std::bad_alloc&) {
    problem = std::string(what) + " threw std::bad_alloc instead of a silk::Error";
  } catch (const std::exception& e) {
    problem = std::string(what) + " threw " + typeid(e).name() + " instead of a silk::Error: " + e.what();
  } catch (...) {
    problem = std::string(what) + " threw something that is not a std::exception";
  }
  return false;
}

inline bool finite(const dvec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }
inline bool finite(const dquat& q) {
  return std::isfinite(q.w) && std::isfinite(q.x) && std::isfinite(q.y) && std::isfinite(q.z);
}
inline double max_abs(const dvec3& v) { return std::max({std::abs(v.x), std::abs(v.y), std::abs(v.z)}); }

// What a clip parse_bvh returned must satisfy: a tree in depth-first order, poses of the
// right shape, finite values and unit rotations.
inline std::string clip_problem(const Clip& clip) {
  const Skeleton& s = clip.skeleton;
  const Poses& p = clip.local;
  if (s.size() < 1) return "a clip without joints";
  if (p.joints != s.size() || p.frames < 0 ||
      p.rotations.size() != static_cast<std::size_t>(p.frames) * static_cast<std::size_t>(p.joints) ||
      p.positions.size() != p.rotations.size())
    return "poses of the wrong shape";
  if (!(clip.frame_time > 0.0) || !std::isfinite(clip.frame_time)) return "a frame time that is not positive and finite";
  for (int j = 0; j < s.size(); ++j) {
    const Joint& joint = s.joints[static_cast<std::size_t>(j)];
    if (joint.parent >= j || (j == 0) != (joint.parent < 0)) return "joint " + std::to_string(j) + " has parent " + std::to_string(joint.parent);
    if (!finite(joint.offset) || !finite(joint.end_site)) return "a non-finite offset at joint " + std::to_string(j);
  }
  for (std::size_t i = 0; i < p.rotations.size(); ++i) {
    if (!finite(p.positions[i])) return "a non-finite position at pose " + std::to_string(i);
    if (!finite(p.rotations[i]) || std::abs(glm::length(p.rotations[i]) - 1.0) > 1e-9)
      return "a rotation that is not a unit quaternion at pose " + std::to_string(i);
  }
  return "";
}

// Parses `text` as kSource. True with a checked clip; false with `problem` empty for a clean
// refusal, or saying what went wrong.
inline bool parse_checked(std::string_view text, Clip& clip, std::string& problem) {
  if (!returns_or_refuses("parse_bvh", kSource + ":", problem, [&] { clip = parse_bvh(text, kSource); }))
    return false;
  problem = clip_problem(clip);
  if (!problem.empty()) problem = "parse_bvh returned " + problem;
  return problem.empty();
}

// Writes a clip parse_bvh returned and reads the text back; false with `problem` set when
// either step refuses.
inline bool write_and_read(const Clip& clip, std::string& written, Clip& again, std::string& problem) {
  if (!returns_or_refuses("write_bvh", "", problem, [&] { written = write_bvh(clip); })) {
    if (problem.empty()) problem = "write_bvh refused a clip that parse_bvh returned";
    return false;
  }
  if (!returns_or_refuses("parse_bvh (of write_bvh's text)", "", problem,
                          [&] { again = parse_bvh(written, "written.bvh"); })) {
    if (problem.empty()) problem = "parse_bvh refused the text write_bvh wrote";
    return false;
  }
  return true;
}

// fuzz_bvh_reader: parse_bvh returns or refuses; what it returns is a valid clip that
// write_bvh takes and that reads back with the same joints and frames.
inline std::string check_parse(std::string_view text) {
  std::string problem, written;
  Clip clip, again;
  if (!parse_checked(text, clip, problem) || !write_and_read(clip, written, again, problem)) return problem;
  if (again.frames() != clip.frames() || again.skeleton.size() != clip.skeleton.size())
    return "read -> write -> read changed the clip from " + std::to_string(clip.frames()) + " frames of " +
           std::to_string(clip.skeleton.size()) + " joints to " + std::to_string(again.frames()) +
           " frames of " + std::to_string(again.skeleton.size()) + " joints";
  return "";
}

// Sign-agnostic distance of two unit quaternions.
inline double quat_distance(const dquat& a, const dquat& b) {
  return std::min(glm::length(a - b), glm::length(a + b));
}

// Within half the last printed decimal (5e-7), plus the rounding of reading it back at x's
// magnitude.
inline bool within_print_precision(double x, double y) {
  return std::abs(x - y) <= 5.000001e-7 + 4.5e-16 * std::abs(x);
}

// fuzz_bvh_roundtrip: everything of check_parse, and read -> write -> read keeps the
// skeleton exactly, the frame time exactly, every number to print precision, and writing
// is a fixed point: write(read(write(clip))) == write(clip).
inline std::string check_round_trip(std::string_view text) {
  std::string problem, written;
  Clip clip, again;
  if (!parse_checked(text, clip, problem) || !write_and_read(clip, written, again, problem)) return problem;
  if (again.frames() != clip.frames()) return "read -> write -> read changed the frame count";
  if (again.skeleton.names() != clip.skeleton.names() || again.skeleton.parents() != clip.skeleton.parents())
    return "read -> write -> read changed the joint names or parents";
  if (again.frame_time != clip.frame_time) return "read -> write -> read changed the frame time";
  for (int j = 0; j < clip.skeleton.size(); ++j) {
    const Joint &a = clip.skeleton.joints[static_cast<std::size_t>(j)], &b = again.skeleton.joints[static_cast<std::size_t>(j)];
    const std::string at = " of joint " + std::to_string(j) + " (" + a.name + ")";
    if (!(a.channels == b.channels) || a.has_end_site != b.has_end_site)
      return "read -> write -> read changed the channels or End Site" + at;
    for (int k = 0; k < 3; ++k)
      if (!within_print_precision(a.offset[k], b.offset[k]) || !within_print_precision(a.end_site[k], b.end_site[k]))
        return "read -> write -> read moved an offset" + at + " by more than print precision";
    for (int f = 0; f < clip.frames(); ++f) {
      const dvec3 &pa = clip.local.position(f, j), &pb = again.local.position(f, j);
      for (int k = 0; k < 3; ++k)
        if (!within_print_precision(pa[k], pb[k]))
          return "read -> write -> read moved the position" + at + " at frame " + std::to_string(f + 1) +
                 " by more than print precision";
      if (quat_distance(clip.local.rotation(f, j), again.local.rotation(f, j)) >= 1e-6)
        return "read -> write -> read turned the rotation" + at + " at frame " + std::to_string(f + 1) +
               " by 1e-6 or more";
    }
  }
  std::string rewritten;
  if (!returns_or_refuses("write_bvh (of the clip read back)", "", problem, [&] { rewritten = write_bvh(again); }))
    return problem.empty() ? "write_bvh refused the clip read back from its own text" : problem;
  if (rewritten != written) {
    std::size_t i = 0;
    while (i < written.size() && i < rewritten.size() && written[i] == rewritten[i]) ++i;
    const std::size_t line = static_cast<std::size_t>(std::count(written.begin(), written.begin() + static_cast<std::ptrdiff_t>(i), '\n')) + 1;
    return "write(read(write(clip))) differs from write(clip) at line " + std::to_string(line);
  }
  return "";
}

// fuzz_bvh_info: what `silk info` does with a file it could read, and forward kinematics:
// match_profile returns a profile with a valid hip and a finite unit forward axis, or
// refuses; every built-in profile resolves or refuses; FK of finite poses is finite.
inline std::string check_info(std::string_view text) {
  std::string problem;
  Clip clip;
  if (!parse_checked(text, clip, problem)) return problem;
  // Forward kinematics adds offsets and positions along chains of up to 1024 joints: below
  // this bound nothing can overflow, so a non-finite pose is a bug. The profile heuristic
  // scales huge offsets down first, so its forward axis must be finite whatever they are.
  double largest = 0.0;
  for (const Joint& j : clip.skeleton.joints) largest = std::max({largest, max_abs(j.offset), max_abs(j.end_site)});
  for (const dvec3& p : clip.local.positions) largest = std::max(largest, max_abs(p));
  const bool bounded = largest < 1e100;

  SkeletonProfile profile;
  if (returns_or_refuses("match_profile", "", problem, [&] { profile = match_profile(clip.skeleton); })) {
    if (profile.hip < 0 || profile.hip >= clip.skeleton.size())
      return "match_profile returned the hip " + std::to_string(profile.hip) + " of " +
             std::to_string(clip.skeleton.size()) + " joints";
    if (!finite(profile.forward) || std::abs(glm::length(profile.forward) - 1.0) > 1e-9)
      return "match_profile returned a forward axis that is not a finite unit vector";
  } else if (!problem.empty()) {
    return problem;
  }
  for (const std::string& name : builtin_profile_names()) {
    if (!returns_or_refuses("builtin_profile", "", problem, [&] { builtin_profile(name, clip.skeleton); }) &&
        !problem.empty())
      return problem;
  }
  Poses global;
  if (!returns_or_refuses("forward_kinematics", "", problem, [&] { global = forward_kinematics(clip.skeleton, clip.local); }))
    return problem.empty() ? "forward_kinematics refused the poses parse_bvh returned" : problem;
  if (bounded)
    for (std::size_t i = 0; i < global.positions.size(); ++i)
      if (!finite(global.positions[i]) || !finite(global.rotations[i]))
        return "forward_kinematics gave a non-finite pose from finite ones, at pose " + std::to_string(i);
  return "";
}

// parse_keys on arbitrary text, for a clip of 300 frames: what it returns are increasing
// frames of the clip, at least two of them; anything else is refused naming the keys.
// `parse` stands in for parse_keys in the test of the check itself.
using KeysParser = std::vector<int> (*)(const std::string& text, int frames);
inline std::string check_keys(std::string_view data, KeysParser parse) {
  const std::string text(data);
  constexpr int kFrames = 300;
  std::vector<int> keys;
  std::string problem;
  if (!returns_or_refuses("parse_keys", "keys '", problem, [&] { keys = parse(text, kFrames); }))
    return problem;
  if (keys.size() < 2) return "parse_keys returned fewer than two keys";
  for (std::size_t i = 0; i < keys.size(); ++i) {
    if (keys[i] < 0 || keys[i] >= kFrames) return "parse_keys returned a frame outside the clip";
    if (i > 0 && keys[i] <= keys[i - 1]) return "parse_keys returned keys that do not increase";
  }
  return "";
}
inline std::string check_keys(std::string_view data) { return check_keys(data, &parse_keys); }

// parse_model_file on arbitrary bytes: it returns a model whose sizes fit its skeleton and
// whose network can be built, or refuses naming the file. `parse` stands in for
// parse_model_file in the test of the check itself.
using ModelParser = SilkModel (*)(std::string_view bytes, const std::string& source);
inline std::string check_model_file(std::string_view data, ModelParser parse) {
  const std::string source = "fuzz.safetensors";
  SilkModel model;
  std::string problem;
  if (!returns_or_refuses("parse_model_file", source + ": ", problem, [&] { model = parse(data, source); }))
    return problem;
  const FeatureLayout layout{static_cast<int>(model.joints.size())};
  if (model.network.d_in != layout.input_size() || model.network.d_out != layout.output_size())
    return "parse_model_file accepted sizes that do not fit the skeleton";
  if (!returns_or_refuses("Transformer", "", problem, [&] { Transformer(model.network, model.tensors, 4); }))
    return problem.empty() ? "the network of an accepted model file cannot be built" : problem;
  return "";
}
inline std::string check_model_file(std::string_view data) {
  return check_model_file(data, &parse_model_file);
}

// fuzz_inbetween: the whole in-betweening path, as `silk inbetween` runs it. The input is
// the keys text (its first line) and a BVH clip (the rest). Reading the clip and the keys
// returns or refuses (their own harnesses check the messages); then each method (interp,
// zero, and silk with `model`) returns or throws a silk::Error, and what it returns is a
// valid clip of the input's skeleton and frame count whose gaps are the keys' gaps, whose
// frames outside them are exactly the input's, which is finite (for inputs a method's
// arithmetic can hold: see below), and which write_bvh and write_bvh_over write and
// parse_bvh reads back with the same frames. A refusal must have a reason the input has
// (inbetween_refusal_problem): a method that refused every clip breaks the property.
inline constexpr int kInbetweenMaxGap = 60;  // longer gaps are refused: each run stays fast
// Below this magnitude (cm) a clip SILK reads without the retargeting gives features and
// network activations float32 holds (positions times 30 fps over the statistics' spread,
// squared in the layer norms), so refusing its numbers is a bug.
inline constexpr double kSilkHoldsBelow = 1e9;

// Why a method may refuse a clip and keys that parse_bvh and parse_keys accepted:
// interpolation and zero velocity never do; SILK only for the reasons inbetween.hpp and
// model_io.hpp give, each when the input has it: a gap longer than kInbetweenMaxGap model
// frames; a skeleton it reaches only through the retargeting (not fits_directly) that the
// mapping or the retargeting cannot take, or whose poses the IK's mapping cannot; numbers its features or network cannot hold, on
// such a skeleton (the retargeting scales them) or at kSilkHoldsBelow and beyond (then any
// refusal). "" for such a refusal, else what is wrong with it. `largest` is the clip's
// largest offset or position magnitude.
inline std::string inbetween_refusal_problem(InbetweenMethod method, const std::string& message, const Clip& clip,
                                             const std::vector<Gap>& gaps, const SilkModel& model, double largest) {
  const std::string refused = "refused a clip and keys that parse_bvh and parse_keys accepted";
  const std::string said = " (" + message.substr(0, 300) + ")";
  if (method != InbetweenMethod::Silk) return refused + said;
  // Past the numbers SILK holds, any step may be the one that finds them (the mapping of the
  // IK's rig, the features, the network): every refusal is for them.
  if (largest >= kSilkHoldsBelow) return "";
  const auto starts = [&](const char* text) { return message.rfind(text, 0) == 0; };
  const auto holds = [&](const char* text) { return message.find(text) != std::string::npos; };
  if (starts("the gap between keys ")) {
    for (const Gap& g : gaps)
      if (model_gap_length(g, clip.frame_time) > kInbetweenMaxGap) return "";
    return refused + " for a gap over the limit, and no gap is over it" + said;
  }
  bool direct = false;
  try {
    direct = fits_directly(model, clip);
  } catch (...) {
    return refused + ", and fits_directly threw on it" + said;
  }
  // The IK's rig maps the clip's skeleton on its own poses, the model's skeleton or not
  // (inbetween.cpp: every frame, sampled to at most 512): a refusal with the message of that
  // mapping is for a skeleton whose poses the mapping cannot take.
  std::string unmapped;
  try {
    map_skeleton(clip.skeleton, sampled_global(clip, 512));
  } catch (const silk::Error& e) {
    unmapped = e.what();
  }
  if (!unmapped.empty() && holds(unmapped.c_str())) return "";
  if (starts("SILK cannot run on this clip's skeleton") || starts("cannot retarget")) {
    if (!direct) return "";
    return refused + " for its skeleton, which SILK reads without the retargeting" + said;
  }
  if (holds("not finite") || holds("float32")) {
    if (!direct) return "";
    return refused + " for its numbers, which are all below " + std::to_string(kSilkHoldsBelow) + said;
  }
  return refused + " for no reason inbetween.hpp gives" + said;
}

// How check_inbetween runs a method: Inbetweener(options).run(clip, keys); the test of the
// check itself passes broken ones.
using InbetweenRun = InbetweenResult (*)(const InbetweenOptions& options, const Clip& clip, const std::vector<int>& keys);
inline InbetweenResult run_inbetweener(const InbetweenOptions& options, const Clip& clip, const std::vector<int>& keys) {
  return Inbetweener(options).run(clip, keys);
}

inline std::string check_inbetween(std::string_view data, const std::shared_ptr<const SilkModel>& model,
                                   InbetweenRun run = &run_inbetweener) {
  const std::size_t newline = data.find('\n');
  if (newline == std::string_view::npos) return "";  // no clip: nothing to in-between
  std::string keys_text(data.substr(0, newline));
  if (!keys_text.empty() && keys_text.back() == '\r') keys_text.pop_back();
  const std::string_view bvh = data.substr(newline + 1);

  std::string problem;
  Clip clip;
  if (!parse_checked(bvh, clip, problem)) return problem;
  std::vector<int> keys;
  if (!returns_or_refuses("parse_keys", "keys '", problem, [&] { keys = parse_keys(keys_text, clip.frames()); }))
    return problem;

  // The bound under which a method's arithmetic cannot overflow, so a non-finite result is a
  // bug: interpolation takes differences of root positions (overflowing past 8e307). SILK
  // refuses a window whose features overflow float32 and a non-finite network output
  // (fuzz-regressions/fuzz_inbetween/position_past_float32_gives_silk_nan.txt).
  double largest = 0.0;
  for (const Joint& j : clip.skeleton.joints) largest = std::max({largest, max_abs(j.offset), max_abs(j.end_site)});
  for (const dvec3& p : clip.local.positions) largest = std::max(largest, max_abs(p));

  const std::vector<Gap> gaps = find_gaps(keys);
  for (const InbetweenMethod method : {InbetweenMethod::Interp, InbetweenMethod::Zero, InbetweenMethod::Silk}) {
    const std::string name = "inbetween (" + to_string(method) + ")";
    InbetweenOptions options;
    options.method = method;
    options.model = model;
    options.max_gap = kInbetweenMaxGap;
    InbetweenResult result;
    std::string refusal;
    if (!returns_or_refuses(name.c_str(), "", problem, [&] {
          try {
            result = run(options, clip, keys);
          } catch (const silk::Error& e) {
            refusal = e.what();
            throw;
          }
        })) {
      if (!problem.empty()) return problem;
      const std::string why = inbetween_refusal_problem(method, refusal, clip, gaps, *model, largest);
      if (!why.empty()) return name + " " + why;
      continue;
    }
    const Clip& out = result.clip;
    if (out.frames() != clip.frames() || out.skeleton.names() != clip.skeleton.names() ||
        out.skeleton.parents() != clip.skeleton.parents())
      return name + " changed the frame count or the skeleton";
    if (out.local.joints != clip.local.joints || out.local.rotations.size() != clip.local.rotations.size() ||
        out.local.positions.size() != clip.local.positions.size())
      return name + " returned poses of the wrong shape";
    if (result.gaps.size() != gaps.size()) return name + " found other gaps than the keys have";
    std::vector<bool> in_gap(static_cast<std::size_t>(clip.frames()), false);
    for (std::size_t g = 0; g < gaps.size(); ++g) {
      if (result.gaps[g].start_key != gaps[g].start_key || result.gaps[g].target != gaps[g].target)
        return name + " found other gaps than the keys have";
      for (int f = gaps[g].start_key + 1; f < gaps[g].target; ++f) in_gap[static_cast<std::size_t>(f)] = true;
    }
    if (result.filled != in_gap) return name + " marked other frames filled than the gaps'";
    for (int f = 0; f < clip.frames(); ++f) {
      if (in_gap[static_cast<std::size_t>(f)]) continue;
      for (int j = 0; j < clip.skeleton.size(); ++j)
        if (out.local.rotation(f, j) != clip.local.rotation(f, j) || out.local.position(f, j) != clip.local.position(f, j))
          return name + " changed frame " + std::to_string(f) + " (joint " + std::to_string(j) + "), outside every gap";
    }
    if (largest >= 1e100) continue;
    for (std::size_t i = 0; i < out.local.rotations.size(); ++i) {
      if (!finite(out.local.positions[i])) return name + " gave a non-finite position at pose " + std::to_string(i);
      if (!finite(out.local.rotations[i]) || std::abs(glm::length(out.local.rotations[i]) - 1.0) > 1e-6)
        return name + " gave a rotation that is not a unit quaternion at pose " + std::to_string(i);
    }
    std::string written;
    Clip again;
    if (!write_and_read(out, written, again, problem)) return name + ": " + problem;
    if (again.frames() != clip.frames() || again.skeleton.size() != clip.skeleton.size())
      return name + ": its result read back with other frames or joints";
    if (!returns_or_refuses("write_bvh_over", "", problem, [&] { written = write_bvh_over(bvh, out, result.filled); }))
      return problem.empty() ? name + ": write_bvh_over refused the result over the text it was read from" : problem;
    if (!returns_or_refuses("parse_bvh (of write_bvh_over's text)", "", problem, [&] { again = parse_bvh(written, "over.bvh"); }))
      return problem.empty() ? name + ": parse_bvh refused the text write_bvh_over wrote" : problem;
    if (again.frames() != clip.frames() || again.skeleton.size() != clip.skeleton.size())
      return name + ": write_bvh_over's text read back with other frames or joints";
    for (int f = 0; f < clip.frames(); ++f) {
      if (in_gap[static_cast<std::size_t>(f)]) continue;
      for (int j = 0; j < clip.skeleton.size(); ++j)
        if (quat_distance(again.local.rotation(f, j), clip.local.rotation(f, j)) > 1e-9 ||
            again.local.position(f, j) != clip.local.position(f, j))
          return name + ": write_bvh_over changed frame " + std::to_string(f) + ", outside every gap";
    }
  }
  return "";
}

// fuzz_mapping: a skeleton and a short motion made from the bytes, mapped and retargeted.
// The bytes are read as numbers, not text (the reader has its own harnesses): most inputs
// start from a standing humanoid and change it (rename, insert or add joints, zero-length or
// stretched bones, move a subtree, position channels), the rest build a random tree; then each
// joint swings about an axis of its own. map_skeleton returns a mapping or throws a silk::Error
// of one line; a mapping's joints lie in the skeleton, its up and forward are unit axes, and
// written as JSON it reads back (mapping_from_json) as the same joints. Retarget onto `model`
// returns or refuses, and what it returns gives finite poses both ways on a few frames.
namespace mapping_input {

// The input's bytes in order, zeros once they run out.
struct Bytes {
  std::string_view data;
  std::size_t at = 0;
  unsigned next() { return at < data.size() ? static_cast<unsigned char>(data[at++]) : 0u; }
  double signed_unit() { return (static_cast<double>(next()) - 127.5) / 127.5; }  // (-1, 1)
};

struct Node {
  std::string name;
  int parent = -1;
  dvec3 offset{0.0};
  dvec3 end_site{0.0};
  bool moves = false;  // position channels
};

inline const std::vector<std::string>& names() {
  static const std::vector<std::string> all = {
      "Hips", "Spine", "Spine1", "Chest", "Neck", "Head", "HeadTop_End", "LeftShoulder", "LeftArm", "LeftForeArm",
      "LeftHand", "RightShoulder", "RightArm", "RightForeArm", "RightHand", "LeftUpLeg", "LeftLeg", "LeftFoot",
      "LeftToeBase", "RightUpLeg", "RightLeg", "RightFoot", "RightToe", "mixamorig:LeftArm", "thigh_l", "calf_r",
      "lShin", "rThigh", "LHipJoint", "pelvis", "spine_01", "clavicle_r", "LeftHandIndex1", "ForeArmTwist_L", "j",
      "Root", "End", "Nub", "LeftRight", "L", "R", "Left", "Right", "UpperArm_L", "Toes_R", "lowerback", "Jaw"};
  return all;
}

// A humanoid standing in a T-pose (cm, Y up, facing +Z, left +X) when every rotation is zero.
inline std::vector<Node> standing_humanoid() {
  const struct { const char* name; int parent; dvec3 offset, end; } joints[] = {
      {"Hips", -1, {0, 93, 0}, {0, 0, 0}},          {"Spine", 0, {0, 10, 0}, {0, 0, 0}},
      {"Chest", 1, {0, 15, 0}, {0, 0, 0}},          {"Neck", 2, {0, 20, 0}, {0, 0, 0}},
      {"Head", 3, {0, 10, 0}, {0, 15, 0}},          {"LeftShoulder", 2, {5, 15, 0}, {0, 0, 0}},
      {"LeftArm", 5, {12, 0, 0}, {0, 0, 0}},        {"LeftForeArm", 6, {28, 0, 0}, {0, 0, 0}},
      {"LeftHand", 7, {25, 0, 0}, {8, 0, 0}},       {"RightShoulder", 2, {-5, 15, 0}, {0, 0, 0}},
      {"RightArm", 9, {-12, 0, 0}, {0, 0, 0}},      {"RightForeArm", 10, {-28, 0, 0}, {0, 0, 0}},
      {"RightHand", 11, {-25, 0, 0}, {-8, 0, 0}},   {"LeftUpLeg", 0, {9, -5, 0}, {0, 0, 0}},
      {"LeftLeg", 13, {0, -42, 0}, {0, 0, 0}},      {"LeftFoot", 14, {0, -42, 0}, {0, 0, 0}},
      {"LeftToe", 15, {0, -7, 13}, {0, 0, 5}},      {"RightUpLeg", 0, {-9, -5, 0}, {0, 0, 0}},
      {"RightLeg", 17, {0, -42, 0}, {0, 0, 0}},     {"RightFoot", 18, {0, -42, 0}, {0, 0, 0}},
      {"RightToe", 19, {0, -7, 13}, {0, 0, 5}}};
  std::vector<Node> nodes;
  for (const auto& j : joints) nodes.push_back({j.name, j.parent, j.offset, j.end, j.parent < 0});
  return nodes;
}

inline bool in_subtree(const std::vector<Node>& nodes, int root, int j) {
  for (; j >= 0; j = nodes[static_cast<std::size_t>(j)].parent)
    if (j == root) return true;
  return false;
}

inline dvec3 offset_from(Bytes& in, double size) { return size * dvec3(in.signed_unit(), in.signed_unit(), in.signed_unit()); }

// One change to the humanoid, from five bytes: what, where, and three parameters.
inline void mutate(std::vector<Node>& nodes, Bytes& in) {
  const unsigned op = in.next() % 8;
  const int k = static_cast<int>(in.next() % nodes.size());
  const unsigned a = in.next(), b = in.next(), c = in.next();
  Node& node = nodes[static_cast<std::size_t>(k)];
  const bool root = node.parent < 0;
  switch (op) {
    case 0: node.name = names()[a % names().size()]; break;
    case 1:  // a joint inside k's bone, at a fraction of it
      if (!root) {
        const double t = a / 255.0;
        Node inserted{names()[b % names().size()], node.parent, t * node.offset, dvec3(0.0), false};
        node.offset *= 1.0 - t;
        node.parent = static_cast<int>(nodes.size());
        nodes.push_back(inserted);
      }
      break;
    case 2:  // a new chain end under k
      nodes.push_back({names()[a % names().size()], k, 20.0 * dvec3((b - 127.5) / 127.5, (c - 127.5) / 127.5, 0.1), dvec3(0.0), false});
      break;
    case 3: if (!root) node.offset = dvec3(0.0); break;
    case 4: node.offset *= a / 32.0, node.end_site *= b / 32.0; break;
    case 5: {  // remove a chain end
      bool leaf = true;
      for (const Node& n : nodes) leaf = leaf && n.parent != k;
      if (!root && leaf && nodes.size() > 2) {
        nodes.erase(nodes.begin() + k);
        for (Node& n : nodes)
          if (n.parent > k) --n.parent;
      }
      break;
    }
    case 6: {  // move k's subtree under another joint
      const int p = static_cast<int>(a % nodes.size());
      if (!root && !in_subtree(nodes, k, p)) node.parent = p;
      break;
    }
    default: node.moves = !node.moves || root; break;
  }
}

inline std::vector<Node> random_tree(Bytes& in) {
  const int count = 2 + static_cast<int>(in.next() % 63);
  std::vector<Node> nodes = {{"Root", -1, dvec3(0.0, 90.0, 0.0), dvec3(0.0), true}};
  for (int j = 1; j < count; ++j) {
    const int parent = static_cast<int>(in.next() % static_cast<unsigned>(j));
    const unsigned name = in.next();
    nodes.push_back({names()[name % names().size()], parent, (name & 0x80) ? dvec3(0.0) : offset_from(in, 40.0), offset_from(in, 10.0), false});
  }
  return nodes;
}

// The nodes as a skeleton in file (depth-first) order, names made unique.
inline Skeleton skeleton_of(const std::vector<Node>& nodes) {
  std::vector<int> order;
  std::vector<int> stack = {0};
  while (!stack.empty()) {
    const int j = stack.back();
    stack.pop_back();
    order.push_back(j);
    for (int c = static_cast<int>(nodes.size()) - 1; c >= 0; --c)
      if (nodes[static_cast<std::size_t>(c)].parent == j) stack.push_back(c);
  }
  std::vector<int> index(nodes.size(), -1);
  for (std::size_t i = 0; i < order.size(); ++i) index[static_cast<std::size_t>(order[i])] = static_cast<int>(i);
  Skeleton s;
  for (int j : order) {
    const Node& n = nodes[static_cast<std::size_t>(j)];
    Joint joint;
    joint.name = n.name;
    for (int copy = 2; s.find(joint.name) >= 0; ++copy) joint.name = n.name + std::to_string(copy);
    joint.parent = n.parent < 0 ? -1 : index[static_cast<std::size_t>(n.parent)];
    joint.offset = n.offset;
    joint.end_site = n.end_site;
    if (n.moves || n.parent < 0)
      for (Axis a : {Axis::X, Axis::Y, Axis::Z}) joint.channels.push_back({Channel::Kind::Position, a});
    for (Axis a : {Axis::Z, Axis::X, Axis::Y}) joint.channels.push_back({Channel::Kind::Rotation, a});
    s.joints.push_back(joint);
  }
  for (Joint& j : s.joints) j.has_end_site = true;
  for (const Joint& j : s.joints)
    if (j.parent >= 0) s.joints[static_cast<std::size_t>(j.parent)].has_end_site = false;
  return s;
}

// Each joint swings about its own axis; the root walks forward.
inline Clip clip_of(const Skeleton& s, int frames, Bytes& in) {
  Clip clip;
  clip.skeleton = s;
  clip.frame_time = 1.0 / (15.0 + in.next());
  clip.local = Poses(frames, s.size());
  const double speed = in.signed_unit() * 5.0;
  for (int j = 0; j < s.size(); ++j) {
    dvec3 axis(in.signed_unit(), in.signed_unit(), in.signed_unit());
    axis = glm::length(axis) > 1e-3 ? glm::normalize(axis) : dvec3(1.0, 0.0, 0.0);
    const double amplitude = in.next() * 0.7, phase = in.next() * 0.0246;  // degrees, radians
    for (int f = 0; f < frames; ++f) {
      const double angle = amplitude * std::sin(phase + 6.283185307179586 * f / std::max(2, frames));
      clip.local.rotation(f, j) = glm::angleAxis(angle * 3.141592653589793 / 180.0, axis);
      clip.local.position(f, j) = s.joints[static_cast<std::size_t>(j)].offset;
      if (s.joints[static_cast<std::size_t>(j)].parent < 0) clip.local.position(f, j) += dvec3(0.0, 0.0, speed * f);
    }
  }
  return clip;
}

}  // namespace mapping_input

inline bool unit_axis(const dvec3& v) { return finite(v) && std::abs(glm::length(v) - 1.0) < 1e-9; }

inline std::string check_mapping(std::string_view data, const std::shared_ptr<const ModelRig>& model) {
  using namespace mapping_input;
  Bytes in{data};
  const unsigned mode = in.next();
  std::vector<Node> nodes;
  int frames = 0;
  if (mode % 4 != 3) {
    nodes = standing_humanoid();
    frames = 1 + static_cast<int>(in.next() % 24);
    const unsigned changes = in.next() % 12;
    for (unsigned i = 0; i < changes; ++i) mutate(nodes, in);
  } else {
    nodes = random_tree(in);
    frames = 1 + static_cast<int>(in.next() % 24);
  }
  const Clip clip = clip_of(skeleton_of(nodes), frames, in);
  const Skeleton& s = clip.skeleton;
  const int J = s.size();

  std::string problem;
  BodyMapping m;
  try {
    m = map_skeleton(clip);
  } catch (const silk::Error& e) {
    const std::string message = e.what();
    if (message.empty() || message.find('\n') != std::string::npos) return "map_skeleton refused in more than one line";
    return "";
  } catch (const std::exception& e) {
    return std::string("map_skeleton threw ") + typeid(e).name() + " instead of a silk::Error: " + e.what();
  }
  const auto valid = [&](int j) { return j >= 0 && j < J; };
  if (!valid(m.hips) || !valid(m.neck) || !valid(m.head) || m.spine.empty()) return "map_skeleton returned a mapping without hips, spine, neck or head";
  for (int j : m.spine)
    if (!valid(j)) return "map_skeleton returned a spine joint outside the skeleton";
  for (const LimbJoints* l : {&m.left, &m.right}) {
    for (int j : {l->upper_arm, l->forearm, l->hand, l->thigh, l->shin, l->foot})
      if (!valid(j)) return "map_skeleton returned a limb without one of its joints";
    for (int j : {l->clavicle, l->toe})
      if (j != -1 && !valid(j)) return "map_skeleton returned a clavicle or toe outside the skeleton";
  }
  for (const BodyMapping::Part& part : m.parts)
    if (!valid(part.joint) || part.reason.empty()) return "map_skeleton returned a part '" + part.name + "' without a joint or a reason";
  if (!unit_axis(m.up) || !unit_axis(m.forward)) return "map_skeleton returned an up or forward axis that is not a finite unit vector";

  // The mapping's JSON reads back as the same joints.
  const std::string json = mapping_to_json(m, s);
  BodyMapping back;
  if (!returns_or_refuses("mapping_from_json (of mapping_to_json)", "", problem,
                          [&] { back = mapping_from_json(json, "mapping.json", clip); }))
    return problem.empty() ? "the mapping map_skeleton found does not read back from its JSON" : problem;
  const auto joints = [](const BodyMapping& b) {
    std::vector<int> out = {b.hips, b.neck, b.head};
    out.insert(out.end(), b.spine.begin(), b.spine.end());
    for (const LimbJoints* l : {&b.left, &b.right})
      out.insert(out.end(), {l->clavicle, l->upper_arm, l->forearm, l->hand, l->thigh, l->shin, l->foot, l->toe});
    return out;
  };
  if (joints(back) != joints(m) || back.up != m.up) return "the mapping read back from its JSON has other joints or another up axis";

  // Mirroring: a rig or a clear refusal; a mirrored clip of unit rotations, mirrored back to
  // the clip's own global pose.
  MirrorRig mirror;
  bool mirrored = false;
  if (!returns_or_refuses("mirror_rig", "", problem, [&] {
        mirror = mirror_rig({clip}, m);
        mirrored = true;
      }) && !problem.empty())
    return problem;  // a clean refusal goes on to the retargeting
  if (mirrored) {
    Clip once, twice;
    if (!returns_or_refuses("mirror_clip", "", problem, [&] {
          once = mirror_clip(clip, mirror);
          twice = mirror_clip(once, mirror);
        }))
      return problem;
    const Poses g = forward_kinematics(s, clip.local), g2 = forward_kinematics(s, twice.local);
    for (int f = 0; f < frames; ++f)
      for (int j = 0; j < J; ++j) {
        const dquat& q = once.local.rotation(f, j);
        if (!finite(q) || std::abs(glm::length(q) - 1.0) > 1e-6 || !finite(once.local.position(f, j)))
          return "mirror_clip gave a non-finite or non-unit pose at frame " + std::to_string(f) + ", joint " + std::to_string(j);
        const double scale = 1.0 + glm::length(g.position(f, j));
        if (glm::length(g2.position(f, j) - g.position(f, j)) > 1e-6 * scale ||
            std::abs(std::abs(glm::dot(g2.rotation(f, j), g.rotation(f, j))) - 1.0) > 1e-6)
          return "mirroring twice did not give the clip back at frame " + std::to_string(f) + ", joint " + std::to_string(j);
      }
  }

  std::unique_ptr<Retarget> retarget;
  if (!returns_or_refuses("Retarget", "", problem, [&] { retarget = std::make_unique<Retarget>(clip, m, model); }))
    return problem;
  if (!(retarget->scale() > 0.0) || !std::isfinite(retarget->scale())) return "Retarget measured a scale that is not positive and finite";
  const int M = model->skeleton.size();
  Poses model_pose(1, M);
  Poses pose = clip.local;
  for (int f = 0; f < std::min(frames, 3); ++f) {
    const std::size_t at = static_cast<std::size_t>(f) * static_cast<std::size_t>(J);
    retarget->to_model(&clip.local.rotations[at], &clip.local.positions[at], model_pose.rotations.data(), model_pose.positions.data());
    for (int j = 0; j < M; ++j) {
      const dquat& q = model_pose.rotations[static_cast<std::size_t>(j)];
      if (!finite(q) || std::abs(glm::length(q) - 1.0) > 1e-6 || !finite(model_pose.positions[static_cast<std::size_t>(j)]))
        return "to_model gave a non-finite or non-unit pose at frame " + std::to_string(f) + ", model joint " + std::to_string(j);
    }
    retarget->from_model(model_pose.rotations.data(), model_pose.positions.data(), &pose.rotations[at], &pose.positions[at]);
    for (int j = 0; j < J; ++j) {
      const dquat& q = pose.rotations[at + static_cast<std::size_t>(j)];
      if (!finite(q) || std::abs(glm::length(q) - 1.0) > 1e-6 || !finite(pose.positions[at + static_cast<std::size_t>(j)]))
        return "from_model gave a non-finite or non-unit pose at frame " + std::to_string(f) + ", joint " + std::to_string(j);
    }
  }
  return "";
}

// The tiny parity fixture (models/fixtures/tiny.safetensors, a Bandai Namco skeleton), read
// once from `path`; a fixture that does not read is a broken build, not a finding.
inline const std::shared_ptr<const SilkModel>& fixture_model(const std::string& path) {
  static const std::shared_ptr<const SilkModel> model = [&] {
    try {
      return std::make_shared<const SilkModel>(read_model_file(path));
    } catch (const std::exception& e) {
      std::fprintf(stderr, "cannot read the model fixture: %s\n", e.what());
      std::abort();
    }
  }();
  return model;
}

// The body of every harness: run `check` on libFuzzer's input; a broken contract is a crash
// that libFuzzer records, with the sentence that says what broke.
inline int run_harness(const char* harness, std::string (*check)(std::string_view), const std::uint8_t* data,
                       std::size_t size) {
  const std::string problem = check(std::string_view(reinterpret_cast<const char*>(data), size));
  if (!problem.empty()) {
    std::fprintf(stderr, "%s: %s\n", harness, problem.c_str());
    std::abort();
  }
  return 0;
}

}  // namespace silk::fuzz
