// The in-betweening pipeline on real clips: keys, gaps, methods, and what is left untouched.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <memory>
#include <vector>

#include "silk/baselines.hpp"
#include "silk/bvh.hpp"
#include "silk/error.hpp"
#include "silk/inbetween.hpp"
#include "silk/kinematics.hpp"
#include "silk/mapping.hpp"
#include "silk/mirror.hpp"
#include "silk/model_file.hpp"
#include "test_support.hpp"

using namespace silk;

namespace {

Clip bandai_test_clip() { return read_bvh_file(test::source_path("samples/bandai/dataset-2_walk_normal_001.bvh")); }

// Not const: a test changes the model behind the options that share it.
std::shared_ptr<SilkModel> tiny_model() {
  return std::make_shared<SilkModel>(read_model_file(test::source_path("models/fixtures/tiny.safetensors")));
}

bool frame_equal(const Poses& a, const Poses& b, int f) {
  for (int j = 0; j < a.joints; ++j)
    if (a.rotation(f, j) != b.rotation(f, j) || a.position(f, j) != b.position(f, j)) return false;
  return true;
}

double frame_difference(const Poses& a, const Poses& b, int f) {
  double d = 0;
  for (int j = 0; j < a.joints; ++j) d += std::abs(std::abs(glm::dot(a.rotation(f, j), b.rotation(f, j))) - 1.0);
  return d;
}

// The clip with frame 0 recorded `before` more times ahead of it and its last frame `after`
// more times past its end.
Clip held_at_both_ends(const Clip& clip, int before, int after) {
  Clip out = clip;
  out.local = Poses(clip.frames() + before + after, clip.local.joints);
  for (int f = 0; f < out.frames(); ++f)
    for (int j = 0; j < clip.local.joints; ++j) {
      const int from = std::clamp(f - before, 0, clip.frames() - 1);
      out.local.rotation(f, j) = clip.local.rotation(from, j);
      out.local.position(f, j) = clip.local.position(from, j);
    }
  return out;
}

void copy_frame(const Poses& from, int source, Poses& to, int target) {
  for (int j = 0; j < from.joints; ++j) {
    to.rotation(target, j) = from.rotation(source, j);
    to.position(target, j) = from.position(source, j);
  }
}

// The network's input for the first gap (InbetweenSteps' window, IK off).
std::vector<float> first_window_tokens(const SilkModel& model, const Clip& clip, const std::vector<int>& keys) {
  InbetweenOptions options;
  options.ik = IkMode::Off;
  options.mirror = false;
  return InbetweenSteps(model, clip, keys, options).tokens();
}

// The largest difference of two clips' frames a_first.. and b_first.. over `frames` frames:
// rotation components (sign-agnostic) and position coordinates in cm.
double largest_difference(const Poses& a, int a_first, const Poses& b, int b_first, int frames) {
  double d = 0.0;
  for (int f = 0; f < frames; ++f)
    for (int j = 0; j < a.joints; ++j) {
      const dquat &p = a.rotation(a_first + f, j), &q = b.rotation(b_first + f, j);
      d = std::max({d, std::min(glm::length(p - q), glm::length(p + q)),
                    glm::length(a.position(a_first + f, j) - b.position(b_first + f, j))});
    }
  return d;
}

}  // namespace

TEST_CASE("keys parse as frame numbers and ranges, and bad keys are refused by name") {
  CHECK(parse_keys("0-9,40,80", 100) == std::vector<int>{0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 40, 80});
  CHECK(parse_keys(" 3 , 50 ", 51) == std::vector<int>{3, 50});
  const struct {
    const char* keys;
    const char* message;
  } bad[] = {{"0,x", "expected a frame number, found 'x'"}, {"0-9,5-3", "runs backwards"},
             {"0,100", "past the clip's last frame (99)"},   {"10,5", "does not come after frame 10"},
             {"5,5", "does not come after frame 5"},         {"7", "at least two keys"},
             {"", "expected a frame number"},                {"1,,2", "expected a frame number, found ''"},
             {"-3,5", "expected a frame number"},            {"0,99999999999", "expected a frame number"}};
  for (const auto& b : bad) {
    INFO(b.keys);
    CHECK_THROWS_WITH(parse_keys(b.keys, 100), Catch::Contains(b.message));
  }
  const std::vector<Gap> gaps = find_gaps({0, 1, 2, 9, 10, 40});
  REQUIRE(gaps.size() == 2);
  CHECK(gaps[0].start_key == 2);
  CHECK(gaps[0].target == 9);
  CHECK(gaps[0].length() == 6);
  CHECK(gaps[1].length() == 29);
}

