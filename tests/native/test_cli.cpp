// The silk command-line tool, run as a user runs it.
#include <catch2/catch.hpp>

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include <cstdio>
#include <nlohmann/json.hpp>

#include "test_support.hpp"

namespace {

struct Run {
  int status;
  std::string out;  // stdout and stderr together
};

Run run(const std::string& args, bool with_stderr = true) {
  const std::string command = std::string("'") + SILK_CLI_PATH + "' " + args + (with_stderr ? " 2>&1" : " 2>/dev/null");
  FILE* pipe = popen(command.c_str(), "r");
  REQUIRE(pipe != nullptr);
  std::string out;
  char buf[4096];
  for (std::size_t n; (n = fread(buf, 1, sizeof buf, pipe)) > 0;) out.append(buf, n);
  const int status = pclose(pipe);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

std::string quoted(const std::string& path) { return "'" + path + "'"; }

}  // namespace

TEST_CASE("silk info describes a clip and its skeleton profile") {
  const Run lafan = run("info " + quoted(silk::test::shared_data("lafan1-excerpts/run1_subject5__frames0-1799.bvh")));
  CHECK(lafan.status == 0);
  CHECK_THAT(lafan.out, Catch::Contains("frames      1800") && Catch::Contains("lafan1") &&
                            Catch::Contains("LeftUpLeg") && Catch::Contains("Zrotation"));

  const Run cmu = run("info " + quoted(silk::test::shared_data("cmu/131_01.bvh")));
  CHECK(cmu.status == 0);
  CHECK_THAT(cmu.out, Catch::Contains("joints      31") && Catch::Contains("heuristic"));

  const Run bandai = run("info " + quoted(silk::test::source_path("samples/bandai/dataset-2_walk_normal_001.bvh")));
  CHECK(bandai.status == 0);
  CHECK_THAT(bandai.out, Catch::Contains("bandai-namco") && Catch::Contains("joint_Root"));
}

TEST_CASE("silk refuses bad input and bad usage with a message and an exit code") {
  const Run missing = run("info no-such-file.bvh");
  CHECK(missing.status == 1);
  CHECK_THAT(missing.out, Catch::Contains("no-such-file.bvh"));

  const std::vector<std::string> malformed = silk::test::list_files(silk::test::test_data("malformed"), ".bvh");
  REQUIRE(!malformed.empty());
  for (const std::string& f : malformed) {
    const Run r = run("info " + quoted(f));
    INFO(f << "\n" << r.out);
    CHECK(r.status == 1);
    CHECK_THAT(r.out, Catch::StartsWith("silk: ") && Catch::Contains(f.substr(f.rfind('/') + 1)));
  }

  CHECK(run("").status == 2);
  CHECK(run("frobnicate").status == 2);
  CHECK(run("benchmark").status == 2);
  CHECK(run("benchmark lafan1").status == 2);
  const Run split = run("benchmark bandai --data " + quoted(silk::test::source_path("samples/bandai")) + " --split train");
  CHECK(split.status == 2);
  CHECK_THAT(split.out, Catch::Contains("test-takes"));
  CHECK(run("benchmark bandai --data " + quoted(silk::test::source_path("samples/bandai")) + " --frobnicate").status == 2);
  const Run no_test = run("benchmark lafan1 --data " + quoted(silk::test::source_path("samples/bandai")));
  CHECK(no_test.status == 1);
}

TEST_CASE("silk benchmark bandai on the bundled sample prints the table and the JSON") {
  const std::string data = quoted(silk::test::source_path("samples/bandai"));
  const Run table = run("benchmark bandai --data " + data);
  CHECK(table.status == 0);
  CHECK_THAT(table.out, Catch::Contains("interp") && Catch::Contains("zerov") && Catch::Contains("L=45"));

  const Run json = run("benchmark bandai --data " + data + " --json", false);
  REQUIRE(json.status == 0);
  const nlohmann::json j = nlohmann::json::parse(json.out);
  CHECK(j["protocol"] == "bandai");
  CHECK(j["windows"].get<int>() > 0);
  for (const char* method : {"zerov", "interp"})
    for (const char* metric : {"L2P", "L2Q", "NPSS"})
      for (const char* L : {"5", "15", "30", "45"}) CHECK(j["methods"][method][metric][L].is_number());
  CHECK(j["methods"].size() == 2);

  // --test-files scores any clip with the train split's statistics.
  const Run other = run("benchmark bandai --data " + data + " --json --test-files " +
                            quoted(silk::test::shared_data("lafan1-excerpts/run1_subject5__frames0-1799.bvh")));
  CHECK(other.status == 1);  // a LaFAN1 clip does not have the Bandai Namco skeleton
  CHECK_THAT(other.out, Catch::Contains("skeleton"));
}

TEST_CASE("silk inbetween writes the clip with its gaps filled and every other line as it was") {
  namespace fs = std::filesystem;
  const silk::test::TempFolder folder("silk-cli");  // removed even when a check fails
  const fs::path& dir = folder.path;
  const std::string in = silk::test::source_path("samples/bandai/dataset-2_walk_normal_001.bvh");
  const std::string model = silk::test::source_path("models/fixtures/tiny.safetensors");
  const std::string out = (dir / "out.bvh").string();

  const Run r = run("inbetween " + quoted(in) + " --keys 0-9,40,80 --model " + quoted(model) + " -o " + quoted(out));
  INFO(r.out);
  REQUIRE(r.status == 0);
  CHECK_THAT(r.out, Catch::Contains("gap 10-39: 30 frames") && Catch::Contains("gap 41-79: 39 frames") &&
                        Catch::Contains("in-betweened 69 frames in 2 gaps in ") && Catch::Contains("ms"));
  // One gap of one frame is said in the singular.
  const Run one = run("inbetween " + quoted(in) + " --keys 0-9,11 --model " + quoted(model) + " -o " + quoted((dir / "one.bvh").string()));
  CHECK_THAT(one.out, Catch::Contains("in-betweened 1 frame in 1 gap in "));
  const std::string source = silk::test::read_text(in), written = silk::test::read_text(out);
  auto lines = [](const std::string& text) {
    std::vector<std::string> v;
    std::stringstream ss(text);
    for (std::string line; std::getline(ss, line);) v.push_back(line);
    return v;
  };
  const std::vector<std::string> a = lines(source), b = lines(written);
  REQUIRE(a.size() == b.size());
  const std::size_t first_frame = static_cast<std::size_t>(std::find_if(a.begin(), a.end(), [](const std::string& l) {
                                    return l.rfind("Frame Time", 0) == 0;
                                  }) - a.begin()) + 1;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const long f = static_cast<long>(i) - static_cast<long>(first_frame);
    const bool in_gap = (f > 9 && f < 40) || (f > 40 && f < 80);
    if (in_gap) CHECK(a[i] != b[i]);
    else CHECK(a[i] == b[i]);
  }

