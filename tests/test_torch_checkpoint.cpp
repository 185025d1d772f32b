// The native torch.save reader on fixtures made by tests/fixtures/checkpoints/make_checkpoints.py.
#include <catch2/catch.hpp>
#include <cstring>
#include <filesystem>

#include "haar/core/error.h"
#include "haar/io/torch_checkpoint.h"
#include "test_util.h"

namespace fs = std::filesystem;
using haar::Checkpoint;
using haar::CheckpointTensor;

namespace {

fs::path fixture(const std::string& name) { return fs::path(HAAR_TEST_DIR) / "fixtures" / "checkpoints" / name; }

template <class T>
std::vector<T> values(const CheckpointTensor& t) {
  REQUIRE(t.element_size() == sizeof(T));
  std::vector<T> v(static_cast<std::size_t>(t.numel()));
  t.copy_contiguous(v.data());
  return v;
}

float half_to_float(std::uint16_t h) {
  const std::uint32_t sign = (h >> 15) & 1, exp = (h >> 10) & 31, mant = h & 1023;
  float m = static_cast<float>(mant) / 1024.f;
  const float v = exp == 0 ? std::ldexp(m, -14) : std::ldexp(1.f + m, static_cast<int>(exp) - 15);
  return sign ? -v : v;
}

}  // namespace

TEST_CASE("checkpoint: OrderedDict state dicts, parameters and dtypes load by name", "[checkpoint]") {
  const Checkpoint c = haar::read_torch_checkpoint(fixture("model.pt"));
  const CheckpointTensor& w = c.tensors.at("model.layer.weight");
  CHECK(w.dtype == "float32");
  CHECK(w.shape == std::vector<std::int64_t>{2, 3});
  CHECK(values<float>(w) == std::vector<float>{0.5f, -1.f, 2.f, 3.25f, 4.f, -5.5f});
  CHECK(values<float>(c.tensors.at("model.layer.bias")) == std::vector<float>{0.125f, -0.25f});
  CHECK(values<double>(c.tensors.at("model.norm.running_mean")) == std::vector<double>{1, 2, 3});
  const CheckpointTensor& nbt = c.tensors.at("model.norm.num_batches_tracked");
  CHECK(nbt.shape.empty());
  CHECK(values<std::int64_t>(nbt) == std::vector<std::int64_t>{7});
  const auto h = values<std::uint16_t>(c.tensors.at("model.half"));
  CHECK(half_to_float(h[0]) == 1.f);
  CHECK(half_to_float(h[1]) == -2.f);
  CHECK(half_to_float(h[3]) == 65504.f);
  CHECK(values<std::uint8_t>(c.tensors.at("model.mask")) == std::vector<std::uint8_t>{1, 0, 1});
  CHECK(c.tensors.at("model.empty").numel() == 0);
  CHECK(values<float>(c.tensors.at("model_ema.layer.weight")) == std::vector<float>{9.f});
}

TEST_CASE("checkpoint: strided views of one storage copy out in row-major order", "[checkpoint]") {
  const Checkpoint c = haar::read_torch_checkpoint(fixture("model.pt"));
  // shared.t is the transpose of arange(12).view(3, 4).
  const auto t = values<float>(c.tensors.at("model.shared.t"));
  const std::vector<float> expected = {0, 4, 8, 1, 5, 9, 2, 6, 10, 3, 7, 11};
  CHECK(t == expected);
  CHECK(values<float>(c.tensors.at("model.shared.row")) == std::vector<float>{4, 5, 6, 7});
  CHECK(c.tensors.at("model.shared.t").storage == c.tensors.at("model.shared.row").storage);
}

TEST_CASE("checkpoint: scalars, nested plain dicts, int keys and sub()", "[checkpoint]") {
  const Checkpoint c = haar::read_torch_checkpoint(fixture("model.pt"));
  CHECK(c.scalars.at("step") == "1234");
  CHECK(std::stod(c.scalars.at("lr")) == 1e-4);
  CHECK(c.scalars.at("name") == "fixture");
  CHECK(c.scalars.at("flag") == "true");
  CHECK(c.scalars.at("opt.state.0.step") == "3");
  CHECK(c.scalars.at("opt.param_groups.0.betas.1") == "0.999");
  CHECK(c.tensors.count("opt.state.0.exp_avg") == 1);
  const auto ema = c.sub("model_ema");
  REQUIRE(ema.size() == 1);
  CHECK(ema.count("layer.weight") == 1);
  CHECK(c.sub("model").size() == 9);
}

TEST_CASE("checkpoint: a single-entry dict loads (torch::pickle_load fails on it)", "[checkpoint]") {
  const Checkpoint c = haar::read_torch_checkpoint(fixture("single_entry.pt"));
  CHECK(values<float>(c.tensors.at("single.w")) == std::vector<float>{1.5f});
}

TEST_CASE("checkpoint: untrusted content is refused with a clear error", "[checkpoint]") {
  CHECK_THROWS_WITH(haar::read_torch_checkpoint(fixture("evil_global.pt")),
                    Catch::Contains("global 'posix.system' is not allowed"));
  CHECK_THROWS_WITH(haar::read_torch_checkpoint(fixture("out_of_bounds.pt")), Catch::Contains("of a storage of 2"));
  CHECK_THROWS_AS(haar::read_torch_checkpoint(fixture("missing.pt")), haar::IoError);
  CHECK_THROWS_WITH(haar::read_torch_checkpoint_bytes("plain text, not a zip", "x.pt"),
                    Catch::Contains("x.pt: not a zip archive"));
}

TEST_CASE("checkpoint: every truncation and byte flip fails cleanly or loads", "[checkpoint]") {
  const std::string good = haar::testing::read_text(fixture("model.pt"));
  REQUIRE(good.size() > 1000);
  int refused = 0;
  for (std::size_t cut = 0; cut < good.size(); cut += 7) {
    try {
      haar::read_torch_checkpoint_bytes(good.substr(0, cut), "cut.pt");
    } catch (const haar::IoError&) {
      ++refused;
    }
  }
  CHECK(refused == static_cast<int>((good.size() + 6) / 7));
  std::uint64_t state = 12345;
  for (int trial = 0; trial < 2000; ++trial) {
    std::string bad = good;
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    bad[static_cast<std::size_t>(state >> 33) % bad.size()] ^= static_cast<char>(1 + ((state >> 20) & 0x7f));
    try {
      const Checkpoint c = haar::read_torch_checkpoint_bytes(bad, "flip.pt");
      for (const auto& [k, t] : c.tensors) {
        std::vector<char> buf(t.element_size() * static_cast<std::size_t>(t.numel()));
        t.copy_contiguous(buf.data());
      }
    } catch (const haar::IoError&) {
    }
  }
}
