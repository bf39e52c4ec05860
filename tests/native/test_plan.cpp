// The plan of an in-between (plan.hpp): SILK's limits on a clip's time, which gaps are usable
// and why not, what each gap's context reads, and that the pipeline fills exactly what the
// plan calls usable (skipping the rest when asked) on the model's own skeleton and on a
// 120 fps CMU take.
#include <catch2/catch.hpp>

#include <climits>
#include <memory>

#include "silk/bvh.hpp"
#include "silk/error.hpp"
#include "silk/inbetween.hpp"
#include "silk/model_file.hpp"
#include "silk/plan.hpp"
#include "test_support.hpp"

using namespace silk;

namespace {

Clip bandai_clip() { return read_bvh_file(test::source_path("samples/bandai/dataset-2_walk_normal_001.bvh")); }

std::shared_ptr<const SilkModel> tiny_model() {
  return std::make_shared<const SilkModel>(read_model_file(test::source_path("models/fixtures/tiny.safetensors")));
}

bool frames_equal(const Poses& a, const Poses& b, int first, int end) {
  for (int f = first; f < end; ++f)
    for (int j = 0; j < a.joints; ++j)
      if (a.rotation(f, j) != b.rotation(f, j) || a.position(f, j) != b.position(f, j)) return false;
  return true;
}

}  // namespace

TEST_CASE("SILK's limits in a clip's frames follow its frame rate, with the core's gap test") {
  const ClipLimits at30 = clip_limits(1.0 / 30, 10, kDefaultMaxGap);
  CHECK(at30.fps == Approx(30));
  CHECK(at30.context == 10);
  CHECK(at30.max_gap == 120);
  const ClipLimits at120 = clip_limits(0.008333, 10, kDefaultMaxGap);  // a CMU take's frame time
  CHECK(at120.context == 40);
  CHECK(at120.max_gap == 485);
  // The longest gap is the last length model_gap_length keeps within the limit.
  for (double fps : {24.0, 25.0, 29.97, 60.0, 119.88, 240.0}) {
    const ClipLimits l = clip_limits(1.0 / fps, 10, 45);
    CHECK(model_gap_length(Gap{5, 5 + l.max_gap + 1}, 1.0 / fps) <= 45);
    CHECK(model_gap_length(Gap{5, 5 + l.max_gap + 2}, 1.0 / fps) > 45);
  }
  CHECK_THROWS_WITH(clip_limits(0.0, 10, 120), Catch::Contains("expected a frame time from 1e-05 to 3600 s, found 0"));
  CHECK_THROWS_WITH(clip_limits(1e300, 10, 120), Catch::Contains("found 1e+300"));
}

