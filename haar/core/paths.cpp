#include "haar/core/paths.h"

#include <dlfcn.h>

#include <cstdlib>
#include <system_error>
#include <vector>

namespace haar {
namespace {

namespace fs = std::filesystem;

// PREFIX/share/haar/`sub` of an installed tree: beside the shared libhaar this code is in (PREFIX/lib or
// PREFIX/lib/<arch>), or beside the running program (PREFIX/bin). Empty outside an installed tree (a build
// folder, a program of its own linked with the static library, which finds its data through the CMake
// package instead: GeneratorOptions).
fs::path installed(const char* sub) {
  std::error_code ec;
  std::vector<fs::path> homes;
  Dl_info info{};
  if (dladdr(reinterpret_cast<void*>(&data_dir), &info) && info.dli_fname && *info.dli_fname) {
    const fs::path lib = fs::absolute(info.dli_fname, ec).parent_path();
    homes = {lib.parent_path(), lib.parent_path().parent_path()};
  }
  if (const fs::path exe = fs::read_symlink("/proc/self/exe", ec); !ec) homes.push_back(exe.parent_path().parent_path());
  for (const auto& home : homes)
    if (const fs::path dir = home / "share" / "haar" / sub; fs::is_directory(dir, ec)) return dir;
  return {};
}

fs::path locate(const char* env_name, const char* sub, const char* source_tree) {
  if (const char* env = std::getenv(env_name); env && *env) return env;
  if (fs::path dir = installed(sub); !dir.empty()) return dir;
  return source_tree;
}

}  // namespace

fs::path data_dir() { return locate("HAAR_DATA_DIR", "data", HAAR_SOURCE_DATA_DIR); }

fs::path config_dir() { return locate("HAAR_CONFIG_DIR", "configs", HAAR_SOURCE_CONFIG_DIR); }

fs::path text_encoder_dir() { return locate("HAAR_TEXT_ENCODER_DIR", "text-encoders", HAAR_SOURCE_DEPS_DIR "/text-encoders"); }

fs::path default_head_path() { return data_dir() / "head" / "default_head.obj"; }

}  // namespace haar
