#include "silk/model_file.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <nlohmann/json.hpp>

#include "silk/error.hpp"
#include "silk/safetensors.hpp"

namespace silk {
namespace {

constexpr const char* kFormat = "silk-model";
constexpr int kFormatVersion = 1;
constexpr const char* kLayout = "silk-root-space";
constexpr int kLayoutVersion = 1;

// Reads config fields with errors that name the field.
struct ConfigReader {
  const std::string& source;

  [[noreturn]] void fail(const std::string& what) const { throw Error(source + ": " + what); }

  const nlohmann::json& field(const nlohmann::json& parent, const std::string& path, const char* key) const {
    if (!parent.is_object() || !parent.contains(key)) fail("the model config has no '" + path + key + "'");
    return parent[key];
  }
  int integer(const nlohmann::json& parent, const std::string& path, const char* key) const {
    const nlohmann::json& v = field(parent, path, key);
    if (!v.is_number_integer()) fail("'" + path + key + "' in the model config is not an integer");
    return v.get<int>();
  }
  double number(const nlohmann::json& parent, const std::string& path, const char* key) const {
    const nlohmann::json& v = field(parent, path, key);
    if (!v.is_number() || !std::isfinite(v.get<double>())) fail("'" + path + key + "' in the model config is not a finite number");
    return v.get<double>();
  }
  std::string text(const nlohmann::json& parent, const std::string& path, const char* key) const {
    const nlohmann::json& v = field(parent, path, key);
    if (!v.is_string()) fail("'" + path + key + "' in the model config is not a string");
    return v.get<std::string>();
  }
  std::vector<double> numbers(const nlohmann::json& parent, const std::string& path, const char* key,
                              std::size_t size) const {
    return numbers_of(field(parent, path, key), path + key, size);
  }
  std::vector<double> numbers_of(const nlohmann::json& v, const std::string& name, std::size_t size) const {
    if (!v.is_array() || v.size() != size)
      fail("'" + name + "' in the model config must be a list of " + std::to_string(size) + " numbers");
    std::vector<double> out;
    for (std::size_t i = 0; i < v.size(); ++i) {
      if (!v[i].is_number() || !std::isfinite(v[i].get<double>()))
        fail("'" + name + "' element " + std::to_string(i) + " in the model config is not a finite number");
      out.push_back(v[i].get<double>());
    }
    return out;
  }
};

}  // namespace

SkeletonProfile SilkModel::profile() const {
  SkeletonProfile p;
  p.name = profile_name;
  p.known = true;
  p.hip = hip;
  p.forward = forward;
  return p;
}

double SilkModel::floor_height() const {
  const std::vector<std::vector<double>> mean_only = {stats.output_mean};
  const std::vector<std::vector<double>>& rows = reference_poses.empty() ? mean_only : reference_poses;
  std::vector<int> body;  // the hip and the joints below it (parents come first)
  std::vector<bool> below(parents.size(), false);
  for (std::size_t j = 0; j < parents.size(); ++j) {
    const int p = parents[j];
    below[j] = static_cast<int>(j) == hip || (p >= 0 && p < static_cast<int>(j) && below[static_cast<std::size_t>(p)]);
    if (below[j]) body.push_back(static_cast<int>(j));
  }
  std::vector<double> lowest;
  for (const std::vector<double>& row : rows) {
    if (row.size() != static_cast<std::size_t>(FeatureLayout{static_cast<int>(parents.size())}.static_size())) continue;
    double low = std::numeric_limits<double>::infinity();
    for (int j : body) low = std::min(low, row[static_cast<std::size_t>(4 + 3 * j + 1)]);  // root-space y
    if (std::isfinite(low)) lowest.push_back(low);
  }
  if (lowest.empty()) return std::numeric_limits<double>::infinity();  // made by hand: nothing is lowered
  std::nth_element(lowest.begin(), lowest.begin() + static_cast<std::ptrdiff_t>(lowest.size() / 2), lowest.end());
  return lowest[lowest.size() / 2];
}

SilkModel parse_model_file(std::string_view bytes, const std::string& source_name) {
  Safetensors st = parse_safetensors(bytes, source_name);
  const ConfigReader r{source_name};
  const auto meta = st.metadata.find("config");
  if (meta == st.metadata.end()) r.fail("no 'config' in the file's metadata: not a SILK model file");
  nlohmann::json c;
  try {
    c = nlohmann::json::parse(meta->second);
  } catch (const nlohmann::json::exception&) {
    r.fail("the model config is not valid JSON");
  }
  if (!c.is_object()) r.fail("the model config is not a JSON object");
  if (r.text(c, "", "format") != kFormat) r.fail("the file's format is not '" + std::string(kFormat) + "'");
  if (r.integer(c, "", "format_version") != kFormatVersion)
    r.fail("format version " + std::to_string(r.integer(c, "", "format_version")) + " is not the version this build reads (" +
           std::to_string(kFormatVersion) + ")");

  SilkModel m;
  m.source = source_name;
  m.preset = r.text(c, "", "preset");

  const nlohmann::json& n = r.field(c, "", "network");
  m.network.layers = r.integer(n, "network.", "n_layer");
  m.network.heads = r.integer(n, "network.", "n_head");
  m.network.d_model = r.integer(n, "network.", "d_model");
  m.network.d_ff = r.integer(n, "network.", "d_ff");
  m.network.d_in = r.integer(n, "network.", "d_in");
  m.network.d_out = r.integer(n, "network.", "d_out");
  m.network.ln_eps = static_cast<float>(r.number(n, "network.", "layer_norm_eps"));
  if (m.network.layers < 1 || m.network.heads < 1 || m.network.d_model < 1 || m.network.d_ff < 1 ||
      m.network.d_model % m.network.heads != 0 || !(m.network.ln_eps > 0))
    r.fail("the network sizes are inconsistent (layers, heads, d_model a multiple of heads, d_ff, eps > 0)");
  if (n.contains("d_head") && r.integer(n, "network.", "d_head") != m.network.d_head())
    r.fail("network.d_head is not d_model / n_head");

  const nlohmann::json& f = r.field(c, "", "features");
  if (r.text(f, "features.", "layout") != kLayout || r.integer(f, "features.", "layout_version") != kLayoutVersion)
    r.fail("feature layout '" + r.text(f, "features.", "layout") + "' version " +
           std::to_string(r.integer(f, "features.", "layout_version")) + " is not one this build knows ('" + kLayout +
           "' version " + std::to_string(kLayoutVersion) + ")");
  const std::string velocity_mode = r.text(f, "features.", "velocity_mode");
  // Files written before the residual mode existed have no output mode: their rows are absolute.
  const std::string output_mode = f.contains("output_mode") ? r.text(f, "features.", "output_mode") : "absolute";
  try {
    m.velocity_mode = parse_velocity_mode(velocity_mode);
    m.output_mode = parse_output_mode(output_mode);
  } catch (const Error& e) {
    r.fail(e.what());
  }
  m.context = r.integer(f, "features.", "context");
  if (m.context < 2) r.fail("features.context must be at least 2 frames");

  const nlohmann::json& s = r.field(c, "", "skeleton");
  m.profile_name = r.text(s, "skeleton.", "profile");
  const nlohmann::json& names = r.field(s, "skeleton.", "joints");
  const nlohmann::json& parents = r.field(s, "skeleton.", "parents");
  if (!names.is_array() || names.empty() || !parents.is_array() || parents.size() != names.size())
    r.fail("skeleton.joints and skeleton.parents must be lists of the same, non-zero length");
  const int J = static_cast<int>(names.size());
  for (int j = 0; j < J; ++j) {
    if (!names[j].is_string()) r.fail("skeleton.joints element " + std::to_string(j) + " is not a name");
    if (!parents[j].is_number_integer()) r.fail("skeleton.parents element " + std::to_string(j) + " is not an integer");
    const int p = parents[j].get<int>();
    if ((j == 0) != (p == -1) || p >= j)
      r.fail("skeleton.parents element " + std::to_string(j) + " is " + std::to_string(p) +
             ": the root comes first and every parent before its children");
    m.joints.push_back(names[j].get<std::string>());
    m.parents.push_back(p);
  }
  const nlohmann::json& off = r.field(s, "skeleton.", "offsets");
  if (!off.is_array() || off.size() != names.size()) r.fail("skeleton.offsets must hold one (x, y, z) per joint");
  for (int j = 0; j < J; ++j) {
    const std::vector<double> o = r.numbers_of(off[j], "skeleton.offsets[" + std::to_string(j) + "]", 3);
    m.offsets.emplace_back(o[0], o[1], o[2]);
  }
  m.hip = r.integer(s, "skeleton.", "hip");
  if (m.hip < 0 || m.hip >= J) r.fail("skeleton.hip is not one of the " + std::to_string(J) + " joints");
  const std::vector<double> fw = r.numbers(s, "skeleton.", "forward", 3);
  m.forward = dvec3(fw[0], fw[1], fw[2]);
  if (glm::length(m.forward) < 1e-6) r.fail("skeleton.forward is not a direction");

  const FeatureLayout layout{J};
  if (m.network.d_in != layout.input_size() || m.network.d_out != layout.output_size())
    r.fail("network.d_in and d_out (" + std::to_string(m.network.d_in) + ", " + std::to_string(m.network.d_out) +
           ") do not fit a skeleton of " + std::to_string(J) + " joints (" + std::to_string(layout.input_size()) +
           ", " + std::to_string(layout.output_size()) + ")");

  const nlohmann::json& z = r.field(c, "", "normalisation");
  const auto in = static_cast<std::size_t>(layout.input_size()), out = static_cast<std::size_t>(layout.output_size());
  m.stats.input_mean = r.numbers(z, "normalisation.", "input_mean", in);
  m.stats.input_std = r.numbers(z, "normalisation.", "input_std", in);
  m.stats.output_mean = r.numbers(z, "normalisation.", "output_mean", out);
  m.stats.output_std = r.numbers(z, "normalisation.", "output_std", out);
  for (const auto* stds : {&m.stats.input_std, &m.stats.output_std})
    for (double v : *stds)
      if (!(v > 0)) r.fail("the normalisation holds a standard deviation that is not positive");
  if (c.contains("retarget")) {
    const nlohmann::json& poses = r.field(r.field(c, "", "retarget"), "retarget.", "reference_poses");
    if (!poses.is_array()) r.fail("retarget.reference_poses must be a list of poses");
    for (std::size_t k = 0; k < poses.size(); ++k)
      m.reference_poses.push_back(r.numbers_of(poses[k], "retarget.reference_poses[" + std::to_string(k) + "]", out));
  }
  if (c.contains("training")) m.training = c["training"].dump();

  // The tensors are checked against the sizes by building the network once.
  try {
    Transformer check(m.network, st.tensors, 1);
  } catch (const Error& e) {
    r.fail(e.what());
  }
  m.tensors = std::move(st.tensors);
  return m;
}

SilkModel read_model_file(const std::string& path) {
  return parse_model_file(read_model_bytes(path), path);
}

void check_skeleton_fits(const SilkModel& model, const Skeleton& skeleton, const std::string& clip_name) {
  const std::vector<std::string> names = skeleton.names();
  const std::vector<int> parents = skeleton.parents();
  std::string difference;
  if (names.size() != model.joints.size()) {
    difference = std::to_string(names.size()) + " joints, the model's " + std::to_string(model.joints.size());
  } else {
    for (std::size_t j = 0; j < names.size() && difference.empty(); ++j)
      if (names[j] != model.joints[j] || parents[j] != model.parents[j])
        difference = "joint " + std::to_string(j) + " is '" + names[j] + "', the model's is '" + model.joints[j] +
                     "'" + (names[j] == model.joints[j] ? " with another parent" : "");
  }
  if (!difference.empty())
    throw Error(clip_name + ": its skeleton is not the one " + model.source + " was trained on (" + model.profile_name +
                ": " + difference + "); use --method interp or a model trained on this skeleton");
}

}  // namespace silk
