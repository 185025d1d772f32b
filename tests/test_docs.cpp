// Every key of every shipped config is documented in docs/config.md, and the shipped configs parse.
#include <yaml-cpp/yaml.h>

#include <catch2/catch.hpp>
#include <filesystem>
#include <set>

#include "haar/core/config.h"
#include "haar/diffusion/edit.h"
#include "haar/geometry/head_config.h"
#include "haar/render/render_config.h"
#include "test_util.h"

namespace fs = std::filesystem;

namespace {

const fs::path kSourceDir = fs::path(HAAR_TEST_DIR).parent_path();

void collect_keys(const YAML::Node& node, const std::string& prefix, std::set<std::string>& out) {
  for (const auto& kv : node) {
    const std::string key = prefix + kv.first.as<std::string>();
    if (kv.second.IsMap())
      collect_keys(kv.second, key + ".", out);
    else
      out.insert(key);
  }
}

std::vector<fs::path> shipped_configs() {
  std::vector<fs::path> files;
  for (const auto& e : fs::recursive_directory_iterator(kSourceDir / "configs"))
    if (e.is_regular_file() && e.path().extension() == ".yaml") files.push_back(e.path());
  return files;
}

}  // namespace

TEST_CASE("docs/config.md documents every key of every shipped config", "[docs]") {
  const std::string doc = haar::testing::read_text(kSourceDir / "docs" / "config.md");
  REQUIRE(!doc.empty());
  const auto files = shipped_configs();
  REQUIRE(!files.empty());
  for (const auto& f : files) {
    std::set<std::string> keys;
    collect_keys(YAML::LoadFile(f.string()), "", keys);
    for (const auto& k : keys) {
      INFO(f.filename().string() << ": key " << k);
      CHECK(doc.find("`" + k + "`") != std::string::npos);
    }
  }
}

TEST_CASE("configs/render.yaml is accepted by haar_render's readers", "[docs]") {
  haar::ConfigReader cfg = haar::ConfigReader::from_file(kSourceDir / "configs" / "render.yaml");
  const haar::RenderConfig rc = haar::read_render_config(cfg.section("render"));
  const haar::HeadConfig hc = haar::read_head_config(cfg.section("head"));
  CHECK_NOTHROW(cfg.finish());
  CHECK(rc.options.width == 1024);
  CHECK(hc.scalp_resolution == 256);
}

TEST_CASE("render config rejects bad values with file, line and key", "[docs]") {
  auto reader = [](const std::string& yaml) { return haar::ConfigReader::from_string(yaml, "r.yaml"); };
  CHECK_THROWS_WITH(haar::read_render_config(reader("view: sidways\n")), Catch::Contains("r.yaml:1: view"));
  CHECK_THROWS_WITH(haar::read_render_config(reader("width: 8\n")), Catch::Contains("width"));
  CHECK_THROWS_WITH(haar::read_render_config(reader("hair_color: [0.1, 0.2]\n")), Catch::Contains("three sRGB values"));
  CHECK_THROWS_WITH(haar::read_render_config(reader("hair_colour: [0.1, 0.2, 0.3]\n")),
                    Catch::Contains("did you mean 'hair_color'"));
}

TEST_CASE("configs/edit.yaml is accepted by haar_edit's reader and its checks", "[docs][edit]") {
  haar::ConfigReader cfg = haar::ConfigReader::from_file(kSourceDir / "configs" / "edit.yaml");
  const haar::EditOptions o = haar::read_edit_options(cfg.section("edit", true));
  CHECK_NOTHROW(cfg.finish());
  CHECK_NOTHROW(haar::check_edit_options(o));
  CHECK(o.start_from_inversion);
  // The values docs/config.md and the editing report quote.
  CHECK(o.inversion_steps == 300);
  CHECK(o.inversion_lr == 5e-2);
  CHECK(o.finetune_steps == 600);
  CHECK(o.finetune_ema == 0.9997);
}

TEST_CASE("configs/edit_reference.yaml holds the reference's editing settings", "[docs][edit]") {
  haar::ConfigReader cfg = haar::ConfigReader::from_file(kSourceDir / "configs" / "edit_reference.yaml");
  const haar::EditOptions o = haar::read_edit_options(cfg.section("edit", true));
  CHECK_NOTHROW(cfg.finish());
  CHECK_NOTHROW(haar::check_edit_options(o));
  CHECK(!o.start_from_inversion);
  CHECK(o.sampling.sampler.sampler == haar::Sampler::EulerAncestral);
  CHECK(o.inversion_steps == 1500);
  CHECK(o.inversion_lr == 1e-3);
  CHECK(o.finetune_steps == 600);
  CHECK(o.finetune_lr == 1e-4);
}
