// The benchmark protocols: windows, split, normalisation, statistics and scoring, on the
// LaFAN1 excerpts and the Bandai Namco data.
#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>
#include <random>

#include <nlohmann/json.hpp>

#include "silk/benchmark.hpp"
#include "silk/bvh.hpp"
#include "silk/edit.hpp"
#include "silk/error.hpp"
#include "silk/kinematics.hpp"
#include "silk/model_file.hpp"
#include "test_support.hpp"

using namespace silk;

namespace {

std::vector<std::string> bvh_below(const std::string& dir) {
  std::vector<std::string> out;
  for (const auto& e : std::filesystem::recursive_directory_iterator(dir))
    if (e.path().extension() == ".bvh") out.push_back(e.path().string());
  std::sort(out.begin(), out.end());
  return out;
}

// The LaFAN1 excerpts under their original names, split by subject as the benchmark does.
struct Lafan {
  std::vector<std::string> train, test;
  Lafan() {
    for (const std::string& f : bvh_below(test::unpacked_data("lafan1")))
      (lafan1_subject(f) == "subject5" ? test : train).push_back(f);
  }
};

Protocol lafan1_protocol() {
  Protocol p;
  p.name = "lafan1";
  return p;
}

}  // namespace

TEST_CASE("windows follow RMIB's strict rule i + W < frames") {
  CHECK(window_starts(65, 65, 40).empty());
  CHECK(window_starts(66, 65, 40) == std::vector<int>{0});
  CHECK(window_starts(106, 65, 40) == std::vector<int>{0, 40});  // 40 + 65 = 105 < 106
  CHECK(window_starts(105, 65, 40) == std::vector<int>{0});      // 105 is not < 105
  for (int n : {1800, 7840, 5000, 66, 200})
    CHECK(static_cast<int>(window_starts(n, 65, 40).size()) == (n - 65 - 1) / 40 + 1);
  CHECK_THROWS_AS(window_starts(100, 0, 40), Error);
}

TEST_CASE("file names give the LaFAN1 subject and the Bandai Namco split") {
  CHECK(lafan1_subject("some/dir/walk1_subject5.bvh") == "subject5");
  CHECK(lafan1_subject("fallAndGetUp3_subject1.bvh") == "subject1");
  CHECK(lafan1_subject("run1_subject5__frames0-1799.bvh") == "subject5");  // a trimmed excerpt
  CHECK_THROWS(lafan1_subject("walk1_subjectX.bvh"));
  CHECK_THROWS_WITH(lafan1_subject("walk1.bvh"), Catch::Contains("walk1.bvh"));

  CHECK(bandai_split("dataset-2_walk_normal_001.bvh") == BandaiSplit::TestTakes);
  CHECK(bandai_split("dataset-2_walk-turn-left_active_041.bvh") == BandaiSplit::TestTakes);
  CHECK(bandai_split("dataset-2_walk_normal_002.bvh") == BandaiSplit::Train);
  CHECK(bandai_split("dataset-2_walk_normal_010.bvh") == BandaiSplit::Train);
  CHECK(bandai_split("dataset-1_walk_angry_001.bvh") == BandaiSplit::TestStyles);
  CHECK(bandai_split("dataset-1_bow_childish_001.bvh") == BandaiSplit::TestStyles);
  CHECK(bandai_split("dataset-1_walk_normal_001.bvh") == BandaiSplit::Train);
  CHECK_THROWS_WITH(bandai_split("my_clip.bvh"), Catch::Contains("my_clip.bvh") && Catch::Contains("--test-files"));
  CHECK(parse_bandai_split("test-styles") == BandaiSplit::TestStyles);
  CHECK_THROWS_AS(parse_bandai_split("validation"), Error);
}

TEST_CASE("the Bandai Namco split gives the expected window counts") {
  std::map<BandaiSplit, std::vector<std::string>> split;
  for (const std::string& f : bvh_below(test::unpacked_data("bandai"))) split[bandai_split(f)].push_back(f);
  auto count_windows = [](const std::vector<std::string>& files) {
    int windows = 0;
    for (const std::string& f : files) windows += static_cast<int>(window_starts(read_bvh_file(f).frames(), 65, 40).size());
    return windows;
  };
  CHECK(split[BandaiSplit::TestTakes].size() == 319);
  CHECK(split[BandaiSplit::TestStyles].size() == 22);
  CHECK(count_windows(split[BandaiSplit::TestTakes]) == 685);
  CHECK(count_windows(split[BandaiSplit::TestStyles]) == 55);
  CHECK(split[BandaiSplit::Train].size() == 3043 - 319 - 22);
}

