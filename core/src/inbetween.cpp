#include "silk/inbetween.hpp"

#include <algorithm>
#include <cctype>
#include <climits>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <utility>

#include "common.hpp"
#include "silk/baselines.hpp"
#include "silk/error.hpp"
#include "silk/kinematics.hpp"
#include "silk/model_io.hpp"
#include "silk/plan.hpp"
#include "silk/profile.hpp"
#include "silk/transformer.hpp"

namespace silk {
namespace {

// The user's keys as a message shows them: control bytes as '?' (a message is one line a
// person reads), and cut short when long.
std::string shown(const std::string& text) {
  std::string out = text.substr(0, 80);
  for (char& c : out)
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) c = '?';
  return text.size() > 80 ? out + "..." : out;
}

int parse_frame(const std::string& item, const std::string& text) {
  if (item.empty() || item.size() > 9 || !std::all_of(item.begin(), item.end(), [](unsigned char c) { return std::isdigit(c); }))
    throw Error("keys '" + shown(text) + "': expected a frame number, found '" + shown(item) + "'");
  return std::stoi(item);
}

// The window of one gap (a, b) of a clip of the model's skeleton and rate:
//   context  the C frames a − C + 1 .. a of the clip as filled so far (C = the model's
//            context, 10). Before the clip's first frame there is nothing: those context
//            frames repeat frame 0, as if the character had stood still before the clip began.
//   gap      the b − a − 1 frames to fill (the input's, overwritten by the network's);
//   target   key b;
//   after    frame b + 1 of the input clip (it gives the target's velocity; the input's frame,
//            even when it lies in the next gap); past the clip's end, key b again.
Poses gap_window(const Poses& filled, const Poses& input, const Gap& gap, int context) {
  const WindowShape shape{context, gap.length()};
  Poses w(shape.frames(), filled.joints);
  auto copy = [&](const Poses& from, int src, int dst) {
    std::copy_n(&from.rotation(src, 0), w.joints, &w.rotation(dst, 0));
    std::copy_n(&from.position(src, 0), w.joints, &w.position(dst, 0));
  };
  for (int i = 0; i < context; ++i) copy(filled, std::max(0, gap.start_key - context + 1 + i), i);
  for (int i = 0; i < gap.length(); ++i) copy(input, gap.start_key + 1 + i, context + i);  // overwritten
  copy(filled, gap.target, shape.target());
  copy(input, std::min(gap.target + 1, input.frames - 1), shape.target() + 1);
  return w;
}

// Writes the gap's frames of the window `w` into the result and marks them filled.
void take_gap(const Poses& w, const Gap& gap, int context, InbetweenResult& result) {
  Poses& out = result.clip.local;
  for (int i = 0; i < gap.length(); ++i) {
    const int f = gap.start_key + 1 + i;
    std::copy_n(&w.rotation(context + i, 0), out.joints, &out.rotation(f, 0));
    std::copy_n(&w.position(context + i, 0), out.joints, &out.position(f, 0));
    result.filled[static_cast<std::size_t>(f)] = true;
  }
}

void check_model_inbetweens(const SilkModel& model, int max_gap) {
  if (model.velocity_mode == VelocityMode::Paper)
    throw Error(model.source + " uses the paper's velocities, which read the first missing frame: it can be "
                "evaluated on recorded motion but cannot in-between new keys (use a causal model)");
  if (max_gap < 1) throw Error("the longest gap to fill must be at least one frame");
}

InbetweenResult empty_result(const Clip& clip, const std::vector<int>& keys) {
  return {clip, find_gaps(keys), std::vector<bool>(static_cast<std::size_t>(clip.frames()), false), {}, {}};
}

// The clip's local pose at a fractional frame (clamped to the clip): slerp of every joint's
// rotation and lerp of its position between the two frames around it.
void sample_pose(const Poses& local, double frame, dquat* r, dvec3* p) {
  const double t = std::clamp(frame, 0.0, double(local.frames - 1));
  const int k = std::min(static_cast<int>(std::floor(t)), local.frames - 1);
  const int k2 = std::min(k + 1, local.frames - 1);
  const double w = t - k;
  for (int j = 0; j < local.joints; ++j) {
    // A key read exactly: the frame after it may lie in a gap not filled yet.
    if (w == 0.0) {
      r[j] = local.rotation(k, j), p[j] = local.position(k, j);
      continue;
    }
    r[j] = slerp_shorter_arc(local.rotation(k, j), local.rotation(k2, j), w);
    p[j] = local.position(k, j) + w * (local.position(k2, j) - local.position(k, j));
  }
}

// Model frames per clip frame.
double model_rate(const Clip& clip) { return clip.frame_time * kModelFps; }

// What every SILK run checks before it measures the clip, so that bad keys are named first.
void check_run(const SilkModel& model, const Clip& clip, const std::vector<int>& keys, int max_gap) {
  check_model_inbetweens(model, max_gap);
  check_keys(keys, clip.frames());
  if (!usable_frame_time(clip.frame_time)) throw Error(unusable_frame_time(clip.frame_time));
}

template <typename T>
bool same_bits(const T* a, const T* b, std::size_t n) {
  return n == 0 || std::memcmp(a, b, n * sizeof(T)) == 0;
}

// True when a run cannot tell the clips apart: the same skeleton, frame time and poses, bit for
// bit (a blanked frame's NaN matches itself, -0 does not match 0).
bool same_clip(const Clip& a, const Clip& b) {
  if (!same_bits(&a.frame_time, &b.frame_time, 1) || a.local.frames != b.local.frames ||
      a.local.joints != b.local.joints || a.skeleton.size() != b.skeleton.size())
    return false;
  for (std::size_t j = 0; j < a.skeleton.joints.size(); ++j) {
    const Joint &x = a.skeleton.joints[j], &y = b.skeleton.joints[j];
    if (x.name != y.name || x.parent != y.parent || x.channels != y.channels || x.has_end_site != y.has_end_site ||
        !same_bits(&x.offset, &y.offset, 1) || !same_bits(&x.end_site, &y.end_site, 1))
      return false;
  }
  return same_bits(a.local.rotations.data(), b.local.rotations.data(), a.local.rotations.size()) &&
         same_bits(a.local.positions.data(), b.local.positions.data(), a.local.positions.size());
}

// The IK's rig of a clip that fits the model directly: the mapping found on the poses of every
// frame the clip gives (the benchmark blanks its gaps: those are skipped), whose feet stand on
// the ground somewhere, and the feet's standing heights measured there.
IkRig direct_ik_rig(const Clip& clip) {
  std::vector<int> known_frames;
  for (int f = 0; f < clip.frames(); ++f) {
    bool finite = true;
    for (int j = 0; j < clip.local.joints && finite; ++j) {
      const dquat& q = clip.local.rotation(f, j);
      const dvec3& p = clip.local.position(f, j);
      finite = std::isfinite(q.w + q.x + q.y + q.z + p.x + p.y + p.z);
    }
    if (finite) known_frames.push_back(f);
  }
  Clip known{clip.skeleton, clip.frame_time, Poses(static_cast<int>(known_frames.size()), clip.local.joints)};
  for (std::size_t k = 0; k < known_frames.size(); ++k)
    for (int j = 0; j < clip.local.joints; ++j) {
      known.local.rotation(static_cast<int>(k), j) = clip.local.rotation(known_frames[k], j);
      known.local.position(static_cast<int>(k), j) = clip.local.position(known_frames[k], j);
    }
  const Poses global = sampled_global(known, 512);
  BodyMapping own;
  try {
    own = map_skeleton(known.skeleton, global);
  } catch (const Error& e) {  // the model's skeleton, in poses no body takes
    throw Error(std::string("SILK cannot run on this clip's skeleton: ") + e.what() +
                " (interpolation and zero velocity still work)");
  }
  return ik_rig(clip.skeleton, own, global);
}

// The mirror of the model's skeleton, measured on its reference poses: the one its trainer
// mirrored the training takes with (the same skeleton, measured on their motion).
std::shared_ptr<const MirrorRig> model_mirror(const ModelRig& rig) {
  const Clip poses{rig.skeleton, 1.0 / kModelFps, global_to_local(rig.skeleton, rig.poses)};
  return std::make_shared<const MirrorRig>(mirror_rig({poses}, rig.mapping));
}

}  // namespace