  // Refusals: an existing output without --force, the input as output, no gap, bad keys.
  CHECK(run("inbetween " + quoted(in) + " --keys 0-9,40 --method interp -o " + quoted(out)).status == 1);
  CHECK(run("inbetween " + quoted(in) + " --keys 0-9,40 --method interp -o " + quoted(out) + " --force").status == 0);
  CHECK_THAT(run("inbetween " + quoted(in) + " --keys 0,40 --method interp -o " + quoted(in)).out,
             Catch::Contains("would replace the input"));
  CHECK(silk::test::read_text(in) == source);
  CHECK_THAT(run("inbetween " + quoted(in) + " --keys 0-9 --method interp -o " + quoted((dir / "x.bvh").string())).out,
             Catch::Contains("no gap"));
  CHECK_THAT(run("inbetween " + quoted(in) + " --keys 0,9000 --method interp -o " + quoted((dir / "x.bvh").string())).out,
             Catch::Contains("past the clip's last frame"));
  CHECK_THAT(run("inbetween " + quoted(in) + " --keys 40,9 --method interp -o " + quoted((dir / "x.bvh").string())).out,
             Catch::Contains("keys must increase"));
  CHECK_THAT(run("inbetween " + quoted(in) + " --keys 0,200 --model " + quoted(model) + " -o " + quoted((dir / "x.bvh").string())).out,
             Catch::Contains("add a key"));
  // Another rig goes through the retargeting; a skeleton that is no humanoid is refused with
  // the reason, and nothing is written.
  const std::string lafan = silk::test::shared_data("lafan1-excerpts/run1_subject5__frames0-1799.bvh");
  CHECK_THAT(run("inbetween " + quoted(lafan) + " --keys 0-9,40 --model " + quoted(model) + " -o " + quoted((dir / "l.bvh").string())).out,
             Catch::Contains("retargeted onto the model's skeleton"));
  const std::string chain = (dir / "chain.bvh").string();
  {
    std::ofstream f(chain);
    f << "HIERARCHY\nROOT a\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
         " JOINT b\n {\n  OFFSET 0 10 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n  End Site\n  {\n   OFFSET 0 10 0\n  }\n }\n}\n"
         "MOTION\nFrames: 50\nFrame Time: 0.0333333\n";
    for (int i = 0; i < 50; ++i) f << i << " 0 0 0 0 " << i << " 0 0 0\n";
  }
  CHECK_THAT(run("inbetween " + quoted(chain) + " --keys 0-9,40 --model " + quoted(model) + " -o " + quoted((dir / "x.bvh").string())).out,
             Catch::Contains("SILK cannot run") && Catch::Contains("interpolation"));
  CHECK(!fs::exists(dir / "x.bvh"));
  CHECK(run("inbetween " + quoted(chain) + " --keys 0-9,40 --method interp -o " + quoted((dir / "x.bvh").string())).status == 0);
  CHECK(run("inbetween " + quoted(in) + " --keys 0,20 --method sideways -o " + quoted((dir / "y.bvh").string())).status == 1);
}