TEST_CASE("normalise_window centres the hips and faces +X at the last context frame") {
  for (const std::string& file : {test::shared_data("lafan1-excerpts/run1_subject5__frames0-1799.bvh"),
                                  test::unpacked_data("bandai/Bandai-Namco-Research-Motiondataset-2/data/dataset-2_walk-turn-left_normal_003.bvh")}) {
    const Clip clip = read_bvh_file(file);
    const SkeletonProfile profile = match_profile(clip.skeleton);
    const std::vector<int> starts = window_starts(clip.frames(), 65, 40);
    REQUIRE(starts.size() >= 2);
    for (int start : starts) {
      Poses window = clip.local.slice(start, 65);
      const Poses before = forward_kinematics(clip.skeleton, window);
      normalise_window(window, clip.skeleton, profile, 9);
      const Poses after = forward_kinematics(clip.skeleton, window);

      dvec3 mean(0.0);
      for (int f = 0; f < 65; ++f) mean += after.position(f, profile.hip) / 65.0;
      CHECK(std::abs(mean.x) < 1e-9);
      CHECK(std::abs(mean.z) < 1e-9);
      const dvec3 forward = after.rotation(9, profile.hip) * profile.forward;
      CHECK(std::abs(forward.z) < 1e-9);
      CHECK(forward.x > 0);
      // A rigid motion of the whole window: heights and distances are kept, joints below the
      // root keep their local transforms.
      for (int f = 0; f < 65; f += 16)
        for (int j = 0; j < clip.skeleton.size(); ++j) {
          CHECK(after.position(f, j).y == Approx(before.position(f, j).y).margin(1e-9));
          CHECK(glm::distance(after.position(f, j), after.position(f, profile.hip)) ==
                Approx(glm::distance(before.position(f, j), before.position(f, profile.hip))).margin(1e-9));
          if (j > 0) CHECK(window.rotation(f, j) == clip.local.rotation(start + f, j));
        }
    }
  }
}

TEST_CASE("LaFAN1 statistics from the excerpts of subjects 1-4 have RMIB's shape") {
  const Lafan lafan;
  REQUIRE(lafan.train.size() == 5);
  REQUIRE(lafan.test.size() == 1);
  const BenchmarkStats stats = compute_stats(lafan.train, lafan1_protocol());
  // dance1_subject1 (1800 frames), dance1_subject2 (10), fallAndGetUp3 (1800), jumps1 (1800), walk1 (1800)
  CHECK(stats.windows == 4 * static_cast<long long>(window_starts(1800, 50, 20).size()));
  REQUIRE(stats.mean.size() == 22);
  CHECK(std::abs(stats.mean[0].x) < 1e-9);  // every window is centred on its hips' mean
  CHECK(std::abs(stats.mean[0].z) < 1e-9);
  CHECK(stats.mean[0].y > 70);
  CHECK(stats.mean[0].y < 100);
  CHECK(stats.mean[3].z < 0);   // LeftFoot: the character's left is -Z when facing +X
  CHECK(stats.mean[7].z > 0);   // RightFoot
  for (const dvec3& s : stats.std) CHECK(glm::all(glm::greaterThan(s, dvec3(0.0))));
  // The offsets are the first window's first frame (dance1_subject1 sorts first): the header's.
  const Clip first = read_bvh_file(lafan.train.front());
  for (int j = 1; j < 22; ++j)
    CHECK(glm::distance(stats.offsets[j], first.skeleton.joints[j].offset) < 1e-6);
}