std::string to_string(InbetweenMethod method) {
  switch (method) {
    case InbetweenMethod::Silk: return "silk";
    case InbetweenMethod::Interp: return "interp";
    case InbetweenMethod::Zero: return "zero";
  }
  return "?";
}

InbetweenMethod parse_inbetween_method(const std::string& text) {
  for (InbetweenMethod m : {InbetweenMethod::Silk, InbetweenMethod::Interp, InbetweenMethod::Zero})
    if (text == to_string(m)) return m;
  throw Error("unknown method '" + text + "': expected silk, interp or zero");
}

std::vector<int> parse_keys(const std::string& text, int frames) {
  std::vector<int> keys;
  std::size_t begin = 0;
  while (begin <= text.size()) {
    const std::size_t comma = std::min(text.find(',', begin), text.size());
    std::string item = text.substr(begin, comma - begin);
    item.erase(std::remove_if(item.begin(), item.end(), [](unsigned char c) { return std::isspace(c); }), item.end());
    const std::size_t dash = item.find('-');
    const int first = parse_frame(item.substr(0, dash), text);
    const int last = dash == std::string::npos ? first : parse_frame(item.substr(dash + 1), text);
    if (last < first) throw Error("keys '" + shown(text) + "': the range '" + shown(item) + "' runs backwards");
    if (last >= frames)
      throw Error("keys '" + shown(text) + "': frame " + std::to_string(last) + " is past the clip's last frame (" +
                  std::to_string(frames - 1) + ")");
    if (!keys.empty() && first <= keys.back())
      throw Error("keys '" + shown(text) + "': '" + shown(item) + "' does not come after frame " + std::to_string(keys.back()) +
                  " (keys must increase)");
    for (int k = first; k <= last; ++k) keys.push_back(k);
    begin = comma + 1;
  }
  if (keys.size() < 2) throw Error("keys '" + shown(text) + "': at least two keys are needed for a gap");
  return keys;
}