TEST_CASE("silk inbetween --ik: off, limbs and limbs+feet (the default) change only the gaps") {
  namespace fs = std::filesystem;
  const silk::test::TempFolder folder("silk-cli-ik");  // removed even when a check fails
  const fs::path& dir = folder.path;
  const std::string in = silk::test::source_path("samples/bandai/dataset-2_walk_normal_001.bvh");
  const std::string model = silk::test::source_path("models/silk-small-bandai.safetensors");
  std::map<std::string, std::string> written;
  for (const std::string& ik : std::vector<std::string>{"off", "limbs", "limbs+feet", ""}) {
    const std::string out = (dir / ("ik-" + (ik.empty() ? std::string("default") : ik) + ".bvh")).string();
    const Run r = run("inbetween " + quoted(in) + " --keys 0-9,40,70 --model " + quoted(model) +
                      (ik.empty() ? "" : " --ik " + ik) + " -o " + quoted(out));
    INFO(r.out);
    REQUIRE(r.status == 0);
    CHECK_THAT(r.out, Catch::Contains("IK " + (ik.empty() ? std::string("limbs+feet") : ik)));
    written[ik] = silk::test::read_text(out);
  }
  CHECK(written[""] == written["limbs+feet"]);
  CHECK(written["off"] != written["limbs"]);
  CHECK(written["limbs"] != written["limbs+feet"]);
  // Only the gaps' lines differ between the settings.
  auto lines = [](const std::string& text) {
    std::vector<std::string> v;
    std::stringstream ss(text);
    for (std::string line; std::getline(ss, line);) v.push_back(line);
    return v;
  };
  const std::vector<std::string> a = lines(written["off"]), b = lines(written["limbs+feet"]);
  REQUIRE(a.size() == b.size());
  const std::size_t first_frame = static_cast<std::size_t>(std::find_if(a.begin(), a.end(), [](const std::string& l) {
                                    return l.rfind("Frame Time", 0) == 0;
                                  }) - a.begin()) + 1;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const long f = static_cast<long>(i) - static_cast<long>(first_frame);
    if (!((f > 9 && f < 40) || (f > 40 && f < 70))) CHECK(a[i] == b[i]);
  }
  const Run bad = run("inbetween " + quoted(in) + " --keys 0-9,40 --model " + quoted(model) + " --ik feet -o " +
                      quoted((dir / "bad.bvh").string()));
  CHECK(bad.status == 2);
  CHECK_THAT(bad.out, Catch::Contains("unknown IK setting 'feet'") && Catch::Contains("off, limbs or limbs+feet"));
  CHECK_THAT(run("--help").out, Catch::Contains("--ik off|limbs|limbs+feet"));
}

