// The model file reader and the transformer: the trainer's fixture loads and gives PyTorch's
// numbers; every kind of broken file is refused with one clear sentence.
#include <catch2/catch.hpp>

#include <cmath>
#include <functional>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>

#include "silk/bvh.hpp"
#include "silk/error.hpp"
#include "silk/model_file.hpp"
#include "silk/safetensors.hpp"
#include "test_support.hpp"

using nlohmann::json;

namespace {

std::string fixture(const std::string& name) { return silk::test::source_path("models/fixtures/" + name); }

// A safetensors file from tensors and a config, the way models/train writes one.
// An empty config leaves the metadata without one.
std::string serialise(const silk::TensorMap& tensors, const std::string& config) {
  json header = json::object();
  header["__metadata__"] = json::object();
  if (!config.empty()) header["__metadata__"]["config"] = config;
  std::string data;
  for (const auto& [name, t] : tensors) {
    header[name] = {{"dtype", "F32"}, {"shape", t.shape}, {"data_offsets", {data.size(), data.size() + 4 * t.values.size()}}};
    data.append(reinterpret_cast<const char*>(t.values.data()), 4 * t.values.size());
  }
  const std::string text = header.dump();
  std::string out(8, '\0');
  for (int i = 0; i < 8; ++i) out[static_cast<std::size_t>(i)] = static_cast<char>((text.size() >> (8 * i)) & 0xff);
  return out + text + data;
}

struct Fixture {
  silk::Safetensors file = silk::read_safetensors(fixture("tiny.safetensors"));
  json config = json::parse(file.metadata.at("config"));
};

}  // namespace

TEST_CASE("the tiny fixture loads and the C++ transformer gives PyTorch's outputs") {
  const silk::SilkModel model = silk::read_model_file(fixture("tiny.safetensors"));
  CHECK(model.preset == "tiny");
  CHECK(model.joints.size() == 22);
  CHECK(model.network.d_in == 18 * 22 + 8);
  CHECK(model.network.d_out == 9 * 22 + 4);
  CHECK(model.profile().name == "bandai-namco");

  json io;
  std::ifstream(fixture("tiny_io.json")) >> io;
  const double tolerance = io["tolerance"].get<double>();
  REQUIRE(tolerance <= 1e-4);
  silk::Transformer net(model.network, model.tensors, 64);
  REQUIRE(io["cases"].size() >= 4);
  for (const json& c : io["cases"]) {
    const int T = c["tokens"].get<int>();
    std::vector<float> input, expected, output(static_cast<std::size_t>(T * model.network.d_out));
    for (const json& row : c["input"])
      for (const json& v : row) input.push_back(v.get<float>());
    for (const json& row : c["output"])
      for (const json& v : row) expected.push_back(v.get<float>());
    REQUIRE(input.size() == static_cast<std::size_t>(T * model.network.d_in));
    REQUIRE(expected.size() == output.size());
    net.forward(input.data(), T, output.data());
    double worst = 0;
    for (std::size_t i = 0; i < output.size(); ++i) worst = std::max(worst, double(std::abs(output[i] - expected[i])));
    INFO("T = " << T << ", max |C++ - PyTorch| = " << worst);
    CHECK(worst <= tolerance);
  }
  // A second call on the same buffers gives the same numbers (no state leaks between calls).
  const json& c = io["cases"][0];
  std::vector<float> input;
  for (const json& row : c["input"])
    for (const json& v : row) input.push_back(v.get<float>());
  const int T = c["tokens"].get<int>();
  std::vector<float> a(static_cast<std::size_t>(T * model.network.d_out)), b(a.size());
  net.forward(input.data(), T, a.data());
  std::vector<float> longer(static_cast<std::size_t>(60 * model.network.d_in), 0.5f), sink(static_cast<std::size_t>(60 * model.network.d_out));
  net.forward(longer.data(), 60, sink.data());
  net.forward(input.data(), T, b.data());
  CHECK(a == b);
  CHECK_THROWS_AS(net.forward(input.data(), 65, a.data()), silk::Error);
  CHECK_THROWS_AS(net.forward(input.data(), 0, a.data()), silk::Error);
}