void check_keys(const std::vector<int>& keys, int frames) {
  if (!keys.empty() && (keys.front() < 0 || keys.back() >= frames))
    throw Error("keys lie outside the clip's " + std::to_string(frames) + " frames");
  for (std::size_t i = 1; i < keys.size(); ++i)
    if (keys[i] <= keys[i - 1]) throw Error("keys must increase");
}

int model_gap_length(const Gap& gap, double frame_time) {
  // In doubles, saturating: a long gap at a long frame time passes an int (and wasm's 32-bit
  // long), and then no limit takes it.
  const double frames = std::round(double(gap.target - gap.start_key) * (frame_time * kModelFps)) - 1.0;
  if (!(frames < double(INT_MAX))) return INT_MAX;
  return frames > 0.0 ? static_cast<int>(frames) : 0;
}

std::vector<Gap> find_gaps(const std::vector<int>& keys) {
  std::vector<Gap> gaps;
  for (std::size_t i = 1; i < keys.size(); ++i)
    if (keys[i] - keys[i - 1] > 1) gaps.push_back({keys[i - 1], keys[i]});
  return gaps;
}

// The network and its buffers, made once for the longest gap allowed, so that a run allocates
// nothing for them (an animator moving keys re-in-betweens many times).
struct Inbetweener::Network {
  Transformer transformer;
  std::vector<float> prediction;
};

struct Inbetweener::Measured {
  Clip clip;
  std::shared_ptr<const Retarget> given;  // the run's retargeting argument
  InbetweenSteps::Setup setup;
};

Inbetweener::Inbetweener(const InbetweenOptions& options) : options_(options) {
  if (options.method != InbetweenMethod::Silk) return;
  const SilkModel* model = options.model.get();
  if (!model) throw Error("the silk method needs a model file");
  check_model_inbetweens(*model, options.max_gap);
  network_ = std::make_unique<Network>(
      Network{Transformer(model->network, model->tensors, WindowShape{model->context, options.max_gap}.tokens()), {}});
  network_->transformer.set_threads(options.threads);
}

