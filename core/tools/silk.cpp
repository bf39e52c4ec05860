// The silk command-line tool: parses arguments and calls the core library.
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "silk/benchmark.hpp"
#include "silk/bvh.hpp"
#include "silk/error.hpp"
#include "silk/inbetween.hpp"
#include "silk/mapping.hpp"
#include "silk/model_file.hpp"
#include "silk/profile.hpp"
#include "silk/transformer.hpp"

namespace fs = std::filesystem;

namespace {

const char* kUsage = R"(silk: SILK motion in-betweening

usage:
  silk info FILE.bvh
      joints, frames, frame time and the skeleton profile of a clip
  silk inbetween IN.bvh --keys 0-9,40,80 [--method silk|interp|zero] [--model FILE]
                 [--ik off|limbs|limbs+feet] [--mirror on|off] -o OUT.bvh [--force] [--max-gap N]
                 [--threads N]
      fills every gap between consecutive keys (frames from 0; ranges inclusive) and writes
      the clip; frames outside the gaps keep their lines of IN.bvh byte for byte. The
      default model is the shipped one (SILK_MODEL overrides it). --ik (silk only, default
      limbs+feet): IK after the network, each arm and leg reaching the network's predicted
      positions (limbs) and feet held still while they touch the ground (limbs+feet).
      --mirror (silk only, default on): each gap also in-betweened mirrored left for
      right, and the two averaged. Never replaces an existing OUT.bvh without --force.
  silk forward --model FILE --tokens FILE.json
      runs the network alone on normalised tokens ({"tokens": [[d_in floats], ...]}) and
      prints {"output": [[d_out floats], ...]}: for parity checks against other engines
  silk benchmark lafan1 --data DIR [--model FILE] [--json]
      the LaFAN1 benchmark (RMIB) on a folder of LaFAN1 files (walk1_subject5.bvh, ...):
      statistics from subjects 1-4, test windows from subject 5; a model of another skeleton
      runs through the retargeting (docs/retargeting.md)
  silk benchmark bandai --data DIR [--split test-takes|test-styles] [--test-files F...]
                        [--model FILE] [--json]
      the same protocol on Bandai Namco (BVH files found below DIR); --test-files scores
      other clips with the statistics of the train split; --model adds the model's rows:
      "silk" (--ik off --mirror off: the network alone), "silk+mirror" (--ik off), then one
      per IK setting, "silk+mirror+limbs" and "silk+mirror+limbs+feet" (the default), each
      in-betweened exactly as silk inbetween does; FS (foot skating) is printed for every
      row and for the ground truth
  silk benchmark clips FILE... [--model FILE] [--json]
      the Bandai Namco protocol on clips of any humanoid rig and frame rate (windows of 65
      frames at 40, context 10, L = 5/15/30/45, in 30 fps frames converted to each clip's),
      scored on the clips' own frames and mapped joints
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

std::string read_text_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw silk::Error(path + ": cannot open the file");
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

int cmd_info(const std::vector<std::string>& all_args) {
  std::vector<std::string> args;
  std::string mapping_path;
  for (std::size_t i = 0; i < all_args.size(); ++i) {
    if (all_args[i] == "--mapping") {
      if (i + 1 >= all_args.size()) throw UsageError("--mapping needs a value");
      mapping_path = all_args[++i];
    } else {
      args.push_back(all_args[i]);
    }
  }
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
                silk::axis_name(p.forward).c_str());
    if (!p.known) std::printf("            %s\n", p.message.c_str());
  } catch (const silk::Error& e) {
    std::printf("profile     none: %s\n", e.what());
  }
  try {
    const silk::BodyMapping m = mapping_path.empty()
                                    ? silk::map_skeleton(clip)
                                    : silk::mapping_from_json(read_text_file(mapping_path), mapping_path, clip);
    std::printf("mapping     up %s, hips forward %s%s\n", silk::axis_name(m.up).c_str(), silk::axis_name(m.forward).c_str(),
                mapping_path.empty() ? "" : (", from " + mapping_path).c_str());
    for (const auto& part : m.parts)
      std::printf("  %-16s %-24s %s\n", part.name.c_str(), sk.joints[part.joint].name.c_str(), part.reason.c_str());
  } catch (const silk::Error& e) {
    std::printf("mapping     none, so SILK is off for this clip (interpolation still works): %s\n", e.what());
  }
  std::printf("\n%4s  %-24s %-24s %s\n", "#", "joint", "parent", "channels");
  for (int j = 0; j < sk.size(); ++j) {
    const silk::Joint& joint = sk.joints[j];
    const std::string names = silk::channel_names(joint);
    const std::string channels = names.empty() ? "" : " " + names;
    std::printf("%4d  %-24s %-24s%s\n", j, joint.name.c_str(),
                joint.parent < 0 ? "-" : sk.joints[joint.parent].name.c_str(), channels.c_str());
  }
  return 0;
}

