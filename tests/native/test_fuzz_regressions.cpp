// Replays tests/data/fuzz-regressions/<harness>/*: every input a fuzz harness (fuzz/) once
// failed on, and inputs worth keeping that fuzzing turned up. Each folder is replayed with
// its harness's own property (fuzz/fuzz_checks.hpp), so a regression fails here as it failed
// under libFuzzer, and every file also with the reader's contract: parse_bvh returns or
// throws a silk::Error. A folder named after no harness is an error: a new harness (a model
// file reader, a keys parser, ...) adds its check to kHarnesses with its folder.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <memory>
#include <new>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "../../fuzz/fuzz_checks.hpp"
#include "test_support.hpp"

namespace fs = std::filesystem;

namespace {

using Check = std::string (*)(std::string_view);

// fuzz_inbetween's property with the model its harness runs: the tiny fixture.
std::string check_inbetween(std::string_view data) {
  return silk::fuzz::check_inbetween(
      data, silk::fuzz::fixture_model(silk::test::source_path("models/fixtures/tiny.safetensors")));
}

// fuzz_mapping's property with the rig its harness retargets onto: the tiny fixture's.
std::string check_mapping(std::string_view data) {
  static const auto rig = std::make_shared<const silk::ModelRig>(
      silk::model_rig(*silk::fuzz::fixture_model(silk::test::source_path("models/fixtures/tiny.safetensors"))));
  return silk::fuzz::check_mapping(data, rig);
}

const std::map<std::string, Check>& harnesses() {
  static const std::map<std::string, Check> all = {
      {"fuzz_bvh_reader", &silk::fuzz::check_parse},
      {"fuzz_bvh_roundtrip", &silk::fuzz::check_round_trip},
      {"fuzz_bvh_info", &silk::fuzz::check_info},
      {"fuzz_keys", &silk::fuzz::check_keys},
      {"fuzz_model_file", &silk::fuzz::check_model_file},
      {"fuzz_inbetween", &check_inbetween},
      {"fuzz_mapping", &check_mapping},
  };
  return all;
}

// The inputs in a harness's folder (everything but its README), sorted.
std::vector<std::string> inputs(const fs::path& folder) {
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(folder))
    if (e.is_regular_file() && e.path().filename() != "README.md") out.push_back(e.path().string());
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace

TEST_CASE("every fuzz regression keeps its harness's property and the reader's contract") {
  const fs::path root = silk::test::test_data("fuzz-regressions");
  REQUIRE(fs::is_directory(root));
  int replayed = 0;
  for (const auto& entry : fs::directory_iterator(root)) {
    const std::string name = entry.path().filename().string();
    if (!entry.is_directory()) {
      CHECK(name == "README.md");
      continue;
    }
    INFO("folder " << name);
    const auto harness = harnesses().find(name);
    REQUIRE(harness != harnesses().end());  // a folder for a harness this test does not know
    for (const std::string& path : inputs(entry.path())) {
      INFO(path);
      const std::string text = silk::test::read_text(path);
      CHECK(silk::fuzz::check_parse(text) == "");
      CHECK(harness->second(text) == "");
      ++replayed;
    }
  }
  CHECK(replayed > 0);
}

TEST_CASE("the fuzz properties catch what they are meant to catch") {
  // The harness checks themselves, on inputs whose outcome is known.
  const std::string good = silk::test::read_text(silk::test::source_path("samples/bandai/dataset-2_run_normal_001.bvh"));
  CHECK(silk::fuzz::check_parse(good) == "");
  CHECK(silk::fuzz::check_round_trip(good) == "");
  CHECK(silk::fuzz::check_info(good) == "");
  CHECK(silk::fuzz::check_parse("") == "");            // refused: the empty file
  CHECK(silk::fuzz::check_parse("HIERARCHY") == "");   // refused: truncated
  for (const char* keys : {"0-9,40,80", "0,299", "9,3", "x", "", "0-400"}) CHECK(silk::fuzz::check_keys(keys) == "");
  const std::string model = silk::test::read_text(silk::test::source_path("models/fixtures/tiny.safetensors"));
  CHECK(silk::fuzz::check_model_file(model) == "");
  CHECK(silk::fuzz::check_model_file(model.substr(0, model.size() / 2)) == "");  // refused: truncated
  CHECK(silk::fuzz::check_model_file("") == "");
  // The whole path on a real clip (68 frames): every method fills the gaps; and its refusals.
  REQUIRE(silk::parse_bvh(good, "run.bvh").frames() == 68);
  CHECK(check_inbetween("0-9,20,40,41,67\n" + good) == "");
  CHECK(check_inbetween("0,200\n" + good) == "");  // a gap over kInbetweenMaxGap: refused
  CHECK(check_inbetween("9,3\n" + good) == "");    // keys refused
  CHECK(check_inbetween("0-9,20\nHIERARCHY") == "");  // clip refused
  CHECK(check_inbetween("0-9,20") == "");             // no clip
  const std::string lafan = silk::test::read_text(silk::test::shared_data("lafan1-excerpts/walk1_subject1__frames0-1799.bvh"));
  CHECK(check_inbetween("0-9,30,59\n" + lafan) == "");  // not the model's skeleton: silk refuses, the others run

  // Skeletons from bytes: none at all, the standing humanoid still, changed, and a random tree.
  CHECK(check_mapping("") == "");
  CHECK(check_mapping(std::string("\x00\x10\x00", 3)) == "");
  CHECK(check_mapping(std::string("\x00\x17\x02\x01\x07\x80\x21\x00\x02\x08\x20\xc8\x80\x0f\x90", 15) + std::string(130, '\x40')) == "");
  CHECK(check_mapping("\x03\x28" + std::string(200, '\x9b')) == "");

  std::string problem;
  CHECK_FALSE(silk::fuzz::returns_or_refuses("f", "in:", problem, [] { throw silk::Error("in:1: no"); }));
  CHECK(problem.empty());
  CHECK_FALSE(silk::fuzz::returns_or_refuses("f", "in:", problem, [] { throw silk::Error("elsewhere: no"); }));
  CHECK_THAT(problem, Catch::Contains("does not name the input"));
  problem.clear();
  CHECK_FALSE(silk::fuzz::returns_or_refuses("f", "", problem, [] { throw std::out_of_range("vector"); }));
  CHECK_THAT(problem, Catch::Contains("instead of a silk::Error"));
  problem.clear();
  CHECK_FALSE(silk::fuzz::returns_or_refuses("f", "", problem, [] { throw std::bad_alloc(); }));
  CHECK_THAT(problem, Catch::Contains("bad_alloc"));
}

namespace {

// The tiny fixture, as the regressions' fuzz_inbetween check runs it.
const std::shared_ptr<const silk::SilkModel>& tiny() {
  return silk::fuzz::fixture_model(silk::test::source_path("models/fixtures/tiny.safetensors"));
}

// fuzz_inbetween's property with a stand-in for Inbetweener::run.
std::string check_inbetween_with(const std::string& data, silk::fuzz::InbetweenRun run) {
  return silk::fuzz::check_inbetween(data, tiny(), run);
}

bool is_silk(const silk::InbetweenOptions& options) { return options.method == silk::InbetweenMethod::Silk; }

}  // namespace

TEST_CASE("the fuzz properties report inputs and results that break them") {
  using silk::fuzz::clip_problem;
  const std::string text = silk::test::read_text(silk::test::source_path("samples/bandai/dataset-2_run_normal_001.bvh"));
  const silk::Clip good = silk::parse_bvh(text, "run.bvh");
  REQUIRE(clip_problem(good) == "");
  // What parse_bvh returns (check_parse, check_round_trip, check_info, check_inbetween).
  {
    silk::Clip c = good;
    c.local.rotation(3, 2) = silk::dquat(2.0, 0.0, 0.0, 0.0);
    CHECK_THAT(clip_problem(c), Catch::Contains("not a unit quaternion"));
    c = good;
    c.local.position(5, 0).y = std::nan("");
    CHECK_THAT(clip_problem(c), Catch::Contains("non-finite position"));
    c = good;
    c.frame_time = 0.0;
    CHECK_THAT(clip_problem(c), Catch::Contains("frame time"));
    c = good;
    c.skeleton.joints[1].parent = 4;
    CHECK_THAT(clip_problem(c), Catch::Contains("joint 1 has parent 4"));
    c = good;
    c.skeleton.joints[2].offset.x = HUGE_VAL;
    CHECK_THAT(clip_problem(c), Catch::Contains("non-finite offset"));
    c = good;
    c.local.positions.pop_back();
    CHECK_THAT(clip_problem(c), Catch::Contains("wrong shape"));
    c.local = silk::Poses(2, 1);
    c.skeleton = silk::Skeleton{};
    CHECK(clip_problem(c) == "a clip without joints");
  }
  // The round trip's tolerances: half the last printed decimal, and sign-agnostic rotations.
  CHECK(silk::fuzz::within_print_precision(1.0, 1.0 + 4e-7));
  CHECK_FALSE(silk::fuzz::within_print_precision(1.0, 1.0 + 6e-7));
  const silk::dquat q = glm::angleAxis(0.3, silk::dvec3(0.0, 1.0, 0.0));
  CHECK(silk::fuzz::quat_distance(q, -q) == 0.0);
  CHECK(silk::fuzz::quat_distance(q, glm::angleAxis(0.3 + 1e-5, silk::dvec3(0.0, 1.0, 0.0))) > 1e-6);

  // parse_keys' property, on a parser that breaks it each way.
  using silk::fuzz::check_keys;
  CHECK_THAT(check_keys("0,5", [](const std::string&, int) { return std::vector<int>{5}; }), Catch::Contains("fewer than two"));
  CHECK_THAT(check_keys("0,5", [](const std::string&, int) { return std::vector<int>{3, 3}; }), Catch::Contains("do not increase"));
  CHECK_THAT(check_keys("0,5", [](const std::string&, int frames) { return std::vector<int>{0, frames}; }),
             Catch::Contains("outside the clip"));
  CHECK_THAT(check_keys("0,5", [](const std::string&, int) -> std::vector<int> { throw silk::Error("no"); }),
             Catch::Contains("does not name the input"));

  // parse_model_file's property, on a reader that returns what does not fit or does not build.
  const std::string model = silk::test::read_text(silk::test::source_path("models/fixtures/tiny.safetensors"));
  using silk::fuzz::check_model_file;
  CHECK_THAT(check_model_file(model, [](std::string_view b, const std::string& s) {
               silk::SilkModel m = silk::parse_model_file(b, s);
               m.network.d_in += 1;
               return m;
             }),
             Catch::Contains("sizes that do not fit"));
  CHECK_THAT(check_model_file(model, [](std::string_view b, const std::string& s) {
               silk::SilkModel m = silk::parse_model_file(b, s);
               m.tensors.clear();
               return m;
             }),
             Catch::Contains("cannot be built"));

  // The in-betweening's property, on results that break it.
  const std::string input = "0-9,20,40,41,67\n" + text;
  using silk::fuzz::run_inbetweener;
  CHECK_THAT(check_inbetween_with(input, [](const silk::InbetweenOptions& o, const silk::Clip& c, const std::vector<int>& k) {
               silk::InbetweenResult r = run_inbetweener(o, c, k);
               r.clip.local.rotation(0, 3) = r.clip.local.rotation(1, 3) * r.clip.local.rotation(2, 3);
               return r;
             }),
             Catch::Contains("changed frame 0 (joint 3), outside every gap"));
  CHECK_THAT(check_inbetween_with(input, [](const silk::InbetweenOptions& o, const silk::Clip& c, const std::vector<int>& k) {
               silk::InbetweenResult r = run_inbetweener(o, c, k);
               if (is_silk(o)) r.clip.local.position(30, 0).x = std::nan("");
               return r;
             }),
             Catch::Contains("inbetween (silk) gave a non-finite position"));
  CHECK_THAT(check_inbetween_with(input, [](const silk::InbetweenOptions& o, const silk::Clip& c, const std::vector<int>& k) {
               silk::InbetweenResult r = run_inbetweener(o, c, k);
               r.gaps.pop_back();
               return r;
             }),
             Catch::Contains("found other gaps"));
  CHECK_THAT(check_inbetween_with(input, [](const silk::InbetweenOptions& o, const silk::Clip& c, const std::vector<int>& k) {
               silk::InbetweenResult r = run_inbetweener(o, c, k);
               r.filled.assign(r.filled.size(), false);
               return r;
             }),
             Catch::Contains("marked other frames filled"));
  CHECK_THAT(check_inbetween_with(input, [](const silk::InbetweenOptions& o, const silk::Clip& c, const std::vector<int>& k) {
               silk::InbetweenResult r = run_inbetweener(o, c, k);
               r.clip.local = r.clip.local.slice(0, r.clip.frames() - 1);
               return r;
             }),
             Catch::Contains("changed the frame count"));
}

TEST_CASE("a refusal of the in-betweening counts as clean only for a reason the input has") {
  const std::string text = silk::test::read_text(silk::test::source_path("samples/bandai/dataset-2_run_normal_001.bvh"));
  const std::string input = "0-9,20,40,41,67\n" + text;  // the model's skeleton, gaps of 10 to 25 frames
  using Options = silk::InbetweenOptions;
  using Keys = std::vector<int>;
  // A core that refused every clip, whatever it said, fails the property.
  CHECK_THAT(check_inbetween_with(input, [](const Options&, const silk::Clip&, const Keys&) -> silk::InbetweenResult {
               throw silk::Error("SILK cannot run on this clip's skeleton: no legs");
             }),
             Catch::Contains("inbetween (interp) refused a clip and keys that parse_bvh and parse_keys accepted"));
  CHECK_THAT(check_inbetween_with(input, [](const Options& o, const silk::Clip& c, const Keys& k) {
               if (o.method == silk::InbetweenMethod::Zero) throw silk::Error("zero-velocity: no");
               return silk::fuzz::run_inbetweener(o, c, k);
             }),
             Catch::Contains("inbetween (zero) refused"));
  // SILK refusing the model's own skeleton, or for reasons this input does not have.
  const struct {
    const char* says;
    const char* reported;
  } silk_refusals[] = {
      {"SILK cannot run on this clip's skeleton: no legs (interpolation and zero velocity still work)",
       "for its skeleton, which SILK reads without the retargeting"},
      {"cannot retarget: the clip's legs ('a', 'b') have no length", "for its skeleton"},
      {"the gap between keys 9 and 20 is 10 frames; SILK fills at most 60 model frames", "no gap is over it"},
      {"frame 3 of the window is not finite; the network reads its 10 context frames", "for its numbers"},
      {"frame 3 of the window has values beyond float32's range (about 3.4e38) once normalised", "for its numbers"},
      {"IK: the frames to solve lie outside the window", "for no reason inbetween.hpp gives"},
  };
  static const char* says = nullptr;  // what the stand-in below throws
  for (const auto& r : silk_refusals) {
    INFO(r.says);
    says = r.says;
    CHECK_THAT(check_inbetween_with(input, [](const Options& o, const silk::Clip& c, const Keys& k) {
                 if (is_silk(o)) throw silk::Error(says);
                 return silk::fuzz::run_inbetweener(o, c, k);
               }),
               Catch::Contains("inbetween (silk) refused") && Catch::Contains(r.reported));
  }
  // The same reasons where the input has them: the real core's refusals pass.
  CHECK(check_inbetween("0,200\n" + text) == "");  // a gap over kInbetweenMaxGap
  const std::string lafan = silk::test::read_text(silk::test::shared_data("lafan1-excerpts/walk1_subject1__frames0-1799.bvh"));
  const silk::Clip lafan_clip = silk::parse_bvh(lafan, "walk.bvh");
  REQUIRE_FALSE(silk::fits_directly(*tiny(), lafan_clip));  // SILK reaches it through the retargeting
  const std::vector<silk::Gap> gaps = silk::find_gaps({0, 30});
  CHECK(silk::fuzz::inbetween_refusal_problem(silk::InbetweenMethod::Silk, "cannot retarget: the clip's legs have no length",
                                              lafan_clip, gaps, *tiny(), 100.0) == "");
  const silk::Clip bandai = silk::parse_bvh(text, "run.bvh");
  REQUIRE(silk::fits_directly(*tiny(), bandai));
  CHECK(silk::fuzz::inbetween_refusal_problem(silk::InbetweenMethod::Silk, "frame 3 of the window is not finite", bandai, gaps,
                                              *tiny(), silk::fuzz::kSilkHoldsBelow) == "");
  CHECK(silk::fuzz::inbetween_refusal_problem(silk::InbetweenMethod::Silk, "frame 3 of the window is not finite", bandai, gaps,
                                              *tiny(), 1000.0) != "");
  CHECK(silk::fuzz::inbetween_refusal_problem(silk::InbetweenMethod::Interp, "cannot retarget: the clip's legs have no length",
                                              lafan_clip, gaps, *tiny(), 100.0) != "");
}
