// The generator and the attribute measurement agree: measuring a synthetic hairstyle gives back the
// attributes it was generated with, for >= 95 % of hairstyles per attribute.
#include <catch2/catch.hpp>

#include "haar/core/config.h"
#include "haar/data/synth.h"
#include "haar/data/synth_config.h"
#include "haar/eval/attributes.h"
#include "haar/geometry/head_config.h"
#include "haar/geometry/landmarks.h"

TEST_CASE("measured attributes of synthetic hairstyles match their labels", "[synth][attributes]") {
  const haar::Head head = haar::load_configured_head({});
  haar::SynthConfig config = haar::read_synth_config(haar::ConfigReader::from_string("", "defaults"));
  // Fewer strands keep the test quick; the measurement uses statistics over strands, not counts.
  config.min_strands = config.max_strands = 4000;
  const haar::Synthesizer synth(head, config);
  const haar::HeadLandmarks landmarks = haar::head_landmarks(head);
  haar::AgreementTally tally;
  std::string misses;
  constexpr int kCount = 120;
  for (int i = 0; i < kCount; ++i) {
    const haar::HairAttributes drawn = synth.draw_attributes(11, static_cast<std::uint64_t>(i));
    const haar::HairAttributes measured = haar::measure_attributes(synth.grow(drawn, 11, i), head, landmarks);
    const auto a = haar::compare_attributes(drawn, measured);
    tally.add(a);
    const auto note = [&](bool ok, const std::string& what, const std::string& want, const std::string& got) {
      if (!ok) misses += "  #" + std::to_string(i) + " " + what + ": generated " + want + ", measured " + got + "\n";
    };
    note(a.length, "length", haar::to_string(drawn.length), haar::to_string(measured.length));
    note(a.texture, "texture", haar::to_string(drawn.texture), haar::to_string(measured.texture));
    note(a.bangs, "bangs", haar::to_string(drawn.bangs), haar::to_string(measured.bangs));
    note(a.parting, "parting", haar::to_string(drawn.parting), haar::to_string(measured.parting));
    note(a.volume, "volume", haar::to_string(drawn.volume), haar::to_string(measured.volume));
    note(a.afro, "afro", drawn.afro ? "yes" : "no", measured.afro ? "yes" : "no");
  }
  INFO(tally.report() << "\n" << misses);
  CHECK(tally.min_rate() >= 0.95);
  CHECK(static_cast<double>(tally.length_within_one) / kCount >= 0.99);
}
