#pragma once
// Small helpers shared by the test files: per-test scratch directories and whole-file I/O.
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "test_paths.h"

namespace haar::testing {

// A fresh, empty directory under the build tree for one test.
inline std::filesystem::path test_dir(const std::string& name) {
  const std::filesystem::path p = std::filesystem::path(HAAR_BINARY_DIR) / "test_scratch" / name;
  std::filesystem::remove_all(p);
  std::filesystem::create_directories(p);
  return p;
}

inline std::string read_text(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

inline void write_text(const std::filesystem::path& p, const std::string& s) {
  std::ofstream(p, std::ios::binary) << s;
}

}  // namespace haar::testing

using namespace haar::testing;
