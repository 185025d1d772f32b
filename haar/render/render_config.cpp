#include "haar/render/render_config.h"

#include "haar/core/config.h"

namespace haar {
namespace {

Eigen::Vector3f read_colour(ConfigReader& c, const std::string& key, const Eigen::Vector3f& fallback) {
  const std::vector<double> v = c.get<std::vector<double>>(key, {fallback.x(), fallback.y(), fallback.z()});
  if (v.size() != 3) c.fail(key, "expected three sRGB values in [0, 1], e.g. [0.35, 0.22, 0.12]");
  for (double x : v)
    if (!(x >= 0.0 && x <= 1.0)) c.fail(key, "colour components must lie in [0, 1]");
  return Eigen::Vector3d(v[0], v[1], v[2]).cast<float>();
}

}  // namespace

RenderConfig read_render_config(ConfigReader c) {
  RenderConfig rc;
  RenderOptions& o = rc.options;
  std::vector<std::string> names;
  for (View v : all_views()) names.push_back(view_name(v));
  o.view = view_from_string(c.get_choice("view", view_name(o.view), names));
  o.width = c.get_in_range("width", o.width, 16, 16384);
  o.height = c.get_in_range("height", o.height, 16, 16384);
  o.hair_color = read_colour(c, "hair_color", o.hair_color);
  o.skin_color = read_colour(c, "skin_color", o.skin_color);
  o.line_width = c.get_in_range("line_width", o.line_width, 0.1f, 32.f);
  o.hair_opacity = c.get_in_range("hair_opacity", o.hair_opacity, 0.01f, 1.f);
  o.draw_head = c.get("draw_head", o.draw_head);
  o.margin = c.get_in_range("margin", o.margin, 0.f, 0.45f);
  o.max_strands =
      static_cast<std::size_t>(c.get_in_range("max_strands", static_cast<std::int64_t>(o.max_strands), std::int64_t{0}, std::int64_t{1} << 40));
  rc.sheet_columns = c.get_in_range("sheet_columns", rc.sheet_columns, 0, 64);
  c.finish();
  return rc;
}

}  // namespace haar