int count_option(const std::string& option, const std::string& value) {
  std::size_t used = 0;
  int n = 0;
  try {
    n = std::stoi(value, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != value.size() || n < 1) throw UsageError(option + " expects a whole number of 1 or more, found '" + value + "'");
  return n;
}

std::string default_model() {
  if (const char* env = std::getenv("SILK_MODEL")) return env;
  return SILK_DEFAULT_MODEL;
}

bool same_file(const std::string& a, const std::string& b) {
  std::error_code ec;
  if (fs::exists(a, ec) && fs::exists(b, ec)) return fs::equivalent(a, b, ec);
  return fs::weakly_canonical(a, ec) == fs::weakly_canonical(b, ec);
}

int cmd_inbetween(const std::vector<std::string>& args) {
  std::string in, out, keys_text, model_path = default_model(), method_text = "silk", mapping_path;
  std::string ik_text = silk::to_string(silk::kDefaultIkMode), mirror_text = silk::kDefaultMirror ? "on" : "off";
  bool force = false, model_given = false;
  int max_gap = silk::InbetweenOptions{}.max_gap, threads = 1;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= args.size()) throw UsageError(a + " needs a value");
      return args[++i];
    };
    if (a == "--keys") keys_text = value();
    else if (a == "--method") method_text = value();
    else if (a == "--ik") ik_text = value();
    else if (a == "--mirror") mirror_text = value();
    else if (a == "--model") model_path = value(), model_given = true;
    else if (a == "-o" || a == "--output") out = value();
    else if (a == "--force") force = true;
    else if (a == "--max-gap") max_gap = count_option(a, value());
    else if (a == "--mapping") mapping_path = value();
    else if (a == "--threads") threads = count_option(a, value()); else if (!a.empty() && a[0] == '-') throw UsageError("unknown option '" + a + "' for inbetween");
    else if (in.empty()) in = a;
    else throw UsageError("inbetween takes one input clip, found a second: '" + a + "'");
  }
  if (in.empty()) throw UsageError("inbetween needs an input clip");
  if (keys_text.empty()) throw UsageError("inbetween needs --keys (for example --keys 0-9,40,80)");
  if (out.empty()) throw UsageError("inbetween needs -o OUT.bvh");
  if (same_file(in, out)) throw silk::Error(out + ": the output would replace the input; choose another name");
  if (!force && fs::exists(out)) throw silk::Error(out + ": the file exists; pass --force to replace it");

  silk::InbetweenOptions options;
  options.method = silk::parse_inbetween_method(method_text);
  try {
    options.ik = silk::parse_ik_mode(ik_text);
  } catch (const silk::Error& e) {
    throw UsageError(e.what());
  }
  if (mirror_text != "on" && mirror_text != "off") throw UsageError("--mirror is on or off, not '" + mirror_text + "'");
  options.mirror = mirror_text == "on";
  options.max_gap = max_gap;
  options.threads = threads;
  const std::string source = silk::read_bvh_text(in);
  const silk::Clip clip = silk::parse_bvh(source, in);
  const std::vector<int> keys = silk::parse_keys(keys_text, clip.frames());
  if (silk::find_gaps(keys).empty())
    throw silk::Error("keys '" + keys_text + "' leave no gap to fill: every key is next to the one before it");
  if (options.method == silk::InbetweenMethod::Silk) {
    if (!model_given && !fs::exists(model_path))
      throw silk::Error("the shipped model is not at " + model_path + "; pass --model FILE or --method interp");
    options.model = std::make_shared<const silk::SilkModel>(silk::read_model_file(model_path));
  }
  silk::BodyMapping mapping;
  if (!mapping_path.empty()) {
    mapping = silk::mapping_from_json(read_text_file(mapping_path), mapping_path, clip);
    options.mapping = &mapping;
  }

  const auto started = std::chrono::steady_clock::now();
  const silk::InbetweenResult result = silk::inbetween(clip, keys, options);
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - started).count();
  silk::write_file_atomically(out, silk::write_bvh_over(source, result.clip, result.filled), force);

  std::printf("%s: %d frames, %d joints\n", in.c_str(), clip.frames(), clip.skeleton.size());
  std::printf("method %s%s%s\n", method_text.c_str(),
              options.model ? (" (" + model_path + ", preset " + options.model->preset + ")").c_str() : "",
              options.model ? (", IK " + ik_text + (options.mirror ? ", mirror averaged" : "")).c_str() : "");
  if (!result.retargeting.empty())
    std::printf("%s%s\n", result.retargeting.c_str(), mapping_path.empty() ? " (mapping: silk info)" : (", mapping " + mapping_path).c_str());
  int filled = 0;
  for (const silk::Gap& g : result.gaps) {
    std::printf("  gap %d-%d: %d frames between keys %d and %d\n", g.start_key + 1, g.target - 1, g.length(),
                g.start_key, g.target);
    filled += g.length();
  }
  std::printf("in-betweened %d frame%s in %zu gap%s in %.1f ms; wrote %s\n", filled, filled == 1 ? "" : "s", result.gaps.size(),
              result.gaps.size() == 1 ? "" : "s", ms, out.c_str());
  return 0;
}