TEST_CASE("gap lengths on the model's time saturate at the edges of the frame times a clip may have") {
  // The longest gap at the longest frame time is past an int of model frames: no limit takes it.
  CHECK(model_gap_length(Gap{0, INT_MAX}, kLongestFrameTime) == INT_MAX);
  CHECK(model_gap_length(Gap{0, 2}, kLongestFrameTime) == 2 * 3600 * 30 - 1);
  CHECK(model_gap_length(Gap{0, 2}, kShortestFrameTime) == 0);
  // At 100,000 fps a limit of every int of model frames is longer than any clip: capped, not overflowed.
  const ClipLimits fast = clip_limits(kShortestFrameTime, 10, INT_MAX);
  CHECK(fast.max_gap > 1'000'000'000);
  CHECK(model_gap_length(Gap{0, fast.max_gap + 1}, kShortestFrameTime) <= INT_MAX);
  const ClipLimits slow = clip_limits(kLongestFrameTime, 10, kDefaultMaxGap);
  CHECK(slow.max_gap == 0);
  CHECK(slow.context == 1);
  // A gap of one frame at one frame an hour is refused as too long, with the numbers of that clip.
  InbetweenOptions options;
  options.model = tiny_model();
  Clip clip = bandai_clip();
  clip.frame_time = kLongestFrameTime;
  CHECK_THROWS_WITH(Inbetweener(options).run(clip, {0, 2}),
                    Catch::Contains("SILK fills at most 120 model frames (4 s), less than one frame of this clip (3600 s apart)"));
  // A clip made in code, not read, with a frame time no reader takes is refused as the reader refuses it.
  clip.frame_time = 1e-300;
  CHECK_THROWS_WITH(Inbetweener(options).run(clip, {0, 2}), Catch::Contains("expected a frame time from 1e-05 to 3600 s, found 1e-300"));
  // The longest gap a refusal names is the one clip_limits gives.
  clip.frame_time = 1.0 / 60;  // the clip's 273 frames hold the longest gap at 60 fps
  const int longest = clip_limits(clip.frame_time, options.model->context, kDefaultMaxGap).max_gap;
  CHECK_THROWS_WITH(Inbetweener(options).run(clip, {0, longest + 2}),
                    Catch::Contains("4 s, " + std::to_string(longest) + " frames of this clip"));
}

TEST_CASE("the plan says which gaps SILK can fill, why not, and what their context reads") {
  InbetweenOptions options;
  InbetweenPlan plan = plan_inbetween(273, 1.0 / 30, {3, 40, 200}, options);
  REQUIRE(plan.gaps.size() == 2);
  CHECK(plan.gaps[0].usable);
  CHECK(plan.gaps[0].reason.empty());
  CHECK(plan.gaps[0].context_before_clip == 6);  // frames 0-3 of the 10
  CHECK_FALSE(plan.gaps[1].usable);
  CHECK(plan.gaps[1].model_frames == 159);
  CHECK(plan.gaps[1].reason == "159 frames (5.3 s) is longer than 120 frames (4 s), the most SILK fills");
  CHECK(plan.filled == 36);
  CHECK(plan.unusable == 1);

  // A gap after one left as it is reads the clip's frames there as context.
  plan = plan_inbetween(273, 1.0 / 30, {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 200, 210}, options);
  REQUIRE(plan.gaps.size() == 2);
  CHECK_FALSE(plan.gaps[0].usable);
  CHECK(plan.gaps[1].context_not_keys == std::vector<int>{191, 192, 193, 194, 195, 196, 197, 198, 199});
  CHECK(plan.gaps[1].context_before_clip == 0);

  // At 120 fps the limit is 485 of its frames (4.04 s).
  plan = plan_inbetween(2000, 0.008333, {39, 525, 1100}, options);
  CHECK(plan.gaps[0].usable);  // 485 frames
  CHECK(plan.gaps[0].context_before_clip == 0);
  CHECK_FALSE(plan.gaps[1].usable);
  CHECK(plan.gaps[1].reason == "574 frames (4.78 s) is longer than 485 frames (4.04 s), the most SILK fills");

  // Interpolation has no limits and no context to report; none or one key make no gap.
  options.method = InbetweenMethod::Interp;
  plan = plan_inbetween(273, 1.0 / 30, {3, 40, 200}, options);
  CHECK((plan.gaps[0].usable && plan.gaps[1].usable && plan.filled == 195 && plan.gaps[0].context_before_clip == 0));
  CHECK(plan_inbetween(273, 1.0 / 30, {}, options).gaps.empty());
  CHECK(plan_inbetween(273, 1.0 / 30, {7}, options).gaps.empty());
  CHECK_THROWS_WITH(plan_inbetween(273, 1.0 / 30, {40, 3}, options), "keys must increase");
  CHECK_THROWS_WITH(plan_inbetween(273, 1.0 / 30, {3, 273}, options), "keys lie outside the clip's 273 frames");
}

TEST_CASE("SILK skips the gaps the plan calls unusable when asked, and fills the others as alone") {
  const auto model = tiny_model();
  InbetweenOptions options;
  options.model = model;
  options.ik = IkMode::Off;
  options.max_gap = 40;
  const Clip clip = bandai_clip();
  const std::vector<int> keys{0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 40, 120, 150};
  CHECK_THROWS_WITH(inbetween(clip, keys, options), Catch::Contains("between keys 40 and 120") && Catch::Contains("add a key"));

  options.skip_long_gaps = true;
  const InbetweenResult r = inbetween(clip, keys, options);
  const InbetweenPlan plan = plan_inbetween(clip.frames(), clip.frame_time, keys, options);
  REQUIRE(plan.gaps.size() == 3);
  REQUIRE(r.gaps.size() == 2);
  REQUIRE(r.skipped.size() == 1);
  CHECK((r.skipped[0].start_key == 40 && r.skipped[0].target == 120));
  CHECK_FALSE(plan.gaps[1].usable);
  CHECK(frames_equal(r.clip.local, clip.local, 41, 120));  // left as it is
  for (int f = 41; f < 120; ++f) CHECK_FALSE(r.filled[static_cast<std::size_t>(f)]);
  // Each filled gap is what a run of its own keys gives: the skipped gap's frames are the
  // clip's, the same context a separate run reads.
  options.skip_long_gaps = false;
  const InbetweenResult before = inbetween(clip, {0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 40}, options);
  const InbetweenResult after = inbetween(clip, {120, 150}, options);
  CHECK(frames_equal(r.clip.local, before.clip.local, 10, 40));
  CHECK(frames_equal(r.clip.local, after.clip.local, 121, 150));

  // The steps (the ONNX Runtime path) skip the same gap.
  options.skip_long_gaps = true;
  InbetweenSteps steps(*model, clip, keys, options);
  CHECK(steps.result().gaps.size() == 2);
  CHECK(steps.result().skipped.size() == 1);
}

TEST_CASE("on a 120 fps take the plan's usable gaps are exactly those the pipeline accepts") {
  const auto model = tiny_model();
  const Clip cmu = read_bvh_file(test::shared_data("cmu/131_01.bvh"));
  InbetweenOptions options;
  options.model = model;
  options.ik = IkMode::Off;
  options.max_gap = 30;
  const int longest = clip_limits(cmu.frame_time, model->context, options.max_gap).max_gap;
  for (int length : {longest, longest + 1}) {
    const std::vector<int> keys{39, 40 + length};
    const InbetweenPlan plan = plan_inbetween(cmu.frames(), cmu.frame_time, keys, options);
    REQUIRE(plan.gaps.size() == 1);
    if (plan.gaps[0].usable) CHECK_NOTHROW(inbetween(cmu, keys, options));
    else CHECK_THROWS_WITH(inbetween(cmu, keys, options), Catch::Contains("add a key"));
    CHECK(plan.gaps[0].usable == (length == longest));
  }
}
