// Where the tests find real motion capture, and small helpers shared by the test files.
#pragma once
#include <filesystem>
#include <string>
#include <vector>

namespace silk::test {

/// $SILK_SHARED_DATA when CMake was configured, else ../shared/data: the read-only motion
/// capture (LaFAN1 excerpts, CMU, Bandai archives).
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

/// A folder under the system's temporary directory, removed with everything in it.
struct TempFolder {
  std::filesystem::path path;
  explicit TempFolder(const std::string& prefix = "silk-test");
  ~TempFolder();
  TempFolder(const TempFolder&) = delete;
  TempFolder& operator=(const TempFolder&) = delete;
  /// Names of what the folder holds, sorted.
  std::vector<std::string> entries() const;
  std::string file(const std::string& name) const { return (path / name).string(); }
};

}  // namespace silk::test