TEST_CASE("interpolation fills exactly the gaps and leaves every other frame as it was") {
  const Clip clip = bandai_test_clip();
  const std::vector<int> keys = parse_keys("0-9,40,80", clip.frames());
  InbetweenOptions options;
  options.method = InbetweenMethod::Interp;
  const InbetweenResult r = inbetween(clip, keys, options);
  REQUIRE(r.gaps.size() == 2);
  for (int f = 0; f < clip.frames(); ++f) {
    const bool in_gap = (f > 9 && f < 40) || (f > 40 && f < 80);
    CHECK(r.filled[static_cast<std::size_t>(f)] == in_gap);
    if (!in_gap) CHECK(frame_equal(r.clip.local, clip.local, f));
  }
  // The gap between 9 and 40 is the official baseline between those two frames.
  Poses expected = clip.local;
  fill_interpolation(expected, 1, 9, 40);
  for (int f = 10; f < 40; ++f) CHECK(frame_equal(r.clip.local, expected, f));
  CHECK(frame_difference(r.clip.local, clip.local, 25) > 1e-4);  // it did change something

  options.method = InbetweenMethod::Zero;
  const InbetweenResult z = inbetween(clip, keys, options);
  for (int f = 41; f < 80; ++f)
    for (int j = 0; j < clip.skeleton.size(); ++j) CHECK(z.clip.local.rotation(f, j) == clip.local.rotation(40, j));
}

TEST_CASE("SILK fills the gaps with the network, finite, different from interpolation") {
  const Clip clip = bandai_test_clip();
  const auto model = tiny_model();
  const std::vector<int> keys = parse_keys("0-9,40,41,80,150", clip.frames());
  InbetweenOptions options;
  options.model = model;
  const InbetweenResult silk = inbetween(clip, keys, options);
  options.method = InbetweenMethod::Interp;
  const InbetweenResult interp = inbetween(clip, keys, options);
  REQUIRE(silk.gaps.size() == 3);
  double differs = 0;
  for (int f = 0; f < clip.frames(); ++f) {
    if (!silk.filled[static_cast<std::size_t>(f)]) {
      CHECK(frame_equal(silk.clip.local, clip.local, f));
      continue;
    }
    for (int j = 0; j < clip.skeleton.size(); ++j) {
      const dquat& q = silk.clip.local.rotation(f, j);
      REQUIRE(std::isfinite(q.w + q.x + q.y + q.z));
      CHECK(glm::length(q) == Approx(1.0).margin(1e-6));
    }
    differs += frame_difference(silk.clip.local, interp.clip.local, f);
  }
  CHECK(differs > 1e-3);
}

TEST_CASE("context before the clip's first frame repeats frame 0, and a target on its last frame stands for the frame after it") {
  const Clip clip = bandai_test_clip();
  const auto model = tiny_model();
  InbetweenOptions options;
  options.model = model;
  const int last = clip.frames() - 1;
  const InbetweenResult r = inbetween(clip, {2, 30, 120, last - 50, last}, options);
  REQUIRE(r.gaps.size() == 4);
  for (int f : {0, 1, 2, 30, 120, last - 50, last}) CHECK(frame_equal(r.clip.local, clip.local, f));
  for (int f = 3; f < 30; ++f) CHECK(r.filled[static_cast<std::size_t>(f)]);

  // The padding inbetween.hpp documents: context frames before frame 0 repeat frame 0, and
  // past the clip's end the frame after the target is the target again. So the clip with
  // those frames recorded (frame 0 held `before` frames longer, the last frame one longer)
  // gives the same windows and the same fill; padding with anything else (zeros) would not.
  const std::vector<int> keys = {2, 30, 120, last - 50, last};
  const int before = model->context - 1 - keys.front();  // the first window's frames before frame 0
  REQUIRE(before > 0);
  const Clip held = held_at_both_ends(clip, before, 1);
  std::vector<int> held_keys;
  for (int k : keys) held_keys.push_back(k + before);
  const std::vector<float> tokens = first_window_tokens(*model, clip, keys);
  CHECK(tokens == first_window_tokens(*model, held, held_keys));
  Clip other_start = held;  // frames before the clip that are not frame 0: another window
  copy_frame(clip.local, 20, other_start.local, 0);
  CHECK(tokens != first_window_tokens(*model, other_start, held_keys));

  // The whole fill, IK off (the IK measures the feet's standing heights on every frame of the
  // clip, which the held frames change): every gap, the last one included, as on the held clip.
  options.ik = IkMode::Off;
  const InbetweenResult own = inbetween(clip, keys, options);
  const InbetweenResult recorded = inbetween(held, held_keys, options);
  CHECK(largest_difference(own.clip.local, 0, recorded.clip.local, before, clip.frames()) < 1e-9);
  Clip other_end = held;  // a frame after the last target that is not the target: another fill
  copy_frame(clip.local, last - 10, other_end.local, held.frames() - 1);
  const InbetweenResult moved = inbetween(other_end, held_keys, options);
  CHECK(largest_difference(own.clip.local, last - 49, moved.clip.local, last - 49 + before, 49) > 1e-6);
  CHECK(largest_difference(own.clip.local, 0, moved.clip.local, before, last - 50) < 1e-9);  // only the last gap
}

