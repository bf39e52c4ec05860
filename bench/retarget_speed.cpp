// What retargeting and resampling add to a 30-frame in-between: the same Bandai Namco clip
// in-betweened with the same keys (10 context frames, a 30-frame gap), directly on the model's
// skeleton, through the retargeting (the clip's own mapping given, a prepared Retarget reused as
// the npm package does), and resampled to 120 fps (keys four times as far apart: the same 30
// model frames). The network's work is the same in all three, so the ratios are the cost of
// retargeting and resampling. Each figure is the median of several runs.
//
//   retarget_speed [--runs N] [--model FILE] clip.bvh
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "silk/bvh.hpp"
#include "silk/error.hpp"
#include "silk/inbetween.hpp"
#include "silk/rotation.hpp"

namespace {

// The clip at `factor` times its frame rate, by slerp between its frames.
silk::Clip resampled(const silk::Clip& clip, int factor) {
  silk::Clip out = clip;
  out.frame_time = clip.frame_time / factor;
  const int frames = (clip.frames() - 1) * factor + 1, J = clip.local.joints;
  out.local = silk::Poses(frames, J);
  for (int f = 0; f < frames; ++f) {
    const int k = f / factor, k2 = std::min(k + 1, clip.frames() - 1);
    const double w = double(f % factor) / factor;
    for (int j = 0; j < J; ++j) {
      out.local.rotation(f, j) = silk::slerp_shorter_arc(clip.local.rotation(k, j), clip.local.rotation(k2, j), w);
      out.local.position(f, j) = clip.local.position(k, j) + w * (clip.local.position(k2, j) - clip.local.position(k, j));
    }
  }
  return out;
}

double median_ms(silk::Inbetweener& inbetweener, const silk::Clip& clip, const std::vector<int>& keys, int runs) {
  std::vector<double> ms;
  for (int r = 0; r < runs; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    const silk::InbetweenResult result = inbetweener.run(clip, keys);
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    if (result.gaps.empty()) std::abort();
  }
  std::sort(ms.begin(), ms.end());
  return ms[ms.size() / 2];
}

std::vector<int> window_keys(int context, int gap) {
  std::vector<int> keys;
  for (int k = 0; k < context; ++k) keys.push_back(k);
  keys.push_back(context - 1 + gap + 1);
  return keys;
}

}  // namespace

int main(int argc, char** argv) {
  int runs = 21;
  std::string model_path = SILK_DEFAULT_MODEL, clip_path;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--runs") == 0 && i + 1 < argc) runs = std::max(1, std::atoi(argv[++i]));
    else if (std::strcmp(argv[i], "--model") == 0 && i + 1 < argc) model_path = argv[++i];
    else clip_path = argv[i];
  }
  if (clip_path.empty()) {
    std::fprintf(stderr, "usage: %s [--runs N] [--model FILE] clip.bvh (a clip of the model's skeleton at 30 fps)\n", argv[0]);
    return 2;
  }
  try {
    const auto shared = std::make_shared<const silk::SilkModel>(silk::read_model_file(model_path));
    const silk::SilkModel& model = *shared;
    silk::Clip clip = silk::read_bvh_file(clip_path);
    if (!silk::fits_directly(model, clip)) throw silk::Error(clip_path + ": not the model's skeleton at 30 fps");
    // The window and a few frames after it: the pipeline returns a copy of the whole clip, which
    // for a long clip costs more than the window and would grow with the frame rate.
    if (clip.frames() < 45) throw silk::Error(clip_path + ": too short for a window of 10 + 30 + 2 frames");
    clip.local = clip.local.slice(0, 45);
    const silk::Clip fast = resampled(clip, 4);
    const silk::BodyMapping mapping = silk::map_skeleton(clip);

    silk::InbetweenOptions direct;
    direct.model = shared;
    silk::InbetweenOptions through = direct, fast_options = direct;
    through.retarget = silk::retarget_for(model, clip, &mapping);
    fast_options.retarget = silk::retarget_for(model, fast);

    silk::Inbetweener a(direct), b(through), c(fast_options);
    // Warm up once each, then interleave the runs so a busy machine slows all three alike.
    median_ms(a, clip, window_keys(10, 30), 1);
    median_ms(b, clip, window_keys(10, 30), 1);
    median_ms(c, fast, window_keys(40, 120), 1);
    std::vector<double> ta, tb, tc;
    for (int round = 0; round < 5; ++round) {
      ta.push_back(median_ms(a, clip, window_keys(10, 30), runs));
      tb.push_back(median_ms(b, clip, window_keys(10, 30), runs));
      tc.push_back(median_ms(c, fast, window_keys(40, 119), runs));
    }
    std::sort(ta.begin(), ta.end()), std::sort(tb.begin(), tb.end()), std::sort(tc.begin(), tc.end());
    const double da = ta[2], db = tb[2], dc = tc[2];
    std::printf("30-frame in-between of %s (default IK), median of 5 x %d runs\n", clip_path.c_str(), runs);
    std::printf("  model's skeleton, 30 fps, direct        %7.3f ms\n", da);
    std::printf("  through the retargeting, 30 fps         %7.3f ms  (%.2fx direct)\n", db, db / da);
    std::printf("  retargeted and resampled from 120 fps   %7.3f ms  (%.2fx direct)\n", dc, dc / da);
  } catch (const silk::Error& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 1;
  }
  return 0;
}
