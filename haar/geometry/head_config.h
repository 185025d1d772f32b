#pragma once
// The `head:` section shared by every tool that places hair on a head.
#include <filesystem>
#include <string>

#include "haar/geometry/head.h"

namespace haar {

class ConfigReader;

struct HeadConfig {
  std::string obj;               // OBJ head with a `scalp` group; empty = the shipped default head
  int scalp_resolution = 256;    // T of the scalp UV raster
  std::string cache_dir;         // scalp-map cache; empty = default_cache_dir()
};

// Reads (and finishes) a `head:` section.
HeadConfig read_head_config(ConfigReader section);

// Loads the configured head. With no path it loads data/head/default_head.obj, or builds the default
// head in memory (with a warning) when the shipped file is missing.
Head load_configured_head(const HeadConfig& config);

}  // namespace haar
