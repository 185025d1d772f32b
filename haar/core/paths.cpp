#include "haar/core/paths.h"

#include <cstdlib>
#include <system_error>

namespace haar {
namespace {

namespace fs = std::filesystem;

// PREFIX/share/haar/`sub` of an installed program PREFIX/bin/tool, or empty when the program does not
// run from an installed tree (a build folder, a program of its own).
fs::path installed(const char* sub) {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (ec) return {};
  const fs::path dir = exe.parent_path().parent_path() / "share" / "haar" / sub;
  return fs::is_directory(dir, ec) ? dir : fs::path{};
}

fs::path locate(const char* env_name, const char* sub, const char* source_tree) {
  if (const char* env = std::getenv(env_name); env && *env) return env;
  if (fs::path dir = installed(sub); !dir.empty()) return dir;
  return source_tree;
}

}  // namespace

fs::path data_dir() { return locate("HAAR_DATA_DIR", "data", HAAR_SOURCE_DATA_DIR); }

fs::path config_dir() { return locate("HAAR_CONFIG_DIR", "configs", HAAR_SOURCE_CONFIG_DIR); }

fs::path default_head_path() { return data_dir() / "head" / "default_head.obj"; }

}  // namespace haar
