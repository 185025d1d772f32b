// Same inputs, same bytes: dataset files carry no timestamps or other run-dependent state.
#include <catch2/catch.hpp>

#include "haar/core/config.h"
#include "haar/data/dataset.h"
#include "haar/data/synth.h"
#include "haar/data/synth_config.h"
#include "haar/geometry/head_config.h"
#include "test_util.h"

TEST_CASE("a dataset written twice from the same seed is byte-identical", "[dataset][synth]") {
  const haar::Head head = haar::load_configured_head({});
  haar::SynthConfig sc = haar::read_synth_config(haar::ConfigReader::from_string("", "defaults"));
  sc.min_strands = sc.max_strands = 500;
  const haar::Synthesizer synth(head, sc);
  const auto dir = haar::testing::test_dir("determinism");
  for (const char* name : {"a.h5", "b.h5"}) {
    haar::DatasetWriter w(dir / name);
    for (int i = 0; i < 3; ++i) {
      haar::DatasetRecord r;
      r.attributes = synth.draw_attributes(9, static_cast<std::uint64_t>(i));
      r.source = "synth:9/" + std::to_string(i);
      w.add(r, synth.grow(*r.attributes, 9, i));
    }
    w.commit();
  }
  CHECK(haar::testing::read_text(dir / "a.h5") == haar::testing::read_text(dir / "b.h5"));
}
