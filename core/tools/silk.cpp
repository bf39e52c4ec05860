// The silk command-line tool: parses arguments and calls the core library.
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#include "silk/benchmark.hpp"
#include "silk/bvh.hpp"
#include "silk/error.hpp"
#include "silk/profile.hpp"

namespace fs = std::filesystem;

namespace {

const char* kUsage = R"(silk: SILK motion in-betweening

usage:
  silk info FILE.bvh
      joints, frames, frame time and the skeleton profile of a clip
  silk benchmark lafan1 --data DIR [--json]
      the LaFAN1 benchmark (RMIB) on a folder of LaFAN1 files (walk1_subject5.bvh, ...):
      statistics from subjects 1-4, test windows from subject 5
  silk benchmark bandai --data DIR [--split test-takes|test-styles] [--test-files F...] [--json]
      the same protocol on Bandai Namco (BVH files found below DIR); --test-files scores
      other clips with the statistics of the train split
)";

struct UsageError : silk::Error {
  using silk::Error::Error;
};

// Progress of long work on stderr: a line rewritten in place on a terminal, a line every
// tenth of the way otherwise.
silk::Progress stderr_progress() {
  const bool tty = isatty(fileno(stderr));
  return [tty, last = std::string(), step = -1](const std::string& what, int done, int total) mutable {
    const int tenth = total > 0 ? done * 10 / total : 10;
    if (tty) {
      std::fprintf(stderr, "\r%s: %d/%d%s", what.c_str(), done, total, done == total ? "\n" : "");
    } else if (what != last || tenth != step) {
      std::fprintf(stderr, "%s: %d/%d\n", what.c_str(), done, total);
    }
    last = what;
    step = tenth;
  };
}

std::vector<std::string> bvh_files_below(const std::string& dir) {
  if (!fs::is_directory(dir)) throw silk::Error(dir + ": not a folder");
  std::vector<std::string> files;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file() && e.path().extension() == ".bvh") files.push_back(e.path().string());
  std::sort(files.begin(), files.end());
  if (files.empty()) throw silk::Error(dir + ": no .bvh files in this folder");
  return files;
}

std::string axis_name(const silk::dvec3& v) {
  const char* names[] = {"X", "Y", "Z"};
  for (int k = 0; k < 3; ++k)
    if (std::abs(std::abs(v[k]) - 1.0) < 1e-9) return std::string(v[k] > 0 ? "+" : "-") + names[k];
  char buf[96];
  std::snprintf(buf, sizeof buf, "(%.3f, %.3f, %.3f)", v.x, v.y, v.z);
  return buf;
}

int cmd_info(const std::vector<std::string>& args) {
  if (args.size() != 1) throw UsageError("info takes one BVH file");
  const silk::Clip clip = silk::read_bvh_file(args[0]);
  const silk::Skeleton& sk = clip.skeleton;
  std::printf("file        %s\n", args[0].c_str());
  std::printf("joints      %d\n", sk.size());
  std::printf("frames      %d\n", clip.frames());
  std::printf("frame time  %.6f s (%.2f fps)\n", clip.frame_time, 1.0 / clip.frame_time);
  std::printf("duration    %.3f s\n", clip.frames() * clip.frame_time);
  try {
    const silk::SkeletonProfile p = silk::match_profile(sk);
    std::printf("profile     %s (hip %s, forward %s)\n", p.name.c_str(), sk.joints[p.hip].name.c_str(),
                axis_name(p.forward).c_str());
    if (!p.known) std::printf("            %s\n", p.message.c_str());
  } catch (const silk::Error& e) {
    std::printf("profile     none: %s\n", e.what());
  }
  std::printf("\n%4s  %-24s %-24s %s\n", "#", "joint", "parent", "channels");
  for (int j = 0; j < sk.size(); ++j) {
    const silk::Joint& joint = sk.joints[j];
    std::string channels;
    for (const silk::Channel& c : joint.channels)
      channels += std::string(" ") + "XYZ"[static_cast<int>(c.axis)] +
                  (c.kind == silk::Channel::Kind::Position ? "position" : "rotation");
    std::printf("%4d  %-24s %-24s%s\n", j, joint.name.c_str(),
                joint.parent < 0 ? "-" : sk.joints[joint.parent].name.c_str(), channels.c_str());
  }
  return 0;
}