int cmd_forward(const std::vector<std::string>& args) {
  std::string model_path, tokens_path;
  for (std::size_t i = 0; i < args.size(); ++i) {
    if (i + 1 >= args.size()) throw UsageError(args[i] + " needs a value");
    if (args[i] == "--model") model_path = args[++i];
    else if (args[i] == "--tokens") tokens_path = args[++i];
    else throw UsageError("unknown option '" + args[i] + "' for forward");
  }
  if (model_path.empty() || tokens_path.empty()) throw UsageError("forward needs --model FILE and --tokens FILE.json");
  const silk::SilkModel model = silk::read_model_file(model_path);
  nlohmann::json input;
  try {
    std::ifstream in(tokens_path);
    if (!in) throw silk::Error(tokens_path + ": cannot open the file");
    in >> input;
  } catch (const nlohmann::json::exception& e) {
    throw silk::Error(tokens_path + ": not valid JSON (" + e.what() + ")");
  }
  const int d_in = model.network.d_in, d_out = model.network.d_out;
  if (!input.is_object() || !input.contains("tokens") || !input["tokens"].is_array() || input["tokens"].empty())
    throw silk::Error(tokens_path + ": expected {\"tokens\": [[" + std::to_string(d_in) + " numbers], ...]}");
  std::vector<float> tokens;
  for (const auto& row : input["tokens"]) {
    if (!row.is_array() || static_cast<int>(row.size()) != d_in)
      throw silk::Error(tokens_path + ": every token must hold " + std::to_string(d_in) + " numbers");
    for (const auto& v : row) {
      if (!v.is_number()) throw silk::Error(tokens_path + ": a token holds something that is not a number");
      tokens.push_back(v.get<float>());
    }
  }
  const int T = static_cast<int>(input["tokens"].size());
  silk::Transformer network(model.network, model.tensors, T);
  std::vector<float> out(static_cast<std::size_t>(T * d_out));
  network.forward(tokens.data(), T, out.data());
  nlohmann::json rows = nlohmann::json::array();
  for (int t = 0; t < T; ++t)
    rows.push_back(std::vector<float>(out.begin() + t * d_out, out.begin() + (t + 1) * d_out));
  std::cout << nlohmann::json{{"output", rows}}.dump() << "\n";
  return 0;
}

