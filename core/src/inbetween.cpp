#include "silk/inbetween.hpp"

#include <algorithm>
#include <cctype>

#include "silk/baselines.hpp"
#include "silk/error.hpp"
#include "silk/model_io.hpp"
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

// The window of one gap: C context frames, the gap, the target and the frame after it.
Poses gap_window(const Poses& filled, const Poses& input, const Gap& gap, int context) {
  const WindowShape shape{context, gap.length()};
  Poses w(shape.frames(), filled.joints);
  auto copy = [&](const Poses& from, int src, int dst) {
    for (int j = 0; j < w.joints; ++j) {
      w.rotation(dst, j) = from.rotation(src, j);
      w.position(dst, j) = from.position(src, j);
    }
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
    for (int j = 0; j < out.joints; ++j) {
      out.rotation(f, j) = w.rotation(context + i, j);
      out.position(f, j) = w.position(context + i, j);
    }
    result.filled[static_cast<std::size_t>(f)] = true;
  }
}

void check_keys(const Clip& clip, const std::vector<int>& keys) {
  if (!keys.empty() && (keys.front() < 0 || keys.back() >= clip.frames()))
    throw Error("keys lie outside the clip's " + std::to_string(clip.frames()) + " frames");
  for (std::size_t i = 1; i < keys.size(); ++i)
    if (keys[i] <= keys[i - 1]) throw Error("keys must increase");
}

void check_model_inbetweens(const SilkModel& model, int max_gap) {
  if (model.velocity_mode == VelocityMode::Paper)
    throw Error(model.source + " uses the paper's velocities, which read the first missing frame: it can be "
                "evaluated on recorded motion but cannot in-between new keys (use a causal model)");
  if (max_gap < 1) throw Error("the longest gap to fill must be at least one frame");
}

InbetweenResult empty_result(const Clip& clip, const std::vector<int>& keys) {
  return {clip, find_gaps(keys), std::vector<bool>(static_cast<std::size_t>(clip.frames()), false)};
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

std::vector<Gap> find_gaps(const std::vector<int>& keys) {
  std::vector<Gap> gaps;
  for (std::size_t i = 1; i < keys.size(); ++i)
    if (keys[i] - keys[i - 1] > 1) gaps.push_back({keys[i - 1], keys[i]});
  return gaps;
}

struct Inbetweener::Network {
  Transformer transformer;
  std::vector<float> prediction;
};

Inbetweener::Inbetweener(const InbetweenOptions& options) : options_(options) {
  if (options.method != InbetweenMethod::Silk) return;
  const SilkModel* model = options.model;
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
  if (options_.method == InbetweenMethod::Silk) {
    InbetweenSteps steps(*options_.model, clip, keys, options_.max_gap, options_.ik);
    std::vector<float>& prediction = network_->prediction;
    while (!steps.done()) {
      prediction.resize(static_cast<std::size_t>(steps.token_count() * options_.model->network.d_out));
      network_->transformer.forward(steps.tokens().data(), steps.token_count(), prediction.data());
      steps.apply(prediction.data());
    }
    return steps.take_result();
  }

  check_keys(clip, keys);
  InbetweenResult result = empty_result(clip, keys);
  SkeletonProfile profile;
  try {
    profile = match_profile(clip.skeleton);
  } catch (const Error&) {
    profile.hip = 0;  // no legs found: the baselines only need the joint that carries the motion
  }
  const int context = 10;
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

InbetweenSteps::InbetweenSteps(const SilkModel& model, const Clip& clip, const std::vector<int>& keys, int max_gap,
                               IkMode ik)
    : model_(model), input_(clip), ik_(ik) {
  check_model_inbetweens(model, max_gap);
  check_keys(clip, keys);
  check_skeleton_fits(model, clip.skeleton, "the clip");
  profile_ = model.profile();
  if (ik_ != IkMode::Off) rig_ = ik_rig(clip.skeleton, profile_);
  result_ = empty_result(clip, keys);
  for (const Gap& g : result_.gaps)
    if (g.length() > max_gap)
      throw Error("the gap between keys " + std::to_string(g.start_key) + " and " + std::to_string(g.target) + " is " +
                  std::to_string(g.length()) + " frames; SILK fills at most " + std::to_string(max_gap) +
                  " (it was trained on up to 30): add a key inside it");
  prepare();
}

int InbetweenSteps::token_count() const {
  return done() ? 0 : WindowShape{model_.context, result_.gaps[next_].length()}.tokens();
}

void InbetweenSteps::prepare() {
  tokens_.clear();
  if (done()) return;
  const Gap& gap = result_.gaps[next_];
  const WindowShape shape{model_.context, gap.length()};
  window_ = gap_window(result_.clip.local, input_.local, gap, model_.context);
  tokens_ = model_input(window_, input_.skeleton, profile_, shape, model_.velocity_mode, model_.stats);
}

void InbetweenSteps::apply(const float* output_rows) {
  if (done()) throw Error("every gap is filled already");
  const Gap& gap = result_.gaps[next_];
  const WindowShape shape{model_.context, gap.length()};
  apply_model_output(window_, input_.skeleton, profile_, shape, output_rows, model_.stats, model_.output_mode,
                     ik_ == IkMode::Off ? nullptr : &predicted_);
  if (ik_ != IkMode::Off) apply_ik(window_, input_.skeleton, rig_, shape.context, shape.target(), predicted_, ik_);
  take_gap(window_, gap, model_.context, result_);
  ++next_;
  prepare();
}

InbetweenResult inbetween(const Clip& clip, const std::vector<int>& keys, const InbetweenOptions& options) {
  return Inbetweener(options).run(clip, keys);
}

}  // namespace silk
