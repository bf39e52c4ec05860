// Replays tests/data/fuzz-regressions/<harness>/*: every input a fuzz harness (fuzz/) once
// failed on, and inputs worth keeping that fuzzing turned up. Each folder is replayed with
// its harness's own property (fuzz/fuzz_checks.hpp), so a regression fails here as it failed
// under libFuzzer, and every file also with the reader's contract: parse_bvh returns or
// throws a silk::Error. A folder named after no harness is an error: a new harness (a model
// file reader, a keys parser, ...) adds its check to kHarnesses with its folder.
#include <catch2/catch.hpp>

#include <algorithm>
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
      silk::model_rig(silk::fuzz::fixture_model(silk::test::source_path("models/fixtures/tiny.safetensors"))));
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
  // The whole path on a real clip: every method fills the gaps; and its refusals.
  CHECK(check_inbetween("0-9,20,40,41,70\n" + good) == "");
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