Inbetweener::~Inbetweener() = default;
Inbetweener::Inbetweener(Inbetweener&&) noexcept = default;
Inbetweener& Inbetweener::operator=(Inbetweener&&) noexcept = default;

InbetweenResult Inbetweener::run(const Clip& clip, const std::vector<int>& keys) {
  return run(clip, keys, options_.mapping, options_.retarget);
}

InbetweenResult Inbetweener::run(const Clip& clip, const std::vector<int>& keys, const BodyMapping* mapping,
                                 std::shared_ptr<const Retarget> retarget) {
  if (options_.method == InbetweenMethod::Silk) {
    const SilkModel& model = *options_.model;
    check_run(model, clip, keys, options_.max_gap);
    // A clip the last run measured is not measured again. A mapping given may have changed
    // behind its pointer, so a run given one measures its clip each time.
    const bool measured = !mapping && measured_ && measured_->given == retarget && same_clip(measured_->clip, clip);
    InbetweenSteps::Setup setup =
        measured ? measured_->setup : InbetweenSteps::measure(model, clip, options_, mapping, retarget);
    if (!measured && !mapping) measured_ = std::make_unique<Measured>(Measured{clip, retarget, setup});
    InbetweenSteps steps(model, clip, keys, options_, std::move(setup));
    std::vector<float>& prediction = network_->prediction;
    while (!steps.done()) {
      prediction.resize(static_cast<std::size_t>(steps.token_count() * options_.model->network.d_out));
      network_->transformer.forward(steps.tokens().data(), steps.token_count(), prediction.data());
      steps.apply(prediction.data());
    }
    return steps.take_result();
  }

  check_keys(keys, clip.frames());
  InbetweenResult result = empty_result(clip, keys);
  SkeletonProfile profile;
  try {
    profile = match_profile(clip.skeleton);
  } catch (const Error&) {
    profile.hip = 0;  // no legs found: the baselines only need the joint that carries the motion
  }
  const int context = WindowShape{}.context;  // the model's, without a model
  for (const Gap& gap : result.gaps) {
    const WindowShape shape{context, gap.length()};
    Poses w = gap_window(result.clip.local, clip.local, gap, context);
    if (options_.method == InbetweenMethod::Interp)
      fill_interpolation(w, profile.hip, context - 1, shape.target());
    else
      fill_zero_velocity(w, profile.hip, context - 1, shape.target());
    take_gap(w, gap, context, result);
  }
  return result;
}

bool fits_directly(const SilkModel& model, const Clip& clip) {
  if (std::abs(model_rate(clip) - 1.0) > 1e-3) return false;
  try {
    check_skeleton_fits(model, clip.skeleton, "the clip");
  } catch (const Error&) {
    return false;
  }
  // The model's names are not enough: its bones must also lie as the model's do (the same
  // zero pose and units; actors' proportions differ within a few tens of percent), and the
  // body must stand up along +Y (a Z-up world turns only the root).
  const Skeleton& s = clip.skeleton;
  for (int j = 0; j < s.size(); ++j) {
    if (s.joints[j].parent < 0 || j == model.hip) continue;  // placed by the motion
    bool has_position = false;
    for (const Channel& c : s.joints[j].channels) has_position = has_position || c.kind == Channel::Kind::Position;
    const dvec3 own = has_position ? clip.local.position(0, j) : s.joints[j].offset;
    const dvec3 theirs = model.offsets[static_cast<std::size_t>(j)];
    const double lo = glm::length(own), lt = glm::length(theirs);
    if (lo < 1e-6 && lt < 1e-6) continue;
    if (!(lo > 0.7 * lt && lo < 1.4 * lt)) return false;
    if (glm::dot(own, theirs) < std::cos(10.0 * 3.14159265358979 / 180.0) * lo * lt) return false;
  }
  // Up: from the hips to their child that carries the most joints (the spine).
  int spine = -1, most = 0;
  for (int c = 0; c < s.size(); ++c) {
    if (s.joints[c].parent != model.hip) continue;
    int n = 0;
    for (int d = c; d < s.size(); ++d) n += s.is_ancestor(c, d) ? 1 : 0;
    if (n > most) most = n, spine = c;
  }
  if (spine >= 0 && clip.frames() > 0) {  // the first frame: a key (the rest may be a blank gap)
    const Poses g = forward_kinematics(s, clip.local.slice(0, 1));
    const dvec3 up = g.position(0, spine) - g.position(0, model.hip);
    if (!(up.y > std::cos(45.0 * 3.14159265358979 / 180.0) * glm::length(up))) return false;
  }
  return true;
}