TEST_CASE("the pipeline refuses what it cannot do, saying why") {
  const Clip clip = bandai_test_clip();
  const auto model = tiny_model();
  InbetweenOptions options;
  CHECK_THROWS_WITH(inbetween(clip, {0, 20}, options), Catch::Contains("needs a model"));
  options.model = model;
  options.max_gap = 20;
  CHECK_THROWS_WITH(inbetween(clip, {0, 9, 40}, options), Catch::Contains("30 frames") && Catch::Contains("add a key"));
  options.max_gap = 120;
  // A skeleton that is no humanoid (one chain) has no mapping: SILK says so, interpolation runs.
  const Clip chain = parse_bvh(
      "HIERARCHY\nROOT a\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
      " JOINT b\n {\n  OFFSET 0 10 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n  End Site\n  {\n   OFFSET 0 10 0\n  }\n }\n}\n"
      "MOTION\nFrames: 3\nFrame Time: 0.0333333\n0 0 0 0 0 0 0 0 0\n1 0 0 0 0 0 0 0 0\n2 0 0 0 0 0 0 0 0\n",
      "chain.bvh");
  CHECK_THROWS_WITH(inbetween(chain, {0, 2}, options), Catch::Contains("SILK cannot run") && Catch::Contains("interpolation"));
  model->velocity_mode = VelocityMode::Paper;
  CHECK_THROWS_WITH(inbetween(clip, {0, 9, 40}, options), Catch::Contains("causal"));
  // Interpolation works on any skeleton, the CMU one included.
  const Clip cmu = read_bvh_file(test::shared_data("cmu/131_01.bvh"));
  InbetweenOptions interp;
  interp.method = InbetweenMethod::Interp;
  CHECK_NOTHROW(inbetween(cmu, {0, 60, 200}, interp));
}

TEST_CASE("IK settings: limbs+feet by default, each changing only the gap frames, the same through the steps") {
  const Clip clip = bandai_test_clip();
  const auto model = tiny_model();
  CHECK(InbetweenOptions{}.ik == IkMode::LimbsFeet);
  const std::vector<int> keys = parse_keys("0-9,40,70", clip.frames());
  std::vector<InbetweenResult> results;
  for (IkMode ik : {IkMode::Off, IkMode::Limbs, IkMode::LimbsFeet}) {
    InbetweenOptions options;
    options.model = model;
    options.ik = ik;
    results.push_back(inbetween(clip, keys, options));
    const InbetweenResult& r = results.back();
    for (int f = 0; f < clip.frames(); ++f)
      if (!r.filled[f]) CHECK(frame_equal(r.clip.local, clip.local, f));
    // The async path gives the same clip.
    InbetweenSteps steps(*model, clip, keys, options);
    Transformer network(model->network, model->tensors, WindowShape{model->context, options.max_gap}.tokens());
    std::vector<float> out;
    while (!steps.done()) {
      out.resize(static_cast<std::size_t>(steps.token_count()) * model->network.d_out);
      network.forward(steps.tokens().data(), steps.token_count(), out.data());
      steps.apply(out.data());
    }
    CHECK(steps.result().clip.local.rotations == r.clip.local.rotations);
  }
  CHECK(results[0].clip.local.rotations != results[1].clip.local.rotations);
  CHECK(results[1].clip.local.rotations != results[2].clip.local.rotations);
}