struct BenchmarkArgs {
  std::string protocol, data, split = "test-takes";
  std::vector<std::string> test_files;
  bool json = false;
};

BenchmarkArgs parse_benchmark_args(const std::vector<std::string>& args) {
  if (args.empty()) throw UsageError("benchmark needs a protocol: lafan1 or bandai");
  BenchmarkArgs b;
  b.protocol = args[0];
  if (b.protocol != "lafan1" && b.protocol != "bandai")
    throw UsageError("unknown benchmark '" + b.protocol + "': expected lafan1 or bandai");
  for (std::size_t i = 1; i < args.size(); ++i) {
    const std::string& a = args[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= args.size()) throw UsageError(a + " needs a value");
      return args[++i];
    };
    if (a == "--data") b.data = value();
    else if (a == "--json") b.json = true;
    else if (a == "--split" && b.protocol == "bandai") b.split = value();
    else if (a == "--test-files" && b.protocol == "bandai") {
      while (i + 1 < args.size() && args[i + 1].rfind("--", 0) != 0) b.test_files.push_back(args[++i]);
      if (b.test_files.empty()) throw UsageError("--test-files needs at least one file");
    } else throw UsageError("unknown option '" + a + "' for benchmark " + b.protocol);
  }
  if (b.data.empty()) throw UsageError("benchmark " + b.protocol + " needs --data DIR");
  return b;
}

int cmd_benchmark(const std::vector<std::string>& args) {
  const BenchmarkArgs b = parse_benchmark_args(args);
  const auto started = std::chrono::steady_clock::now();
  silk::Protocol protocol;
  protocol.name = b.protocol;
  std::vector<std::string> train, test;
  for (const std::string& f : bvh_files_below(b.data)) {
    if (b.protocol == "lafan1") {
      const std::string subject = silk::lafan1_subject(f);
      (subject == "subject5" ? test : train).push_back(f);
    } else {
      const silk::BandaiSplit s = silk::bandai_split(f);
      if (s == silk::BandaiSplit::Train) train.push_back(f);
      else if (b.test_files.empty() && s == silk::parse_bandai_split(b.split)) test.push_back(f);
    }
  }
  if (b.protocol == "bandai" && silk::parse_bandai_split(b.split) == silk::BandaiSplit::Train)
    throw UsageError("--split must be a test split: test-takes or test-styles");
  if (!b.test_files.empty()) test = b.test_files;
  if (train.empty()) throw silk::Error(b.data + ": no training files (" +
                                       (b.protocol == "lafan1" ? "subjects 1-4" : "train split") + ")");
  if (test.empty()) throw silk::Error(b.data + ": no test files (" +
                                      (b.protocol == "lafan1" ? "subject5" : b.split) + ")");

  const silk::Progress progress = stderr_progress();
  const silk::BenchmarkStats stats = silk::compute_stats(train, protocol, progress);
  const silk::Dataset data = silk::load_dataset(test, progress);
  const std::vector<silk::Poses> windows = silk::test_windows(data, protocol, stats);
  const silk::BenchmarkResult result =
      silk::evaluate(data, windows, stats, protocol, silk::baseline_methods(data.profile), progress);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();

  if (b.json) {
    std::cout << silk::to_json(result).dump(2) << "\n";
  } else {
    std::cout << silk::format_table(result);
    std::printf("\n%zu training files (%lld statistics windows), %zu test files, %.1f s\n", train.size(),
                stats.windows, test.size(), seconds);
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  try {
    if (args.empty() || args[0] == "--help" || args[0] == "-h" || args[0] == "help") {
      std::fputs(kUsage, args.empty() ? stderr : stdout);
      return args.empty() ? 2 : 0;
    }
    const std::string command = args[0];
    args.erase(args.begin());
    if (command == "info") return cmd_info(args);
    if (command == "benchmark") return cmd_benchmark(args);
    throw UsageError("unknown command '" + command + "'");
  } catch (const UsageError& e) {
    std::fprintf(stderr, "silk: %s\n\n%s", e.what(), kUsage);
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "silk: %s\n", e.what());
    return 1;
  }
}
