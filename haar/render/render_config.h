#pragma once
// The `render:` config section (configs/render.yaml), shared by haar_render and every tool that writes
// previews.
#include "haar/render/strand_renderer.h"

namespace haar {

class ConfigReader;

struct RenderConfig {
  RenderOptions options;
  int sheet_columns = 0;  // contact sheets: 0 = as near square as the count allows
};

// Reads (and finishes) a `render:` section; absent keys keep RenderOptions' defaults.
RenderConfig read_render_config(ConfigReader section);

}  // namespace haar