std::shared_ptr<const Retarget> retarget_for(const SilkModel& model, const Clip& clip, const BodyMapping* mapping) {
  BodyMapping found;
  if (!mapping) {
    try {
      found = map_skeleton(clip);
    } catch (const Error& e) {
      throw Error(std::string("SILK cannot run on this clip's skeleton: ") + e.what() +
                  " (interpolation and zero velocity still work)");
    }
  }
  return std::make_shared<const Retarget>(clip, mapping ? *mapping : found, std::make_shared<const ModelRig>(model_rig(model)));
}

InbetweenSteps::Setup InbetweenSteps::measure(const SilkModel& model, const Clip& clip, const InbetweenOptions& options,
                                              const BodyMapping* mapping, std::shared_ptr<const Retarget> retarget) {
  if (retarget && (retarget->clip_skeleton().names() != clip.skeleton.names() ||
                   retarget->clip_skeleton().parents() != clip.skeleton.parents()))
    throw Error("the retargeting given was prepared for another skeleton than the clip's");
  if (!retarget && (mapping || !fits_directly(model, clip))) retarget = retarget_for(model, clip, mapping);
  // The IK's limbs and feet from the mapping, the feet's standing heights measured on the
  // clip (on the model's skeleton, on the clip's samples, when it is retargeted there).
  Setup setup{std::move(retarget), {}, model.floor_height(), nullptr};
  if (options.mirror) {
    try {
      setup.mirror = setup.retarget ? model_mirror(setup.retarget->model()) : model_mirror(model_rig(model));
    } catch (const Error&) {
      // A model of an asymmetric rig (a trainer's choice, not the user's clip) has no mirror:
      // its in-betweens are its one pass, as with mirror averaging off.
    }
  }
  if (options.ik != IkMode::Off)
    setup.rig = setup.retarget ? ik_rig(setup.retarget->model().skeleton, setup.retarget->model().mapping,
                                        setup.retarget->model_samples())
                               : direct_ik_rig(clip);
  return setup;
}

InbetweenSteps::InbetweenSteps(const SilkModel& model, const Clip& clip, const std::vector<int>& keys,
                               const InbetweenOptions& options)
    : InbetweenSteps(model, clip, keys, options, [&] {
        check_run(model, clip, keys, options.max_gap);  // bad keys are named before the clip is measured
        return measure(model, clip, options, options.mapping, options.retarget);
      }()) {}

