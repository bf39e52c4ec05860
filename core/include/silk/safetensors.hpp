// The .safetensors container: an 8-byte little-endian header length, a JSON header naming
// every tensor's dtype, shape and byte range, then the raw bytes. The reader checks all of it.
#pragma once
#include <map>
#include <string>
#include <string_view>

#include "silk/transformer.hpp"

namespace silk {

struct Safetensors {
  TensorMap tensors;                            // float32 only
  std::map<std::string, std::string> metadata;  // the header's "__metadata__"
};

/// Parses a whole file's bytes. `source_name` names it in errors. Throws silk::Error with one
/// sentence for: a file too short for the header length, a header length past the end, a
/// header that is not a JSON object, a tensor whose dtype is not F32, whose shape is not a
/// list of non-negative integers, whose byte range is outside the data or does not match its
/// shape, two tensors sharing bytes, metadata that is not a string map, and a value that is
/// not finite (naming the tensor and the element).
Safetensors parse_safetensors(std::string_view bytes, const std::string& source_name);

constexpr std::size_t kMaxModelBytes = std::size_t(2) << 30;

/// A model file's bytes; refuses a file larger than `max_bytes` before reading it.
std::string read_model_bytes(const std::string& path, std::size_t max_bytes = kMaxModelBytes);

/// read_model_bytes, then parse_safetensors.
Safetensors read_safetensors(const std::string& path, std::size_t max_bytes = kMaxModelBytes);

}  // namespace silk
