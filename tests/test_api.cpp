// The public API (haar/haar.h) as a program of its own uses it: only its headers, errors as haar::Error.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "haar/haar.h"
#include "test_util.h"

namespace fs = std::filesystem;

namespace {

haar::SampleOptions quick(std::uint64_t seed) {
  haar::SampleOptions o;
  o.seed = seed;
  o.steps = 3;
  o.strands = 300;
  return o;
}

}  // namespace

TEST_CASE("api: a prompt gives hairstyles, the same seed the same ones, and files DCC tools read", "[api]") {
  haar::GeneratorOptions go;
  go.device = "cpu";
  go.threads = 2;
  haar::Generator g(go);
  CHECK(g.device() == "cpu");
  CHECK_FALSE(haar::version().empty());
  const auto a = g.sample("long wavy hair", 2, quick(7));
  REQUIRE(a.size() == 2);
  CHECK(a[0].num_strands() >= 300);
  CHECK(a[0].offsets().size() == static_cast<std::size_t>(a[0].num_strands()) + 1);
  CHECK(a[0].points().size() == static_cast<std::size_t>(a[0].offsets().back()) * 3);
  CHECK(a[0].prompt() == "long wavy hair");
  CHECK(a[0].points() != a[1].points());  // two noise streams
  const auto b = g.sample("long wavy hair", 2, quick(7));
  CHECK(b[0].points() == a[0].points());  // reproducible, bit for bit
  CHECK(b[1].points() == a[1].points());
  // Alone, sample 0 draws the same noise; only the batch's float rounding differs.
  const auto alone = g.sample("long wavy hair", 1, quick(7));
  REQUIRE(alone[0].points().size() == a[0].points().size());
  float worst = 0.f;
  for (std::size_t k = 0; k < a[0].points().size(); ++k) worst = std::max(worst, std::abs(alone[0].points()[k] - a[0].points()[k]));
  CHECK(worst < 1e-4f);
  CHECK(g.sample("long wavy hair", 1, quick(8))[0].points() != a[0].points());

  const fs::path dir = test_dir("api_files");
  const auto files = a[0].save(dir / "hair", {"data", "obj", "usda"});
  for (const char* name : {"hair.data", "hair.obj", "hair.usda"}) CHECK(fs::file_size(dir / name) > 0);
  CHECK(files.size() >= 3);
  a[0].render_png(dir / "hair.png", 64);
  CHECK(fs::file_size(dir / "hair.png") > 0);
}

TEST_CASE("api: bad input is a haar::Error that names the fix, and writes nothing", "[api]") {
  haar::GeneratorOptions go;
  go.device = "cpu";
  go.model_dir = "no/such/model";
  CHECK_THROWS_AS(haar::Generator(go), haar::Error);
  CHECK_THROWS_WITH(haar::Generator(go), Catch::Contains("no/such/model"));
  go.model_dir.clear();
  go.precision = "fp8";
  CHECK_THROWS_WITH(haar::Generator(go), Catch::Contains("fp8"));
  go.precision = "fp32";
  haar::Generator g(go);
  CHECK_THROWS_AS(g.sample("   ", 1, quick(1)), haar::Error);
  CHECK_THROWS_WITH(g.sample("   ", 1, quick(1)), Catch::Contains("empty prompt"));
  CHECK_THROWS_WITH(g.sample("short hair", 0, quick(1)), Catch::Contains("n = 0"));
  haar::SampleOptions bad = quick(1);
  bad.sampler = "ddim";
  CHECK_THROWS_WITH(g.sample("short hair", 1, bad), Catch::Contains("ddim"));
  CHECK_THROWS_WITH(g.sample_condition("missing.safetensors", 1, quick(1)), Catch::Contains("missing.safetensors"));
  const fs::path dir = test_dir("api_bad");
  const auto h = g.sample("short hair", 1, quick(2));
  CHECK_THROWS_WITH(h[0].save(dir / "hair", {"fbx"}), Catch::Contains("fbx"));
  CHECK(fs::is_empty(dir));
  CHECK_THROWS_AS(haar::Hairstyle().save(dir / "empty"), haar::Error);
  haar::Generator moved = std::move(g);
  CHECK(moved.device() == "cpu");
  CHECK_THROWS_WITH(g.sample("short hair", 1, quick(1)), Catch::Contains("moved from"));  // NOLINT(bugprone-use-after-move)
}