// Averaging a gap with its mirror's makes the result mirror-symmetric: the mirrored clip's
// in-between is the clip's in-between mirrored, which no one network pass gives (a network
// weighs left and right apart). Through the steps it takes two passes per gap.
TEST_CASE("mirror averaging: the mirrored clip gets the clip's in-between mirrored, in two passes per gap") {
  const Clip clip = bandai_test_clip();
  const auto model = tiny_model();
  const MirrorRig rig = mirror_rig({clip}, map_skeleton(clip));
  const Clip mirrored = mirror_clip(clip, rig);
  const std::vector<int> keys = parse_keys("0-9,40,70", clip.frames());
  InbetweenOptions options;
  options.model = model;
  options.ik = IkMode::Off;
  const auto asymmetry = [&](bool mirror) {
    options.mirror = mirror;
    const Clip a = inbetween(clip, keys, options).clip;
    const Clip b = mirror_clip(inbetween(mirrored, keys, options).clip, rig);
    return largest_difference(a.local, 10, b.local, 10, 60);
  };
  const double one_pass = asymmetry(false), averaged = asymmetry(true);
  INFO("one pass " << one_pass << ", averaged " << averaged);
  CHECK(one_pass > 1.0);
  // Not to the last bit: the captured skeleton's left and right bones differ by up to 0.04 cm,
  // which the bridges of unsure rows read (the tiny network is unsure nearly everywhere).
  CHECK(averaged < 1e-4);

  for (IkMode ik : {IkMode::Off, IkMode::LimbsFeet}) {
    options.ik = ik;
    options.mirror = true;
    const InbetweenResult r = inbetween(clip, keys, options);
    options.mirror = false;
    CHECK(r.clip.local.rotations != inbetween(clip, keys, options).clip.local.rotations);
    options.mirror = true;
    InbetweenSteps steps(*model, clip, keys, options);
    Transformer network(model->network, model->tensors, WindowShape{model->context, options.max_gap}.tokens());
    std::vector<float> out;
    int passes = 0;
    while (!steps.done()) {
      out.resize(static_cast<std::size_t>(steps.token_count()) * model->network.d_out);
      network.forward(steps.tokens().data(), steps.token_count(), out.data());
      steps.apply(out.data());
      ++passes;
    }
    CHECK(passes == 4);
    CHECK(steps.result().clip.local.rotations == r.clip.local.rotations);
  }
}

TEST_CASE("an Inbetweener measures a clip once: a run on the same clip or on another gives what a fresh one gives") {
  const auto model = tiny_model();
  InbetweenOptions options;
  options.model = model;
  const Clip walk = bandai_test_clip();
  const std::vector<int> keys = parse_keys("0-9,40,70", walk.frames());
  // The same frames around the gap, the frames after 71 lowered by 20 cm: the network reads the
  // same windows, but the feet stand lower on the clip, so the IK's contacts differ.
  Clip lowered = walk;
  for (int f = 72; f < lowered.frames(); ++f) lowered.local.position(f, 0).y -= 20.0;
  const InbetweenResult walk_fresh = inbetween(walk, keys, options);
  const InbetweenResult lowered_fresh = inbetween(lowered, keys, options);
  REQUIRE(walk_fresh.clip.local.rotations != lowered_fresh.clip.local.rotations);
  Inbetweener reused(options);
  CHECK(reused.run(walk, keys).clip.local.rotations == walk_fresh.clip.local.rotations);
  CHECK(reused.run(walk, parse_keys("0-9,30,70", walk.frames())).clip.local.rotations ==
        inbetween(walk, parse_keys("0-9,30,70", walk.frames()), options).clip.local.rotations);
  CHECK(reused.run(lowered, keys).clip.local.rotations == lowered_fresh.clip.local.rotations);
  CHECK(reused.run(walk, keys).clip.local.rotations == walk_fresh.clip.local.rotations);
}

