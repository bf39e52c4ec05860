// Latency of one in-between with the C++ engine: features + network + reconstruction + the
// default IK (limbs+feet), the same with the IK off, the default IK with mirror averaging (two
// network passes), and the network alone, single thread, at
// L = 5, 15, 30, 45, and each in-between's time relative to the network's, paired by block
// (block_timings). Prints one JSON object; the driver bench/engine-speed runs it beside ONNX
// Runtime and PyTorch and prints the ratios.
//
//   engine_speed --model M.safetensors --clip C.bvh [--runs 200]
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "silk/bvh.hpp"
#include "silk/inbetween.hpp"
#include "silk/model_file.hpp"
#include "silk/model_io.hpp"

namespace {

double median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

// Each task's median time over `runs` runs, and its time relative to the last task's: the
// median over blocks of the ratio of the two tasks' medians in that block. The runs are taken
// in blocks: each task runs a block of its runs in turn (a few untimed first, so that its
// caches and branch predictors are warm, as in repeated use), and the blocks cycle until every
// task has its runs. This machine's speed drifts by a few per cent over seconds; a ratio of
// blocks run side by side pairs runs taken at the same speed, where one of medians taken one
// task after the other would carry the drift.
struct Timings {
  std::vector<double> median_ms, relative;
};
Timings block_timings(int runs, const std::vector<std::function<void()>>& tasks) {
  const int blocks = std::max(1, std::min(runs / 10, 20)), warm = 3;
  std::vector<std::vector<double>> ms(tasks.size()), block_ms(tasks.size());
  for (int b = 0; b < blocks; ++b)
    for (std::size_t t = 0; t < tasks.size(); ++t) {
      for (int i = 0; i < warm; ++i) tasks[t]();
      std::vector<double> block;
      for (int i = b * runs / blocks; i < (b + 1) * runs / blocks; ++i) {
        const auto start = std::chrono::steady_clock::now();
        tasks[t]();
        block.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count());
      }
      ms[t].insert(ms[t].end(), block.begin(), block.end());
      block_ms[t].push_back(median(block));
    }
  Timings out;
  for (std::size_t t = 0; t < tasks.size(); ++t) {
    out.median_ms.push_back(median(ms[t]));
    std::vector<double> ratios;
    for (int b = 0; b < blocks; ++b) ratios.push_back(block_ms[t][b] / block_ms.back()[b]);
    out.relative.push_back(median(ratios));
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  std::string model_path, clip_path;
  int runs = 200;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--model") model_path = argv[i + 1];
    else if (a == "--clip") clip_path = argv[i + 1];
    else if (a == "--runs") runs = std::atoi(argv[i + 1]);
  }
  if (model_path.empty() || clip_path.empty() || runs < 1) {
    std::fprintf(stderr, "usage: engine_speed --model M.safetensors --clip C.bvh [--runs N]\n");
    return 2;
  }
  try {
    const auto shared = std::make_shared<const silk::SilkModel>(silk::read_model_file(model_path));
    const silk::SilkModel& model = *shared;
    const silk::Clip clip = silk::read_bvh_file(clip_path);
    silk::InbetweenOptions options;
    options.model = shared;
    options.mirror = false;
    silk::Inbetweener inbetweener(options);
    options.mirror = true;
    silk::Inbetweener mirrored(options);
    options.mirror = false;
    options.ik = silk::IkMode::Off;
    silk::Inbetweener without_ik(options);
    // The network alone as the in-betweener holds it: sized for its longest gap (a network's
    // speed at a window depends a little on the capacity it was built with).
    silk::Transformer network(model.network, model.tensors, silk::WindowShape{model.context, options.max_gap}.tokens());
    nlohmann::json out = {{"engine", std::string("silk C++ (") + silk::Transformer::kernels() + " kernels)"}, {"threads", 1}, {"full_ms", {}}, {"full_ik_off_ms", {}}, {"full_mirror_ms", {}}, {"network_ms", {}},
                          {"full_per_network", {}}, {"full_ik_off_per_network", {}}, {"full_mirror_per_network", {}}};
    for (int L : {5, 15, 30, 45}) {
      // One gap at the start of the clip, on a clip cut to the window: exactly one in-between.
      silk::Clip window = clip;
      window.local = clip.local.slice(0, 10 + L + 2);
      std::vector<int> keys;
      for (int k = 0; k < 10; ++k) keys.push_back(k);
      keys.push_back(10 + L);
      const silk::WindowShape shape{10, L};
      const std::vector<float> tokens =
          silk::model_input(window.local, clip.skeleton, model.profile(), shape, model.velocity_mode, model.stats);
      std::vector<float> prediction(static_cast<std::size_t>(shape.tokens() * model.network.d_out));
      const Timings t = block_timings(
          runs, {[&] { inbetweener.run(window, keys); }, [&] { without_ik.run(window, keys); },
                 [&] { mirrored.run(window, keys); },
                 [&] { network.forward(tokens.data(), shape.tokens(), prediction.data()); }});
      const std::string l = std::to_string(L);
      out["full_ms"][l] = t.median_ms[0], out["full_ik_off_ms"][l] = t.median_ms[1];
      out["full_mirror_ms"][l] = t.median_ms[2], out["network_ms"][l] = t.median_ms[3];
      out["full_per_network"][l] = t.relative[0], out["full_ik_off_per_network"][l] = t.relative[1];
      out["full_mirror_per_network"][l] = t.relative[2];
    }
    rusage usage{};
    getrusage(RUSAGE_SELF, &usage);
    out["peak_rss_mib"] = static_cast<double>(usage.ru_maxrss) / 1024.0;
    std::printf("%s\n", out.dump().c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "engine_speed: %s\n", e.what());
    return 1;
  }
  return 0;
}