TEST_CASE("every kind of broken model file is refused with a sentence naming the problem") {
  const Fixture f;
  const std::string name = "broken.safetensors";
  auto with_config = [&](const std::function<void(json&)>& edit) {
    json c = f.config;
    edit(c);
    return serialise(f.file.tensors, c.dump());
  };
  auto with_tensors = [&](const std::function<void(silk::TensorMap&)>& edit) {
    silk::TensorMap t = f.file.tensors;
    edit(t);
    return serialise(t, f.config.dump());
  };
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const struct {
    const char* what;
    std::string bytes;
    const char* message;
  } cases[] = {
      {"valid", serialise(f.file.tensors, f.config.dump()), nullptr},
      {"no config", serialise(f.file.tensors, ""), "not a SILK model file"},
      {"empty config", serialise(f.file.tensors, "{}"), "no 'format'"},
      {"config not JSON", serialise(f.file.tensors, "{oops"), "not valid JSON"},
      {"wrong format", with_config([](json& c) { c["format"] = "other"; }), "format is not"},
      {"future version", with_config([](json& c) { c["format_version"] = 99; }), "format version 99"},
      {"unknown layout", with_config([](json& c) { c["features"]["layout_version"] = 7; }), "feature layout"},
      {"unknown velocity mode", with_config([](json& c) { c["features"]["velocity_mode"] = "sideways"; }), "velocity mode"},
      {"unknown output mode", with_config([](json& c) { c["features"]["output_mode"] = "delta"; }), "output mode 'delta'"},
      {"output mode not text", with_config([](json& c) { c["features"]["output_mode"] = 1; }), "features.output_mode"},
      {"heads do not divide", with_config([](json& c) { c["network"]["n_head"] = 3; }), "inconsistent"},
      {"d_in does not fit", with_config([](json& c) { c["network"]["d_in"] = 400; }), "do not fit a skeleton"},
      {"missing field", with_config([](json& c) { c["network"].erase("d_ff"); }), "'network.d_ff'"},
      {"bad parents", with_config([](json& c) { c["skeleton"]["parents"][3] = 5; }), "skeleton.parents element 3"},
      {"hip out of range", with_config([](json& c) { c["skeleton"]["hip"] = 40; }), "skeleton.hip"},
      {"short statistics", with_config([](json& c) { c["normalisation"]["input_std"].erase(0); }), "normalisation.input_std"},
      {"zero std", with_config([](json& c) { c["normalisation"]["output_std"][5] = 0.0; }), "not positive"},
      {"reference poses", with_config([](json& c) { c["retarget"]["reference_poses"] = {c["normalisation"]["output_mean"]}; }), nullptr},
      {"short reference pose", with_config([](json& c) {
         json row = c["normalisation"]["output_mean"];
         row.erase(0);
         c["retarget"]["reference_poses"] = {c["normalisation"]["output_mean"], row};
       }), "'retarget.reference_poses[1]' in the model config must be a list of 202 numbers"},
      {"reference poses not a list", with_config([](json& c) { c["retarget"]["reference_poses"] = 3; }), "retarget.reference_poses must be a list"},
      {"NaN in a reference pose", with_config([](json& c) {
         c["retarget"]["reference_poses"] = {c["normalisation"]["output_mean"]};
         c["retarget"]["reference_poses"][0][7] = "x";
       }), "element 7 in the model config is not a finite number"},
      {"missing tensor", with_tensors([](silk::TensorMap& t) { t.erase("blocks.0.ff1.bias"); }), "blocks.0.ff1.bias"},
      {"wrong shape", with_tensors([](silk::TensorMap& t) { t["head.bias"].shape = {101, 2}; }), "head.bias"},
      {"NaN weight", with_tensors([&](silk::TensorMap& t) { t["inp.weight"].values[17] = nan; }), "not finite at element 17"},
      {"truncated data", [&] { std::string b = serialise(f.file.tensors, f.config.dump()); return b.substr(0, b.size() - 100); }(), "outside the data"},
      {"truncated header", serialise(f.file.tensors, f.config.dump()).substr(0, 4000), "runs past the end"},
  };
  for (const auto& c : cases) {
    INFO(c.what);
    if (!c.message) {
      CHECK_NOTHROW(silk::parse_model_file(c.bytes, name));
      continue;
    }
    CHECK_THROWS_WITH(silk::parse_model_file(c.bytes, name), Catch::StartsWith(name + ": ") && Catch::Contains(c.message));
  }
}

TEST_CASE("the output mode is read from the features; a file without one outputs absolute rows") {
  const Fixture f;
  CHECK(silk::parse_model_file(serialise(f.file.tensors, f.config.dump()), "a").output_mode ==
        (f.config["features"].contains("output_mode") ? silk::parse_output_mode(f.config["features"]["output_mode"])
                                                      : silk::OutputMode::Absolute));
  json residual = f.config, absent = f.config;
  residual["features"]["output_mode"] = "interpolation-residual";
  absent["features"].erase("output_mode");
  CHECK(silk::parse_model_file(serialise(f.file.tensors, residual.dump()), "r").output_mode ==
        silk::OutputMode::InterpolationResidual);
  CHECK(silk::parse_model_file(serialise(f.file.tensors, absent.dump()), "o").output_mode == silk::OutputMode::Absolute);
}

TEST_CASE("a model refuses a clip whose skeleton it was not trained on") {
  const silk::SilkModel model = silk::read_model_file(fixture("tiny.safetensors"));
  const silk::Clip bandai = silk::read_bvh_file(silk::test::source_path("samples/bandai/dataset-2_walk_normal_001.bvh"));
  CHECK_NOTHROW(silk::check_skeleton_fits(model, bandai.skeleton, "walk.bvh"));
  const silk::Clip lafan = silk::read_bvh_file(silk::test::shared_data("lafan1-excerpts/run1_subject5__frames0-1799.bvh"));
  CHECK_THROWS_WITH(silk::check_skeleton_fits(model, lafan.skeleton, "run1.bvh"),
                    Catch::Contains("run1.bvh") && Catch::Contains("--method interp"));
}

TEST_CASE("floor_height: where the training motion's lowest joint stands, from the reference poses or the mean pose") {
  silk::SilkModel model = silk::read_model_file(silk::test::source_path("models/silk-small-bandai.safetensors"));
  REQUIRE(!model.reference_poses.empty());
  // Bandai Namco's standing toes are 4.2 cm above the floor; joint_Root, above the hips, at 0.
  const double floor = model.floor_height();
  CHECK(floor > 3.0);
  CHECK(floor < 6.0);
  model.reference_poses.clear();  // an older file: its mean pose stands in
  CHECK(std::isfinite(model.floor_height()));
  CHECK(model.floor_height() >= floor);  // a mean of poses lifts the lowest toe
  model.stats = {};
  CHECK(model.floor_height() == std::numeric_limits<double>::infinity());
}