// The network's positions are heights above the world's floor, and no training window stands
// higher than a foot's lift off it (model_io.hpp, window_lift). A character on a box is lowered
// to the floor's clearance for the network, so how high the box is changes nothing: without it
// the network sees a body floating where it never saw one (the shipped network pulled the hips
// 4-6 cm toward the floor at L = 5 on CMU's playground climb, 01_03).
TEST_CASE("a take on a platform gets the same in-between at any height, raised, with every IK setting") {
  const Clip clip = bandai_test_clip();
  const auto model = std::make_shared<const SilkModel>(read_model_file(test::source_path("models/silk-small-bandai.safetensors")));
  const int hip = clip.skeleton.find("Hips");
  REQUIRE(hip >= 0);
  const auto raised = [&](double height) {
    Clip out = clip;
    for (int f = 0; f < out.frames(); ++f) out.local.position(f, hip).y += height;
    return out;
  };
  const Clip low = raised(40.0), high = raised(120.0);
  std::vector<double> from_floor;  // per IK setting: the largest distance of a hip in a gap from the floor's
  const std::vector<int> keys = parse_keys("0-9,40,80", clip.frames());
  for (IkMode ik : {IkMode::Off, IkMode::Limbs, IkMode::LimbsFeet}) {
    INFO("ik " << to_string(ik));
    InbetweenOptions options;
    options.model = model;
    options.ik = ik;
    const InbetweenResult a = inbetween(low, keys, options), b = inbetween(high, keys, options),
                          on_floor = inbetween(clip, keys, options);
    REQUIRE(b.retargeting.empty());  // the model's own skeleton: no retargeting, so no lift of its own
    double worst = 0.0;
    for (int f = 0; f < clip.frames(); ++f) {
      if (!b.filled[f]) REQUIRE(frame_equal(b.clip.local, high.local, f));
      for (int j = 0; j < clip.skeleton.size(); ++j) {
        const dvec3 expected = a.clip.local.position(f, j) + (j == hip ? dvec3(0.0, 80.0, 0.0) : dvec3(0.0));
        worst = std::max(worst, glm::length(b.clip.local.position(f, j) - expected));
        worst = std::max(worst, 1.0 - std::abs(glm::dot(b.clip.local.rotation(f, j), a.clip.local.rotation(f, j))));
      }
    }
    CHECK(worst < 1e-3);  // the float32 network rounds the two windows' last bits apart
    double hip_from_floor = 0.0;
    for (int f = 0; f < clip.frames(); ++f)
      if (a.filled[f])
        hip_from_floor = std::max(hip_from_floor, glm::length(a.clip.local.position(f, hip) - dvec3(0.0, 40.0, 0.0) -
                                                              on_floor.clip.local.position(f, hip)));
    from_floor.push_back(hip_from_floor);
    // What the box still changes: how high this take's lowest joint stands on the floor
    // against the training motion's median (1.0 cm at most; without the lift the hips sank
    // 11-13 cm and strayed 8 cm forward).
    CHECK(hip_from_floor < 2.0);
  }
}

TEST_CASE("a feature the training never varied is read as its mean: a raised joint_Root moves the in-between as much") {
  // Bandai Namco's joint_Root stands at height 0 in every training frame, so its height's
  // statistics hold no spread; divided by the floor kMinStd, 0.01 cm off it was 10 standard
  // deviations and moved the in-between by up to 3.8 cm.
  const Clip clip = bandai_test_clip();
  const auto model = std::make_shared<const SilkModel>(read_model_file(test::source_path("models/silk-small-bandai.safetensors")));
  const int top = clip.skeleton.find("joint_Root");
  REQUIRE(top == 0);
  constexpr double kRaise = 0.01;
  Clip raised = clip;
  for (int f = 0; f < raised.frames(); ++f) raised.local.position(f, top).y += kRaise;
  InbetweenOptions options;
  options.model = model;
  options.ik = IkMode::Off;
  const std::vector<int> keys = parse_keys("0-9,40,80", clip.frames());
  const InbetweenResult a = inbetween(clip, keys, options), b = inbetween(raised, keys, options);
  const Poses ga = forward_kinematics(clip.skeleton, a.clip.local), gb = forward_kinematics(clip.skeleton, b.clip.local);
  double worst = 0.0;
  for (int f = 0; f < clip.frames(); ++f)
    if (a.filled[f])
      for (int j = 0; j < clip.skeleton.size(); ++j)
        worst = std::max(worst, glm::length(gb.position(f, j) - dvec3(0.0, kRaise, 0.0) - ga.position(f, j)));
  INFO("largest change of a joint in the gaps, the raise taken off: " << worst << " cm");
  CHECK(worst < 5 * kRaise);
}
