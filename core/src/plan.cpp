#include "silk/plan.hpp"

#include <algorithm>
#include <climits>
#include <cmath>
#include <cstdio>

#include "common.hpp"
#include "silk/error.hpp"
#include "silk/features.hpp"

namespace silk {

ClipLimits clip_limits(double frame_time, int context, int max_gap) {
  if (!usable_frame_time(frame_time)) throw Error(unusable_frame_time(frame_time));
  const double rate = frame_time * kModelFps;  // model frames per clip frame
  ClipLimits limits;
  limits.fps = 1.0 / frame_time;
  limits.context = std::max(1, static_cast<int>(std::lround(context / rate)));
  // The longest gap the core accepts, found with the core's own test: model_gap_length grows
  // with the gap, so step from an estimate to the last length within max_gap.
  const auto fits = [&](int length) { return model_gap_length(Gap{0, length + 1}, frame_time) <= max_gap; };
  // Capped where Gap{0, length + 1} would pass an int: a limit longer than any clip.
  constexpr int cap = INT_MAX - 2;
  int longest = static_cast<int>(std::clamp(std::floor((max_gap + 1.5) / rate) - 1.0, 0.0, double(cap)));
  while (longest > 0 && !fits(longest)) --longest;
  while (longest < cap && fits(longest + 1)) ++longest;
  limits.max_gap = longest;
  return limits;
}

namespace {

// The clause the plan gives for a gap SILK cannot fill, in the clip's frames and seconds.
std::string too_long(const Gap& gap, const ClipLimits& limits) {
  char text[160];
  std::snprintf(text, sizeof text, "%d frames (%.3g s) is longer than %d frames (%.3g s), the most SILK fills", gap.length(),
                gap.length() / limits.fps, limits.max_gap, limits.max_gap / limits.fps);
  return text;
}

}  // namespace

InbetweenPlan plan_inbetween(int frames, double frame_time, const std::vector<int>& keys,
                             const InbetweenOptions& options) {
  check_keys(keys, frames);
  const bool silk = options.method == InbetweenMethod::Silk;
  const int context = options.model ? options.model->context : WindowShape{}.context;
  InbetweenPlan plan;
  plan.limits = clip_limits(frame_time, context, options.max_gap);
  for (const Gap& gap : find_gaps(keys)) {
    PlannedGap p;
    p.gap = gap;
    p.model_frames = model_gap_length(gap, frame_time);
    if (silk && p.model_frames > options.max_gap) {
      p.usable = false;
      p.reason = too_long(gap, plan.limits);
      ++plan.unusable;
    } else {
      plan.filled += gap.length();
    }
    plan.gaps.push_back(std::move(p));
  }
  if (!silk) return plan;
  // The context of each gap: the frames up to its first key. Frames of an earlier gap are
  // filled by then, unless that gap is left as it is.
  for (PlannedGap& p : plan.gaps) {
    if (!p.usable) continue;
    const int first = p.gap.start_key - plan.limits.context + 1;
    p.context_before_clip = std::max(0, -first);
    for (const PlannedGap& earlier : plan.gaps) {
      if (earlier.gap.start_key >= p.gap.start_key) break;
      if (earlier.usable) continue;
      for (int f = std::max({first, earlier.gap.start_key + 1, 0}); f < std::min(earlier.gap.target, p.gap.start_key); ++f)
        p.context_not_keys.push_back(f);
    }
  }
  return plan;
}

}  // namespace silk