InbetweenSteps::InbetweenSteps(const SilkModel& model, const Clip& clip, const std::vector<int>& keys,
                               const InbetweenOptions& options, Setup setup)
    : model_(model), input_(clip), retarget_(std::move(setup.retarget)), ik_(options.ik), rig_(std::move(setup.rig)),
      mirror_(std::move(setup.mirror)) {
  const int max_gap = options.max_gap;
  profile_ = model.profile();
  floor_ = setup.floor;
  result_ = empty_result(clip, keys);
  const double rate = model_rate(clip);
  if (retarget_) {
    char line[160];
    std::snprintf(line, sizeof line, "retargeted onto the model's skeleton (scale %.3g)%s", retarget_->scale(),
                  std::abs(rate - 1.0) > 1e-3 ? "" : ", at 30 fps");
    result_.retargeting = line;
    if (std::abs(rate - 1.0) > 1e-3) {
      std::snprintf(line, sizeof line, ", resampled from %.4g fps to 30", 1.0 / clip.frame_time);
      result_.retargeting += line;
    }
  }
  std::vector<Gap> gaps;
  for (const Gap& g : result_.gaps) {
    if (model_gap_length(g, clip.frame_time) <= max_gap) {
      gaps.push_back(g);
    } else if (options.skip_long_gaps) {
      result_.skipped.push_back(g);  // its frames stay the clip's
    } else {
      const int longest = clip_limits(clip.frame_time, model.context, max_gap).max_gap;
      char limit[240];
      if (longest > 0)
        std::snprintf(limit, sizeof limit, "SILK fills at most %d model frames (%.3g s, %d frames of this clip; it was trained on up to 30): add a key inside it",
                      max_gap, max_gap / 30.0, longest);
      else  // frames further apart than the longest gap: no gap of this clip can be filled
        std::snprintf(limit, sizeof limit, "SILK fills at most %d model frames (%.3g s), less than one frame of this clip (%g s apart)",
                      max_gap, max_gap / 30.0, clip.frame_time);
      throw Error("the gap between keys " + std::to_string(g.start_key) + " and " + std::to_string(g.target) + " is " +
                  std::to_string(g.length()) + " frames; " + limit);
    }
  }
  result_.gaps = std::move(gaps);
  prepare();
}

InbetweenSteps::~InbetweenSteps() = default;

int InbetweenSteps::token_count() const {
  if (done()) return 0;
  return WindowShape{model_.context, retarget_ ? missing_ : result_.gaps[next_].length()}.tokens();
}

void InbetweenSteps::prepare() {
  tokens_.clear();
  if (done()) return;
  const Gap& gap = result_.gaps[next_];
  if (!retarget_) {
    const WindowShape shape{model_.context, gap.length()};
    window_ = gap_window(result_.clip.local, input_.local, gap, model_.context);
    window_tokens(input_.skeleton, shape);
    prepare_mirrored(input_.skeleton, shape);
    return;
  }
  // The window on the model's time (docs/retargeting.md, "Frame rates"): key a and key b on
  // model frames C − 1 and C + M, the context and the frame after the target one model frame
  // apart, each sampled from the clip and retargeted onto the model's skeleton.
  const int C = model_.context;
  const double span = gap.target - gap.start_key;
  missing_ = model_gap_length(gap, input_.frame_time);
  step_ = span / (missing_ + 1);
  const WindowShape shape{C, missing_};
  const Skeleton& ms = retarget_->model().skeleton;
  window_ = Poses(shape.frames(), ms.size());
  const int J = input_.skeleton.size();
  std::vector<dquat> r(static_cast<std::size_t>(J));
  std::vector<dvec3> p(static_cast<std::size_t>(J));
  const auto put = [&](const Poses& from, double frame, int row) {
    sample_pose(from, frame, r.data(), p.data());
    retarget_->to_model(r.data(), p.data(), &window_.rotation(row, 0), &window_.position(row, 0));
  };
  for (int i = 0; i < C; ++i) put(result_.clip.local, gap.start_key - (C - 1 - i) * step_, i);
  for (int i = 0; i < missing_; ++i) put(result_.clip.local, gap.start_key, C + i);  // overwritten
  put(result_.clip.local, gap.target, shape.target());
  put(input_.local, gap.target + step_, shape.target() + 1);
  make_rotations_continuous(window_);
  window_tokens(ms, shape);
  prepare_mirrored(ms, shape);
}

void InbetweenSteps::prepare_mirrored(const Skeleton& skeleton, const WindowShape& shape) {
  mirrored_pass_ = false;
  if (!mirror_) return;
  mirrored_ = mirror_poses(skeleton, window_, *mirror_);
  mirrored_tokens_ = model_input(mirrored_, skeleton, profile_, shape, model_.velocity_mode, model_.stats, &mirrored_features_);
}

