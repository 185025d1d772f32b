#include "haar/api/hairstyle.h"

#include "haar/api/api_guard.h"
#include "haar/api/hairstyle_data.h"
#include "haar/diffusion/hairstyle_files.h"
#include "haar/render/image.h"
#include "haar/render/strand_renderer.h"

namespace haar {
namespace {

const HairstyleData& empty_data() {
  static const HairstyleData empty;
  return empty;
}

}  // namespace

Hairstyle::Hairstyle() = default;
Hairstyle::Hairstyle(std::shared_ptr<const HairstyleData> data) : data_(std::move(data)) {}

std::int64_t Hairstyle::num_strands() const { return static_cast<std::int64_t>(points().empty() ? 0 : offsets().size() - 1); }
const std::vector<float>& Hairstyle::points() const { return (data_ ? *data_ : empty_data()).hair.dense.raw_points(); }
const std::vector<std::int64_t>& Hairstyle::offsets() const { return (data_ ? *data_ : empty_data()).hair.dense.offsets(); }
const std::string& Hairstyle::prompt() const { return (data_ ? *data_ : empty_data()).prompt; }
std::uint64_t Hairstyle::seed() const { return data_ ? data_->seed : 0; }

std::vector<std::filesystem::path> Hairstyle::save(const std::filesystem::path& stem, const std::vector<std::string>& formats) const {
  return api_guard([&] {
    if (!data_) throw ConfigError("Hairstyle::save: an empty hairstyle; take one from Generator::sample");
    std::string list;
    for (const auto& f : formats) list += (list.empty() ? "" : ",") + f;
    const auto fmts = parse_output_formats(list);
    if (!stem.parent_path().empty()) std::filesystem::create_directories(stem.parent_path());
    return write_hairstyle_files(stem, data_->hair.dense, data_->hair.guides, data_->hair.map, *data_->head, fmts, data_->metadata);
  });
}

void Hairstyle::render_png(const std::filesystem::path& file, int size) const {
  api_guard([&] {
    if (!data_) throw ConfigError("Hairstyle::render_png: an empty hairstyle; take one from Generator::sample");
    if (size < 16 || size > 8192) throw ConfigError("Hairstyle::render_png: size " + std::to_string(size) + " is outside [16, 8192]");
    RenderOptions o = preview_render_options(size);
    o.view = View::ThreeQuarter;
    write_png(file, render_hair(data_->hair.dense, &data_->head->mesh, o));
  });
}

}  // namespace haar