struct BenchmarkArgs {
  std::string protocol, data, split = "test-takes", model;
  std::vector<std::string> test_files;
  bool json = false;
};

BenchmarkArgs parse_benchmark_args(const std::vector<std::string>& args) {
  if (args.empty()) throw UsageError("benchmark needs a protocol: lafan1, bandai or clips");
  BenchmarkArgs b;
  b.protocol = args[0];
  if (b.protocol != "lafan1" && b.protocol != "bandai" && b.protocol != "clips")
    throw UsageError("unknown benchmark '" + b.protocol + "': expected lafan1, bandai or clips");
  for (std::size_t i = 1; i < args.size(); ++i) {
    const std::string& a = args[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= args.size()) throw UsageError(a + " needs a value");
      return args[++i];
    };
    if (a == "--data") b.data = value();
    else if (a == "--json") b.json = true;
    else if (a == "--model") b.model = value();
    else if (a == "--split" && b.protocol == "bandai") b.split = value();
    else if (a == "--test-files" && b.protocol == "bandai") {
      while (i + 1 < args.size() && args[i + 1].rfind("--", 0) != 0) b.test_files.push_back(args[++i]);
      if (b.test_files.empty()) throw UsageError("--test-files needs at least one file");
    } else if (b.protocol == "clips" && (a.empty() || a[0] != '-')) {
      b.test_files.push_back(a);
    } else throw UsageError("unknown option '" + a + "' for benchmark " + b.protocol);
  }
  if (b.protocol == "clips") {
    if (b.test_files.empty()) throw UsageError("benchmark clips needs at least one BVH file");
    return b;
  }
  if (b.data.empty()) throw UsageError("benchmark " + b.protocol + " needs --data DIR");
  return b;
}

int print_benchmark(const silk::BenchmarkResult& result, bool json) {
  if (json) std::cout << silk::to_json(result) << "\n";
  else std::cout << silk::format_table(result);
  return 0;
}

int cmd_benchmark(const std::vector<std::string>& args) {
  const BenchmarkArgs b = parse_benchmark_args(args);
  const auto started = std::chrono::steady_clock::now();
  if (b.protocol == "clips") {
    std::shared_ptr<const silk::SilkModel> model;
    if (!b.model.empty()) model = std::make_shared<const silk::SilkModel>(silk::read_model_file(b.model));
    const silk::BenchmarkResult result = silk::benchmark_clips(b.test_files, model, 1, stderr_progress());
    print_benchmark(result, b.json);
    if (!b.json)
      std::printf("\n%zu clips, %.1f s\n", b.test_files.size(),
                  std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count());
    return 0;
  }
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
  std::vector<std::pair<std::string, silk::Method>> methods = silk::baseline_methods(data.profile);
  std::string retargeting;
  if (!b.model.empty()) {
    const auto model = std::make_shared<const silk::SilkModel>(silk::read_model_file(b.model));
    // Another skeleton than the model's goes through the retargeting, measured on the first
    // training clip (never on a test clip).
    std::shared_ptr<const silk::Retarget> retarget;
    if (!silk::fits_directly(*model, data.clips.front())) {
      retarget = silk::retarget_for(*model, silk::read_bvh_file(train.front()));
      char line[160];
      std::snprintf(line, sizeof line, "SILK through the retargeting onto the model's skeleton (scale %.3g), measured on %s\n",
                    retarget->scale(), train.front().c_str());
      retargeting = line;
    }
    for (auto& method : silk::silk_methods(model, data.skeleton, protocol.lengths.back(), 1, retarget,
                                           data.clips.front().frame_time))
      methods.push_back(std::move(method));
  }
  const silk::BenchmarkResult result = silk::evaluate(data, windows, stats, protocol, methods, progress);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();

  print_benchmark(result, b.json);
  if (!b.json) {
    std::printf("%s", retargeting.c_str());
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
    if (command == "inbetween") return cmd_inbetween(args);
    if (command == "forward") return cmd_forward(args);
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
