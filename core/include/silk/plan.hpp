// What an in-between of a clip will do, before it runs: the gaps its keys make, which of them
// the method can fill and why not, and what SILK's context reads before each one. Pages and
// tools show it while keys are edited; Inbetweener fills exactly the gaps it calls usable.
#pragma once
#include <string>
#include <vector>

#include "silk/inbetween.hpp"

namespace silk {

/// SILK's limits in the frames of a clip of `frame_time` seconds per frame.
struct ClipLimits {
  double fps = kModelFps;
  int context = 0;  // the model's context on the clip's time: round(context · fps / 30), at least 1
  int max_gap = 0;  // the longest gap, in the clip's frames, whose model_gap_length is at most max_gap
};

/// `context` and `max_gap` are in model frames (the model's context, InbetweenOptions::max_gap).
/// Throws silk::Error for a frame time that is not a positive number.
ClipLimits clip_limits(double frame_time, int context, int max_gap);

struct PlannedGap {
  Gap gap;
  int model_frames = 0;  // its length on the model's time (model_gap_length)
  bool usable = true;    // false: the method cannot fill it; skip_long_gaps leaves it as it is
  std::string reason;    // why it is not usable (one clause); empty when it is
  // SILK only: how many of its context frames lie before frame 0 (frame 0 stands in for
  // them), and the context frames that lie in gaps left unfilled, so that SILK reads the
  // clip's own frames there.
  int context_before_clip = 0;
  std::vector<int> context_not_keys;
};

struct InbetweenPlan {
  ClipLimits limits;
  std::vector<PlannedGap> gaps;
  int filled = 0;    // frames the usable gaps hold
  int unusable = 0;  // gaps that are not usable
};

/// The plan of in-betweening `keys` (increasing frames of a clip of `frames` frames; none or
/// one key make no gap) as Inbetweener(options) would: its method, max_gap and the context of
/// options.model (the default context without one). Only SILK has limits: interpolation and
/// zero velocity fill every gap. Throws silk::Error when the keys are not increasing frames
/// of the clip.
InbetweenPlan plan_inbetween(int frames, double frame_time, const std::vector<int>& keys,
                             const InbetweenOptions& options);

}  // namespace silk
