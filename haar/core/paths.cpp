#include "haar/core/paths.h"

#include <cstdlib>

namespace haar {
namespace {

std::filesystem::path from_env_or(const char* name, const char* fallback) {
  if (const char* env = std::getenv(name); env && *env) return env;
  return fallback;
}

}  // namespace

std::filesystem::path data_dir() { return from_env_or("HAAR_DATA_DIR", HAAR_SOURCE_DATA_DIR); }

std::filesystem::path config_dir() { return from_env_or("HAAR_CONFIG_DIR", HAAR_SOURCE_CONFIG_DIR); }

std::filesystem::path default_head_path() { return data_dir() / "head" / "default_head.obj"; }

}  // namespace haar
