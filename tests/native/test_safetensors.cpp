// The .safetensors reader: a valid file loads; each kind of broken file is refused with a
// sentence that says what is wrong.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstring>
#include <limits>
#include <nlohmann/json.hpp>

#include "silk/error.hpp"
#include "silk/safetensors.hpp"

using silk::parse_safetensors;

namespace {

// A file from a header and a data block, with the header length written little-endian.
std::string file(const std::string& header, const std::string& data = "") {
  std::string out(8, '\0');
  std::uint64_t n = header.size();
  for (int i = 0; i < 8; ++i) out[static_cast<std::size_t>(i)] = static_cast<char>((n >> (8 * i)) & 0xff);
  return out + header + data;
}

std::string floats(std::vector<float> values) {
  std::string s(values.size() * 4, '\0');
  std::memcpy(s.data(), values.data(), s.size());
  return s;
}

std::string header(const std::string& dtype, const std::string& shape, const std::string& offsets,
                   const std::string& extra = "") {
  return "{\"w\":{\"dtype\":\"" + dtype + "\",\"shape\":" + shape + ",\"data_offsets\":" + offsets + "}" + extra + "}";
}

}  // namespace

TEST_CASE("a valid safetensors file gives its tensors and metadata") {
  const std::string bytes = file(
      "{\"__metadata__\":{\"silk\":\"{}\"},\"w\":{\"dtype\":\"F32\",\"shape\":[2,3],\"data_offsets\":[0,24]},"
      "\"b\":{\"dtype\":\"F32\",\"shape\":[2],\"data_offsets\":[24,32]}}",
      floats({1, 2, 3, 4, 5, 6, -1, 0.5f}));
  const silk::Safetensors st = parse_safetensors(bytes, "m.safetensors");
  REQUIRE(st.tensors.size() == 2);
  CHECK(st.tensors.at("w").shape == std::vector<std::int64_t>{2, 3});
  CHECK(st.tensors.at("w").values == std::vector<float>{1, 2, 3, 4, 5, 6});
  CHECK(st.tensors.at("b").values == std::vector<float>{-1, 0.5f});
  CHECK(st.metadata.at("silk") == "{}");
}

TEST_CASE("broken safetensors files are refused, one sentence each") {
  const std::string six = floats({1, 2, 3, 4, 5, 6});
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const struct {
    const char* what;
    std::string bytes;
    const char* message;
  } cases[] = {
      {"too short", std::string(5, '\0'), "too short"},
      {"header past the end", file("{}").substr(0, 8) + "{", "runs past the end"},
      {"not JSON", file("{\"w\":", six), "not valid JSON"},
      {"not an object", file("[1,2]", six), "not a JSON object"},
      {"missing fields", file("{\"w\":{\"dtype\":\"F32\"}}", six), "needs dtype, shape and data_offsets"},
      {"wrong dtype", file(header("F16", "[3]", "[0,6]"), six), "F32 tensors only"},
      {"bad shape", file(header("F32", "[-2,3]", "[0,24]"), six), "non-negative integers"},
      {"shape not a list", file(header("F32", "6", "[0,24]"), six), "not a list"},
      {"offsets outside", file(header("F32", "[6]", "[0,48]"), six), "outside the data"},
      {"offsets reversed", file(header("F32", "[0]", "[8,4]"), six), "outside the data"},
      {"size mismatch", file(header("F32", "[5]", "[0,24]"), six), "its shape needs 20"},
      {"bad offsets", file(header("F32", "[6]", "[0]"), six), "two non-negative integers"},
      {"overlap", file("{\"a\":{\"dtype\":\"F32\",\"shape\":[4],\"data_offsets\":[0,16]},"
                       "\"b\":{\"dtype\":\"F32\",\"shape\":[4],\"data_offsets\":[8,24]}}", six), "share bytes"},
      {"metadata not strings", file(header("F32", "[6]", "[0,24]", ",\"__metadata__\":{\"a\":1}"), six), "is not a string"},
      {"not finite", file(header("F32", "[3]", "[0,12]"), floats({1, nan, 3})), "not finite at element 1"},
  };
  for (const auto& c : cases) {
    INFO(c.what);
    CHECK_THROWS_WITH(parse_safetensors(c.bytes, "broken.safetensors"),
                      Catch::StartsWith("broken.safetensors: ") && Catch::Contains(c.message));
  }
  CHECK_THROWS_WITH(silk::read_safetensors("no-such-model.safetensors"), Catch::Contains("no-such-model.safetensors"));
}
