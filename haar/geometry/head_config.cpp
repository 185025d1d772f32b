#include "haar/geometry/head_config.h"

#include <spdlog/spdlog.h>

#include "haar/core/config.h"
#include "haar/core/paths.h"
#include "haar/geometry/head_builder.h"
#include "haar/geometry/scalp.h"

namespace haar {

HeadConfig read_head_config(ConfigReader s) {
  HeadConfig c;
  c.obj = s.get<std::string>("obj", c.obj);
  c.scalp_resolution = s.get_in_range<int>("scalp_resolution", c.scalp_resolution, 8, kMaxScalpResolution);
  c.cache_dir = s.get<std::string>("cache_dir", c.cache_dir);
  s.finish();
  return c;
}

Head load_configured_head(const HeadConfig& c) {
  if (!c.obj.empty()) return load_head_obj(c.obj);
  const auto path = default_head_path();
  if (std::filesystem::exists(path)) return load_head_obj(path);
  spdlog::warn("{} is missing; building the default head in memory (regenerate the file with `haar_data head`)",
               path.string());
  return build_default_head();
}

}  // namespace haar