TEST_CASE("silk benchmark bandai --model prints a row per IK setting and foot skating") {
  const std::string data = quoted(silk::test::source_path("samples/bandai"));
  const std::string model = quoted(silk::test::source_path("models/silk-small-bandai.safetensors"));
  const Run table = run("benchmark bandai --data " + data + " --model " + model, false);
  REQUIRE(table.status == 0);
  CHECK_THAT(table.out, Catch::Contains("silk+mirror+limbs+feet") && Catch::Contains("silk+mirror+limbs ") &&
                            Catch::Contains("silk+mirror ") &&
                            Catch::Contains("\nFS ") && Catch::Contains("\nKA ") && Catch::Contains("ground truth"));
  const Run json = run("benchmark bandai --data " + data + " --model " + model + " --json", false);
  REQUIRE(json.status == 0);
  const nlohmann::json j = nlohmann::json::parse(json.out);
  for (const char* method : {"zerov", "interp", "silk", "silk+mirror", "silk+mirror+limbs", "silk+mirror+limbs+feet"})
    for (const char* metric : {"L2P", "L2Q", "NPSS", "FS", "KA", "RS", "POP", "bone_length_error"})
      for (const char* L : {"5", "15", "30", "45"}) CHECK(j["methods"][method][metric][L].is_number());
  for (const char* L : {"5", "15", "30", "45"}) {
    CHECK(j["ground_truth"]["FS"][L].get<double>() > 0);
    CHECK(j["ground_truth"]["KA"][L].get<double>() > 0);
    CHECK(j["ground_truth"]["RS"][L].get<double>() > 0);
    CHECK(j["methods"]["zerov"]["FS"][L].get<double>() == 0);  // a still foot does not skate
    CHECK(j["methods"]["silk+mirror+limbs+feet"]["bone_length_error"][L].get<double>() < 1e-6);
    CHECK(j["methods"]["silk+mirror+limbs+feet"]["FS"][L].get<double>() < j["methods"]["silk+mirror"]["FS"][L].get<double>());
  }
}

TEST_CASE("silk benchmark lafan1 on the six LaFAN1 excerpts gives the README's baseline table") {
  // The digits README.md prints in "Benchmarks > LaFAN1 (RMIB)" for `silk benchmark lafan1
  // --data ../shared/data/lafan1-excerpts` (L2Q and L2P to 4 decimals, NPSS to 5), which the
  // official benchmark code (Harvey et al. 2020, benchmarks.py) also gives on these six files.
  const Run json = run("benchmark lafan1 --data " + quoted(silk::test::shared_data("lafan1-excerpts")) + " --json", false);
  REQUIRE(json.status == 0);
  const nlohmann::json j = nlohmann::json::parse(json.out);
  CHECK(j["protocol"] == "lafan1");
  CHECK(j["windows"] == 44);
  const struct {
    const char* method;
    const char* metric;
    double at[4];  // L = 5, 15, 30, 45
  } readme[] = {
      {"zerov", "L2Q", {0.9203, 1.6099, 1.9958, 2.4280}},     {"interp", "L2Q", {0.3870, 1.0814, 1.2802, 1.5423}},
      {"zerov", "L2P", {4.3029, 10.0649, 18.5564, 27.4787}},  {"interp", "L2P", {1.8331, 4.2815, 6.5061, 10.0260}},
      {"zerov", "NPSS", {0.01284, 0.12686, 0.44244, 0.91028}}, {"interp", "NPSS", {0.00613, 0.10777, 0.36013, 0.76729}},
  };
  const char* lengths[] = {"5", "15", "30", "45"};
  for (const auto& row : readme)
    for (int k = 0; k < 4; ++k) {
      INFO(row.method << " " << row.metric << " at L = " << lengths[k]);
      const double value = j["methods"][row.method][row.metric][lengths[k]].get<double>();
      CHECK(std::abs(value - row.at[k]) <= 1e-4);
    }
}

