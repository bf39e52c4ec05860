// BVH parsing speed: parses each file given on the command line several times (from memory,
// so the disk is not measured) and prints the median throughput.
//
//   bvh_parse_speed [--runs N] file.bvh...
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "silk/bvh.hpp"
#include "silk/error.hpp"

int main(int argc, char** argv) {
  int runs = 7;
  std::vector<std::string> paths;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--runs") == 0 && i + 1 < argc)
      runs = std::max(1, std::atoi(argv[++i]));
    else
      paths.push_back(argv[i]);
  }
  if (paths.empty()) {
    std::fprintf(stderr, "usage: %s [--runs N] file.bvh...\n", argv[0]);
    return 2;
  }
  int status = 0;
  for (const std::string& path : paths) {
    std::ifstream in(path, std::ios::binary);
    std::ostringstream text;
    text << in.rdbuf();
    if (!in) {
      std::fprintf(stderr, "%s: cannot read the file\n", path.c_str());
      status = 1;
      continue;
    }
    const std::string bytes = text.str();
    try {
      std::vector<double> seconds;
      int frames = 0, joints = 0;
      for (int r = 0; r < runs; ++r) {
        const auto start = std::chrono::steady_clock::now();
        const silk::Clip clip = silk::parse_bvh(bytes, path);
        seconds.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
        frames = clip.frames();
        joints = clip.skeleton.size();
      }
      std::sort(seconds.begin(), seconds.end());
      const double median = seconds[seconds.size() / 2];
      std::printf("%s: %.1f MB/s (median of %d runs: %.2f ms for %.2f MB, %d frames, %d joints)\n",
                  path.c_str(), static_cast<double>(bytes.size()) / 1e6 / median, runs,
                  median * 1e3, static_cast<double>(bytes.size()) / 1e6, frames, joints);
    } catch (const silk::Error& e) {
      std::fprintf(stderr, "%s\n", e.what());
      status = 1;
    }
  }
  return status;
}
