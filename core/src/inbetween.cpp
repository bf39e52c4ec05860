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

int parse_frame(const std::string& item, const std::string& text) {
  if (item.empty() || item.size() > 9 || !std::all_of(item.begin(), item.end(), [](unsigned char c) { return std::isdigit(c); }))
    throw Error("keys '" + text + "': expected a frame number, found '" + item + "'");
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
    if (last < first) throw Error("keys '" + text + "': the range '" + item + "' runs backwards");
    if (last >= frames)
      throw Error("keys '" + text + "': frame " + std::to_string(last) + " is past the clip's last frame (" +
                  std::to_string(frames - 1) + ")");
    if (!keys.empty() && first <= keys.back())
      throw Error("keys '" + text + "': '" + item + "' does not come after frame " + std::to_string(keys.back()) +
                  " (keys must increase)");
    for (int k = first; k <= last; ++k) keys.push_back(k);
    begin = comma + 1;
  }
  if (keys.size() < 2) throw Error("keys '" + text + "': at least two keys are needed for a gap");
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
  if (model->velocity_mode == VelocityMode::Paper)
    throw Error(model->source + " uses the paper's velocities, which read the first missing frame: it can be "
                "evaluated on recorded motion but cannot in-between new keys (use a causal model)");
  if (options.max_gap < 1) throw Error("the longest gap to fill must be at least one frame");
  network_ = std::make_unique<Network>(
      Network{Transformer(model->network, model->tensors, WindowShape{model->context, options.max_gap}.tokens()), {}});
}

Inbetweener::~Inbetweener() = default;
Inbetweener::Inbetweener(Inbetweener&&) noexcept = default;
Inbetweener& Inbetweener::operator=(Inbetweener&&) noexcept = default;

InbetweenResult Inbetweener::run(const Clip& clip, const std::vector<int>& keys) {
  InbetweenResult result{clip, find_gaps(keys), std::vector<bool>(static_cast<std::size_t>(clip.frames()), false)};
  if (!keys.empty() && (keys.front() < 0 || keys.back() >= clip.frames()))
    throw Error("keys lie outside the clip's " + std::to_string(clip.frames()) + " frames");
  for (std::size_t i = 1; i < keys.size(); ++i)
    if (keys[i] <= keys[i - 1]) throw Error("keys must increase");

  const SilkModel* model = options_.model;
  SkeletonProfile profile;
  int context = 10;
  if (options_.method == InbetweenMethod::Silk) {
    check_skeleton_fits(*model, clip.skeleton, "the clip");
    profile = model->profile();
    context = model->context;
    for (const Gap& g : result.gaps)
      if (g.length() > options_.max_gap)
        throw Error("the gap between keys " + std::to_string(g.start_key) + " and " + std::to_string(g.target) + " is " +
                    std::to_string(g.length()) + " frames; SILK fills at most " + std::to_string(options_.max_gap) +
                    " (it was trained on up to 30): add a key inside it");
  } else {
    try {
      profile = match_profile(clip.skeleton);
    } catch (const Error&) {
      profile.hip = 0;  // no legs found: the baselines only need the joint that carries the motion
    }
  }

  Poses& out = result.clip.local;
  for (const Gap& gap : result.gaps) {
    const WindowShape shape{context, gap.length()};
    Poses w = gap_window(out, clip.local, gap, context);
    switch (options_.method) {
      case InbetweenMethod::Silk: {
        const std::vector<float> tokens = model_input(w, clip.skeleton, profile, shape, model->velocity_mode, model->stats);
        std::vector<float>& prediction = network_->prediction;
        prediction.resize(static_cast<std::size_t>(shape.tokens() * model->network.d_out));
        network_->transformer.forward(tokens.data(), shape.tokens(), prediction.data());
        apply_model_output(w, clip.skeleton, profile, shape, prediction.data(), model->stats);
        break;
      }
      case InbetweenMethod::Interp: fill_interpolation(w, profile.hip, context - 1, shape.target()); break;
      case InbetweenMethod::Zero: fill_zero_velocity(w, profile.hip, context - 1, shape.target()); break;
    }
    for (int i = 0; i < gap.length(); ++i) {
      const int f = gap.start_key + 1 + i;
      for (int j = 0; j < out.joints; ++j) {
        out.rotation(f, j) = w.rotation(context + i, j);
        out.position(f, j) = w.position(context + i, j);
      }
      result.filled[static_cast<std::size_t>(f)] = true;
    }
  }
  return result;
}

InbetweenResult inbetween(const Clip& clip, const std::vector<int>& keys, const InbetweenOptions& options) {
  return Inbetweener(options).run(clip, keys);
}

}  // namespace silk