TEST_CASE("the shipped model beats interpolation on Bandai Namco test-takes at every L on L2P, L2Q and NPSS") {
  // The unpacked Bandai Namco data (scripts/unpack-data); one run of the whole split, about a minute.
  const std::string data = silk::test::unpacked_data("bandai");
  REQUIRE(std::filesystem::is_directory(data));
  const Run json = run("benchmark bandai --data " + quoted(data) + " --split test-takes --model " +
                           quoted(silk::test::source_path("models/silk-small-bandai.safetensors")) + " --json",
                       false);
  REQUIRE(json.status == 0);
  const nlohmann::json j = nlohmann::json::parse(json.out);
  CHECK(j["protocol"] == "bandai");
  CHECK(j["windows"].get<int>() > 0);
  const nlohmann::json& methods = j["methods"];
  // The network's own row, and the row `silk inbetween` gives by default (with its IK).
  const std::string default_row = j["default_method"].get<std::string>();
  for (const std::string& row : {std::string("silk"), default_row})
    for (const char* metric : {"L2P", "L2Q", "NPSS"})
      for (const char* L : {"5", "15", "30", "45"}) {
        INFO(row << " " << metric << " at L = " << L);
        CHECK(methods.at(row).at(metric).at(L).get<double>() < methods.at("interp").at(metric).at(L).get<double>());
      }
}

TEST_CASE("silk benchmark clips scores clips of two rigs and rates in one JSON and refuses a clip too short") {
  const std::string cmu = quoted(silk::test::shared_data("cmu/131_01.bvh"));
  const std::string lafan = quoted(silk::test::shared_data("lafan1-excerpts/walk1_subject1__frames0-1799.bvh"));
  const auto scored = [](const std::string& files) {
    const Run r = run("benchmark clips " + files + " --json", false);
    REQUIRE(r.status == 0);
    return nlohmann::json::parse(r.out);
  };
  const nlohmann::json both = scored(cmu + " " + lafan);
  CHECK(both["protocol"] == "clips");
  CHECK(both["default_method"] == "interp");
  CHECK(both["methods"].size() == 2);
  for (const char* L : {"5", "15", "30", "45"}) {
    INFO("L = " << L);
    for (const char* method : {"zerov", "interp"})
      for (const char* metric : {"L2P", "L2Q", "NPSS", "FS", "KA", "RS", "POP"}) CHECK(both["methods"][method][metric][L].is_number());
    for (const char* metric : {"FS", "KA", "RS"}) CHECK(both["ground_truth"][metric][L].get<double>() > 0.0);
    CHECK(both["methods"]["interp"]["L2P"][L].get<double>() < both["methods"]["zerov"]["L2P"][L].get<double>());
  }
  // Each rig and rate is windowed on its own, and the groups merged.
  CHECK(both["windows"].get<int>() == scored(cmu)["windows"].get<int>() + scored(lafan)["windows"].get<int>());

  const std::string tiny = silk::test::shared_data("lafan1-excerpts/dance1_subject2__frames0-9.bvh");
  const Run short_clip = run("benchmark clips " + quoted(tiny));
  CHECK(short_clip.status == 1);
  CHECK_THAT(short_clip.out, Catch::Contains(tiny + ": 10 frames, too short for the benchmark") && Catch::Contains("66 frames at 30 fps"));
}

// The retargeting issue's first measure: the Bandai Namco model, through the retargeting, on
// another rig's benchmark (the README's LaFAN1 table). Mirror averaging is what makes the
// default beat interpolation in L2Q at L = 45 there (one pass ties it), so both are pinned.
TEST_CASE("on the six LaFAN1 excerpts the shipped model's default beats interpolation at every L, and mirror averaging beats one pass") {
  const Run json = run("benchmark lafan1 --data " + quoted(silk::test::shared_data("lafan1-excerpts")) + " --model " +
                           quoted(silk::test::source_path("models/silk-small-bandai.safetensors")) + " --json",
                       false);
  REQUIRE(json.status == 0);
  const nlohmann::json j = nlohmann::json::parse(json.out);
  const nlohmann::json& methods = j["methods"];
  const std::string default_row = j["default_method"].get<std::string>();
  CHECK(default_row == "silk+mirror+limbs+feet");
  const auto value = [&](const std::string& row, const char* metric, const char* L) {
    return methods.at(row).at(metric).at(L).get<double>();
  };
  for (const char* metric : {"L2P", "L2Q", "NPSS"})
    for (const char* L : {"5", "15", "30", "45"}) {
      INFO(metric << " at L = " << L);
      CHECK(value(default_row, metric, L) < value("interp", metric, L));
      CHECK(value("silk+mirror", metric, L) < value("silk", metric, L));
    }
}
