#include "silk/safetensors.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>

#include <nlohmann/json.hpp>

#include "silk/error.hpp"

namespace silk {

Safetensors parse_safetensors(std::string_view bytes, const std::string& source_name) {
  auto fail = [&](const std::string& what) { throw Error(source_name + ": " + what); };
  if (bytes.size() < 8) fail("too short for a safetensors file (it has no 8-byte header length)");
  std::uint64_t header_size = 0;
  for (int i = 7; i >= 0; --i) header_size = header_size << 8 | static_cast<unsigned char>(bytes[static_cast<std::size_t>(i)]);
  if (header_size > bytes.size() - 8)
    fail("the header length (" + std::to_string(header_size) + " bytes) runs past the end of the file (" +
         std::to_string(bytes.size()) + " bytes): not a safetensors file, or a truncated one");
  const std::string_view header_text = bytes.substr(8, static_cast<std::size_t>(header_size));
  const std::string_view data = bytes.substr(8 + static_cast<std::size_t>(header_size));

  nlohmann::json header;
  try {
    header = nlohmann::json::parse(header_text.begin(), header_text.end());
  } catch (const nlohmann::json::exception&) {
    fail("the header is not valid JSON");
  }
  if (!header.is_object()) fail("the header is not a JSON object");

  Safetensors out;
  std::vector<std::pair<std::uint64_t, std::uint64_t>> ranges;
  for (const auto& [name, info] : header.items()) {
    if (name == "__metadata__") {
      if (!info.is_object()) fail("__metadata__ is not a JSON object");
      for (const auto& [key, value] : info.items()) {
        if (!value.is_string()) fail("__metadata__ entry '" + key + "' is not a string");
        out.metadata[key] = value.get<std::string>();
      }
      continue;
    }
    const std::string where = "tensor '" + name + "'";
    if (!info.is_object() || !info.contains("dtype") || !info.contains("shape") || !info.contains("data_offsets"))
      fail(where + " needs dtype, shape and data_offsets");
    if (info["dtype"] != "F32")
      fail(where + " has dtype " + info["dtype"].dump() + "; this reader takes F32 tensors only");
    Tensor t;
    std::uint64_t count = 1;
    if (!info["shape"].is_array()) fail(where + " has a shape that is not a list");
    for (const auto& d : info["shape"]) {
      if (!d.is_number_unsigned()) fail(where + " has a shape that is not a list of non-negative integers");
      const std::uint64_t n = d.get<std::uint64_t>();
      if (n != 0 && count > (std::uint64_t(1) << 40) / n) fail(where + " is impossibly large");
      count *= n;
      t.shape.push_back(static_cast<std::int64_t>(n));
    }
    const auto& offsets = info["data_offsets"];
    if (!offsets.is_array() || offsets.size() != 2 || !offsets[0].is_number_unsigned() || !offsets[1].is_number_unsigned())
      fail(where + " has data_offsets that are not two non-negative integers");
    const std::uint64_t begin = offsets[0].get<std::uint64_t>(), end = offsets[1].get<std::uint64_t>();
    if (begin > end || end > data.size())
      fail(where + " has bytes [" + std::to_string(begin) + ", " + std::to_string(end) +
           ") outside the data (" + std::to_string(data.size()) + " bytes)");
    if (end - begin != count * 4)
      fail(where + " holds " + std::to_string(end - begin) + " bytes but its shape needs " + std::to_string(count * 4));
    ranges.emplace_back(begin, end);
    t.values.resize(static_cast<std::size_t>(count));
    if (count) std::memcpy(t.values.data(), data.data() + begin, static_cast<std::size_t>(count * 4));  // little-endian host
    for (std::size_t i = 0; i < t.values.size(); ++i)
      if (!std::isfinite(t.values[i])) fail(where + " holds a value that is not finite at element " + std::to_string(i));
    out.tensors.emplace(name, std::move(t));
  }
  std::sort(ranges.begin(), ranges.end());
  for (std::size_t i = 1; i < ranges.size(); ++i)
    if (ranges[i].first < ranges[i - 1].second && ranges[i].first < ranges[i].second)
      fail("two tensors share bytes at offset " + std::to_string(ranges[i].first));
  return out;
}

std::string read_model_bytes(const std::string& path, std::size_t max_bytes) {
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) throw Error(path + ": cannot open the model file");
  const std::streamoff size = in.tellg();
  if (size < 0) throw Error(path + ": cannot read the model file");
  if (static_cast<std::size_t>(size) > max_bytes)
    throw Error(path + ": the model file is " + std::to_string(size) + " bytes, more than the limit of " +
                std::to_string(max_bytes));
  std::string bytes(static_cast<std::size_t>(size), '\0');
  in.seekg(0);
  if (!in.read(bytes.data(), static_cast<std::streamsize>(bytes.size()))) throw Error(path + ": cannot read the model file");
  return bytes;
}

Safetensors read_safetensors(const std::string& path, std::size_t max_bytes) {
  return parse_safetensors(read_model_bytes(path, max_bytes), path);
}

}  // namespace silk
