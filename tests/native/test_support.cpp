#include "test_support.hpp"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <random>
#include <unistd.h>
#include <sstream>
#include <stdexcept>

namespace silk::test {

std::string shared_data(const std::string& relative) { return std::string(SILK_SHARED_DATA) + "/" + relative; }
std::string unpacked_data(const std::string& relative) { return std::string(SILK_UNPACKED_DATA) + "/" + relative; }
std::string test_data(const std::string& relative) { return std::string(SILK_TEST_DATA) + "/" + relative; }
std::string source_path(const std::string& relative) { return std::string(SILK_SOURCE_DIR) + "/" + relative; }

std::vector<std::string> list_files(const std::string& folder, const std::string& suffix) {
  std::vector<std::string> out;
  for (const auto& entry : std::filesystem::directory_iterator(folder)) {
    const std::string p = entry.path().string();
    if (entry.is_regular_file() && p.size() >= suffix.size() &&
        p.compare(p.size() - suffix.size(), suffix.size(), suffix) == 0)
      out.push_back(p);
  }
  std::sort(out.begin(), out.end());
  return out;
}

std::string read_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read " + path);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

TempFolder::TempFolder(const std::string& prefix) {
  path = std::filesystem::temp_directory_path() /
         (prefix + "-" + std::to_string(::getpid()) + "-" + std::to_string(std::random_device{}()));
  std::filesystem::create_directories(path);
}

TempFolder::~TempFolder() {
  std::error_code ec;
  std::filesystem::remove_all(path, ec);
}

std::vector<std::string> TempFolder::entries() const {
  std::vector<std::string> out;
  for (const auto& e : std::filesystem::directory_iterator(path)) out.push_back(e.path().filename().string());
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace silk::test