TEST_CASE("baselines on the LaFAN1 excerpt: interpolation beats zero-velocity everywhere") {
  const Lafan lafan;
  const Protocol protocol = lafan1_protocol();
  const BenchmarkStats stats = compute_stats(lafan.train, protocol);
  const Dataset test = load_dataset(lafan.test);
  const std::vector<Poses> windows = test_windows(test, protocol, stats);
  CHECK(windows.size() == window_starts(1800, 65, 40).size());
  const BenchmarkResult r = evaluate(test, windows, stats, protocol, baseline_methods(test.profile));
  REQUIRE(r.methods.size() == 2);
  const auto& zerov = r.methods[0].by_length;
  const auto& interp = r.methods[1].by_length;
  for (int L : {5, 15, 30, 45}) {
    INFO("L = " << L);
    CHECK(interp.at(L).l2p < zerov.at(L).l2p);
    CHECK(interp.at(L).l2q < zerov.at(L).l2q);
    CHECK(interp.at(L).npss < zerov.at(L).npss);
    CHECK(interp.at(L).l2p > 0);
  }
  for (int L : {15, 30, 45}) {  // longer gaps are harder
    CHECK(interp.at(L).l2p > interp.at(L - (L == 15 ? 10 : 15)).l2p);
    CHECK(zerov.at(L).l2q > zerov.at(L - (L == 15 ? 10 : 15)).l2q);
  }
  for (int L : {15, 30, 45}) {  // zero velocity holds the pose, then jumps onto the target key
    INFO("KA at L = " << L << ": zerov " << zerov.at(L).key_acceleration << ", interp "
                      << interp.at(L).key_acceleration << ", truth " << r.truth_key_acceleration.at(L));
    CHECK(zerov.at(L).key_acceleration > 3 * r.truth_key_acceleration.at(L));
    CHECK(zerov.at(L).key_acceleration > interp.at(L).key_acceleration);
    CHECK(r.truth_key_acceleration.at(L) > 0);
    // RS: zero velocity turns every joint from the held pose to the target's in one frame;
    // interpolation spreads that turn over the gap, so it steps less than the capture itself.
    INFO("RS at L = " << L << ": zerov " << zerov.at(L).rotation_step << ", interp "
                      << interp.at(L).rotation_step << ", truth " << r.truth_rotation_step.at(L));
    CHECK(zerov.at(L).rotation_step > 2 * r.truth_rotation_step.at(L));
    CHECK(interp.at(L).rotation_step < r.truth_rotation_step.at(L));
    CHECK(r.truth_rotation_step.at(L) > 0);
    // POP: the held pose turns to the target's in one frame, far beyond any capture's step in
    // most windows; interpolation never outruns the capture's own largest step by 30 degrees.
    CHECK(zerov.at(L).pop_rate > 0.5);
    CHECK(interp.at(L).pop_rate == 0);
  }

  const nlohmann::json j = nlohmann::json::parse(to_json(r));
  CHECK(j["protocol"] == "lafan1");
  CHECK(j["windows"] == static_cast<int>(windows.size()));
  CHECK(j["methods"]["interp"]["L2P"]["30"].get<double>() == interp.at(30).l2p);
  CHECK(j["methods"]["zerov"]["NPSS"]["45"].get<double>() == zerov.at(45).npss);
  CHECK(j["methods"]["zerov"]["KA"]["30"].get<double>() == zerov.at(30).key_acceleration);
  CHECK(j["ground_truth"]["KA"]["5"].get<double>() == r.truth_key_acceleration.at(5));
  CHECK(j["methods"]["interp"]["RS"]["15"].get<double>() == interp.at(15).rotation_step);
  CHECK(j["ground_truth"]["RS"]["45"].get<double>() == r.truth_rotation_step.at(45));
  CHECK(j["methods"]["zerov"]["POP"]["30"].get<double>() == zerov.at(30).pop_rate);
  const std::string table = format_table(r);
  CHECK_THAT(table, Catch::Contains("L2Q") && Catch::Contains("NPSS") && Catch::Contains("(1.00x)") &&
                        Catch::Contains("\nKA ") && Catch::Contains("KA: key acceleration") &&
                        Catch::Contains("\nRS ") && Catch::Contains("RS: rotation step") &&
                        Catch::Contains("\nPOP ") && Catch::Contains("POP: the share of windows"));
}

