#pragma once
// A few small captioned synthetic hairstyles stored with their strands: the last `val` held out. Shared by
// the training tests.
#include <filesystem>

#include "haar/core/config.h"
#include "haar/data/dataset.h"
#include "haar/data/synth.h"
#include "haar/data/synth_config.h"
#include "haar/geometry/head_config.h"
#include "haar/text/captions.h"

namespace haar::testing {

inline std::filesystem::path tiny_dataset(const std::filesystem::path& dir, int count = 4, int strands = 1500, int val = 1) {
  const Head head = load_configured_head({});
  SynthConfig sc = read_synth_config(ConfigReader::from_string("", "defaults"));
  sc.min_strands = sc.max_strands = strands;
  const Synthesizer synth(head, sc);
  DatasetWriter w(dir / "tiny.h5");
  for (int i = 0; i < count; ++i) {
    DatasetRecord r;
    r.attributes = synth.draw_attributes(5, static_cast<std::uint64_t>(i));
    r.captions = make_captions(*r.attributes, 5, static_cast<std::uint64_t>(i), 3);
    r.source = "tiny/" + std::to_string(i);
    r.split = i >= count - val ? Split::Val : Split::Train;
    w.add(r, synth.grow(*r.attributes, 5, i));
  }
  w.commit();
  return dir / "tiny.h5";
}

}  // namespace haar::testing
