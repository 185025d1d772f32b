#include "haar/core/paths.h"

#include <cstdlib>

namespace haar {

std::filesystem::path data_dir() {
  if (const char* env = std::getenv("HAAR_DATA_DIR"); env && *env) return env;
  return HAAR_SOURCE_DATA_DIR;
}

std::filesystem::path default_head_path() { return data_dir() / "head" / "default_head.obj"; }

}  // namespace haar