TEST_CASE("the benchmark scores the truth as 0, also with flipped quaternion signs, and blanks the gap") {
  const Lafan lafan;
  const Protocol protocol = lafan1_protocol();
  const BenchmarkStats stats = compute_stats(lafan.train, protocol);
  const Dataset test = load_dataset(lafan.test);
  std::vector<Poses> windows = test_windows(test, protocol, stats);
  windows.resize(8);

  // A method that knows the truth: every window is told apart by its frame-0 root position.
  std::mt19937 rng(7);
  const Method oracle = [&](Poses& w, int context, int target) {
    for (const Poses& truth : windows)
      if (truth.position(0, 0) == w.position(0, 0))
        for (int f = context; f < target; ++f)
          for (int j = 0; j < w.joints; ++j) {
            w.position(f, j) = truth.position(f, j);
            w.rotation(f, j) = (rng() & 1) ? -truth.rotation(f, j) : truth.rotation(f, j);
          }
  };
  bool gap_blanked = true;
  const Method peek = [&](Poses& w, int context, int target) {
    for (int f = context; f < target; ++f)
      if (!std::isnan(w.position(f, 0).x)) gap_blanked = false;
    oracle(w, context, target);
  };
  const BenchmarkResult r = evaluate(test, windows, stats, protocol, {{"truth", oracle}, {"peek", peek}});
  for (const auto& m : r.methods)
    for (const auto& [L, s] : m.by_length) {
      CHECK(s.l2p < 1e-9);
      CHECK(s.l2q < 1e-9);
      CHECK(s.npss < 1e-9);
      CHECK(s.key_acceleration == Approx(r.truth_key_acceleration.at(L)).epsilon(1e-9));  // no pop at the keys
      CHECK(s.rotation_step == Approx(r.truth_rotation_step.at(L)).epsilon(1e-9));        // signs do not count
    }
  CHECK(gap_blanked);

  const Method lazy = [](Poses&, int, int) {};
  CHECK_THROWS_WITH(evaluate(test, windows, stats, protocol, {{"lazy", lazy}}), Catch::Contains("lazy"));
  const Method vandal = [](Poses& w, int, int) { w.rotation(0, 0) = dquat(1, 0, 0, 0); };
  CHECK_THROWS_WITH(evaluate(test, windows, stats, protocol, {{"vandal", vandal}}),
                    Catch::Contains("outside the gap"));
}

TEST_CASE("the clips benchmark counts its windows and gaps in 30 fps frames whatever the clip's rate") {
  // LaFAN1's walk (30 fps) and the same resampled to 20 and 60 fps: the windows lie at the same
  // times, so their counts and interpolation's scores barely move with the rate.
  const test::TempFolder folder("silk-clips-benchmark");
  const Clip walk = read_bvh_file(test::shared_data("lafan1-excerpts/walk1_subject1__frames0-1799.bvh"));
  std::map<int, BenchmarkResult> by_fps;
  for (int fps : {30, 20, 60}) {
    const std::string path = folder.file("walk-" + std::to_string(fps) + ".bvh");
    write_bvh_file(fps == 30 ? walk : resample(walk, 1.0 / fps), path);
    by_fps[fps] = benchmark_clips({path}, nullptr);
  }
  const BenchmarkResult& at30 = by_fps.at(30);
  for (const auto& [fps, r] : by_fps) {
    INFO(fps << " fps");
    CHECK(r.protocol == "clips");
    CHECK(r.default_method == "interp");
    CHECK(std::abs(r.windows - at30.windows) <= 2);
    REQUIRE(r.methods.size() == 2);
    CHECK(r.methods[0].method == "zerov");
    CHECK(r.methods[1].method == "interp");
    for (int L : {5, 15, 30, 45}) {
      INFO("L = " << L);
      REQUIRE(r.methods[1].by_length.count(L) == 1);
      const Scores& interp = r.methods[1].by_length.at(L);
      CHECK(interp.l2p < r.methods[0].by_length.at(L).l2p);
      CHECK(interp.l2p == Approx(at30.methods[1].by_length.at(L).l2p).epsilon(0.15));
      CHECK(interp.l2q == Approx(at30.methods[1].by_length.at(L).l2q).epsilon(0.15));
    }
  }
}

TEST_CASE("the clips benchmark runs SILK at 20 fps where L = 45 rounds to a longer gap") {
  // 46 frames at 30 fps are 30.7 at 20: the gap of 30 frames between keys 1.55 s apart takes
  // 46 model frames, one more than L.
  const test::TempFolder folder("silk-clips-benchmark");
  const std::string path = folder.file("walk-20.bvh");
  write_bvh_file(resample(read_bvh_file(test::shared_data("lafan1-excerpts/walk1_subject1__frames0-1799.bvh")), 1.0 / 20), path);
  const auto model = std::make_shared<const SilkModel>(read_model_file(test::source_path("models/silk-small-bandai.safetensors")));
  const BenchmarkResult r = benchmark_clips({path}, model);
  CHECK(r.default_method == default_silk_method());
  const auto row = [&](const std::string& name) {
    const auto m = std::find_if(r.methods.begin(), r.methods.end(), [&](const MethodScores& s) { return s.method == name; });
    REQUIRE(m != r.methods.end());
    return m->by_length;
  };
  const auto interp = row("interp"), silk = row(default_silk_method());
  for (int L : {5, 15, 30, 45}) {
    INFO("L = " << L);
    CHECK(silk.at(L).l2p < interp.at(L).l2p);
    CHECK(silk.at(L).l2q < interp.at(L).l2q);
  }
}