// The hip carries the body; the joints above it (Bandai Namco's static joint_Root) stay where
// the training motion always has them, on the floor. So the hip alone moves, straight down in
// the world (the network's world is +Y up on both paths): its local position by the lift as
// its parent sees it. The known frames get their own positions back to the bit; the gap is
// raised by the lift, through the ancestors' rotations the network gave it.
namespace {
dvec3 lift_seen_by_hip(const Poses& window, const Skeleton& skeleton, int hip, int frame, double lift) {
  dquat above{1, 0, 0, 0};
  for (int a = skeleton.joints[hip].parent; a >= 0; a = skeleton.joints[a].parent) above = window.rotation(frame, a) * above;
  return glm::inverse(above) * dvec3(0.0, lift, 0.0);
}
}  // namespace

void InbetweenSteps::window_tokens(const Skeleton& skeleton, const WindowShape& shape) {
  tokens_ = model_input(window_, skeleton, profile_, shape, model_.velocity_mode, model_.stats, &features_);
  lower_window(skeleton, shape);
  if (lift_ != 0.0) tokens_ = model_input(window_, skeleton, profile_, shape, model_.velocity_mode, model_.stats, &features_);
}

void InbetweenSteps::lower_window(const Skeleton& skeleton, const WindowShape& shape) {
  lift_ = window_lift(features_, skeleton, profile_, shape, floor_);  // the same as of window_, without its FK
  if (lift_ == 0.0) return;
  const int hip = profile_.hip;
  hip_position_.resize(static_cast<std::size_t>(window_.frames));
  for (int f = 0; f < window_.frames; ++f) {
    hip_position_[static_cast<std::size_t>(f)] = window_.position(f, hip);
    window_.position(f, hip) -= lift_seen_by_hip(window_, skeleton, hip, f, lift_);
  }
}

void InbetweenSteps::raise_window(const Skeleton& skeleton, const WindowShape& shape) {
  if (lift_ == 0.0) return;
  const int hip = profile_.hip;
  for (int f = 0; f < window_.frames; ++f) {
    if (f >= shape.context && f < shape.target()) window_.position(f, hip) += lift_seen_by_hip(window_, skeleton, hip, f, lift_);
    else window_.position(f, hip) = hip_position_[static_cast<std::size_t>(f)];
  }
}

void InbetweenSteps::apply(const float* output_rows) {
  if (done()) throw Error("every gap is filled already");
  const Gap& gap = result_.gaps[next_];
  const WindowShape shape{model_.context, retarget_ ? missing_ : gap.length()};
  const Skeleton& skeleton = retarget_ ? retarget_->model().skeleton : input_.skeleton;
  std::vector<dvec3>* predicted = ik_ == IkMode::Off ? nullptr : &predicted_;
  if (mirror_ && !mirrored_pass_) {  // the gap's second pass is the mirrored window's
    first_output_.assign(output_rows, output_rows + static_cast<std::size_t>(token_count()) * model_.network.d_out);
    tokens_.swap(mirrored_tokens_);
    mirrored_pass_ = true;
    return;
  }
  if (mirror_)
    apply_mirrored_model_output(window_, mirrored_, skeleton, profile_, shape, first_output_.data(), output_rows,
                                model_.stats, model_.output_mode, *mirror_, features_, mirrored_features_, predicted);
  else
    apply_model_output(window_, skeleton, profile_, shape, output_rows, model_.stats, model_.output_mode, predicted,
                       &features_);
  if (ik_ != IkMode::Off) apply_ik(window_, skeleton, rig_, shape.context, shape.target(), predicted_, ik_);
  raise_window(skeleton, shape);
  if (retarget_) take_retargeted_gap();
  else take_gap(window_, gap, model_.context, result_);
  ++next_;
  prepare();
}

