// Where the tests find real motion capture, and small helpers shared by the test files.
#pragma once
#include <string>
#include <vector>

namespace silk::test {

/// ../shared/data: the read-only motion capture (LaFAN1 excerpts, CMU, Bandai archives).
std::string shared_data(const std::string& relative);
/// .data/: the unpacked Bandai Namco folder prepared by scripts/unpack-data.
std::string unpacked_data(const std::string& relative);
/// tests/data: the project's own fixtures (malformed files, ...).
std::string test_data(const std::string& relative);
/// A path inside the project (samples/..., core/profiles/...).
std::string source_path(const std::string& relative);
/// The files directly in `folder` whose names end with `suffix`, sorted by name.
std::vector<std::string> list_files(const std::string& folder, const std::string& suffix);
/// Whole file as text; throws std::runtime_error when it cannot be read.
std::string read_text(const std::string& path);

}  // namespace silk::test