void InbetweenSteps::take_retargeted_gap() {
  const Gap& gap = result_.gaps[next_];
  Poses& out = result_.clip.local;
  const int J = out.joints, MJ = window_.joints, C = model_.context, span = gap.target - gap.start_key;
  std::vector<dquat> mr(static_cast<std::size_t>(MJ));
  std::vector<dvec3> mp(static_cast<std::size_t>(MJ));
  // The clip's pose `t` clip frames after the start key, into r and p (which hold a pose of the
  // clip's skeleton): the model's pose at that time, taken back from the interpolation baseline between the keys, the pose from_model starts
  // from (what the mapping does not cover keeps it, or its share of the model's turn beyond it).
  // `t` clip frames after the start key lies between model frames C − 1 + k and C + k, at w.
  const auto model_time = [&](double t) {
    const double u = t / step_;
    const int k = std::min(static_cast<int>(std::floor(u)), missing_);
    return std::pair<int, double>{k, u - k};
  };
  const auto clip_pose = [&](double t, dquat* r, dvec3* p) {
    const auto [k, w] = model_time(t);
    for (int j = 0; j < MJ; ++j) {
      mr[j] = slerp_shorter_arc(window_.rotation(C - 1 + k, j), window_.rotation(C + k, j), w);
      mp[j] = window_.position(C - 1 + k, j) + w * (window_.position(C + k, j) - window_.position(C - 1 + k, j));
    }
    const double wf = t / double(span);
    for (int j = 0; j < J; ++j) {
      if (retarget_->reads_start(j))
        r[j] = slerp_shorter_arc(out.rotation(gap.start_key, j), out.rotation(gap.target, j), wf);
      p[j] = out.position(gap.start_key, j) + wf * (out.position(gap.target, j) - out.position(gap.start_key, j));
    }
    retarget_->from_model(mr.data(), mp.data(), r, p);
  };
  if (step_ <= 1.0) {  // no more clip frames than model frames: each is taken back itself
    for (int f = gap.start_key + 1; f < gap.target; ++f) clip_pose(f - gap.start_key, &out.rotation(f, 0), &out.position(f, 0));
  } else {
    // A clip faster than 30 fps: the way back once per model frame (31 for a 30-frame gap, where
    // a 120 fps clip has 120 frames), and the clip's frames between them on a Catmull-Rom
    // spline. Slerp would leave a kink at every model frame: a step in velocity every 4 frames
    // at 120 fps (docs/retargeting.md, "Frame rates"). The keys are model frames C − 1 and
    // C + M, the clip's own; the spline's ends read the clip a model frame before the start key
    // and after the target, so the in-between leaves each key at the clip's own rate.
    Poses back(missing_ + 4, J);  // row k + 1: model frame C − 1 + k
    sample_pose(out, gap.start_key - step_, &back.rotation(0, 0), &back.position(0, 0));
    sample_pose(input_.local, gap.target + step_, &back.rotation(missing_ + 3, 0), &back.position(missing_ + 3, 0));
    for (int j = 0; j < J; ++j) {
      back.rotation(1, j) = out.rotation(gap.start_key, j), back.position(1, j) = out.position(gap.start_key, j);
      back.rotation(missing_ + 2, j) = out.rotation(gap.target, j), back.position(missing_ + 2, j) = out.position(gap.target, j);
    }
    for (int k = 1; k <= missing_; ++k) {
      std::copy_n(&back.rotation(1, 0), J, &back.rotation(k + 1, 0));
      clip_pose(k * step_, &back.rotation(k + 1, 0), &back.position(k + 1, 0));
    }
    for (int f = gap.start_key + 1; f < gap.target; ++f) {
      const auto [k, w] = model_time(f - gap.start_key);
      for (int j = 0; j < J; ++j) {
        out.rotation(f, j) = catmull_rom(back.rotation(k, j), back.rotation(k + 1, j), back.rotation(k + 2, j),
                                         back.rotation(k + 3, j), w);
        out.position(f, j) = catmull_rom(back.position(k, j), back.position(k + 1, j), back.position(k + 2, j),
                                         back.position(k + 3, j), w);
      }
    }
  }
  for (int f = gap.start_key + 1; f < gap.target; ++f) result_.filled[static_cast<std::size_t>(f)] = true;
  for (int j = 0; j < J; ++j)
    make_continuous(&out.rotation(gap.start_key + 1, j), gap.length(), J, out.rotation(gap.start_key, j));
}

InbetweenResult inbetween(const Clip& clip, const std::vector<int>& keys, const InbetweenOptions& options) {
  return Inbetweener(options).run(clip, keys);
}

}  // namespace silk
