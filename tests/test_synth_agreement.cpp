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

TEST_CASE("complete_attributes gives hand-set attributes a curl size and the synthesiser's rules", "[synth][attributes]") {
  const haar::Head head = haar::load_configured_head({});
  haar::SynthConfig config = haar::read_synth_config(haar::ConfigReader::from_string("", "defaults"));
  config.min_strands = config.max_strands = 4000;
  const haar::Synthesizer synth(head, config);
  using haar::Texture, haar::LengthClass;
  // A straight draw turned curly by hand (as `haar_data sample --texture curly` does) used to keep its
  // curl size of 0 and grow straight.
  std::uint64_t i = 0;
  while (synth.draw_attributes(3, i).texture != Texture::Straight || synth.draw_attributes(3, i).afro) ++i;
  haar::HairAttributes a = synth.draw_attributes(3, i);
  REQUIRE(a.curl_radius == 0.f);
  a.texture = Texture::Curly;
  a.length = LengthClass::Chin;
  const haar::HairAttributes c = synth.complete_attributes(a, 3, i);
  const auto& curly = config.curl[static_cast<std::size_t>(Texture::Curly) - 1];
  CHECK(c.curl_radius >= curly.radius_min);
  CHECK(c.curl_radius <= curly.radius_max);
  CHECK(c == synth.complete_attributes(a, 3, i));  // seeded
  const haar::AttributeMeasurement m = haar::measure_hair(synth.grow(c, 3, i), head, haar::head_landmarks(head));
  INFO("curvature " << m.curvature << " /m, curl radius " << m.curl_radius << " m, periodic " << m.periodic_fraction);
  CHECK(m.attributes.texture == Texture::Curly);
  // Drawn attributes are already complete; a size that fits the texture is kept.
  for (std::uint64_t k = 0; k < 50; ++k) CHECK(synth.complete_attributes(synth.draw_attributes(3, k), 3, k) == synth.draw_attributes(3, k));
  // The rules: a buzz cut is straight without a fringe; kinky coils do not lie flat or hang past the shoulders.
  haar::HairAttributes buzz = c;
  buzz.length = LengthClass::Buzz;
  buzz.bangs = haar::Bangs::Blunt;
  buzz = synth.complete_attributes(buzz, 3, i);
  CHECK(buzz.texture == Texture::Straight);
  CHECK(buzz.curl_radius == 0.f);
  CHECK(buzz.bangs == haar::Bangs::None);
  haar::HairAttributes kinky = c;
  kinky.texture = Texture::Kinky;
  kinky.length = LengthClass::MidBack;
  kinky.volume = haar::Volume::Flat;
  kinky = synth.complete_attributes(kinky, 3, i);
  CHECK(kinky.length == LengthClass::Shoulder);
  CHECK(kinky.volume == haar::Volume::Normal);
  const auto& coil = config.curl[static_cast<std::size_t>(Texture::Kinky) - 1];
  CHECK((kinky.curl_radius >= coil.radius_min && kinky.curl_radius <= coil.radius_max));  // curly's size did not fit
  // An afro flag on a straight, long, fringed draw: coils, voluminous, neck size, no fringe or parting.
  haar::HairAttributes afro = synth.draw_attributes(3, i);
  afro.length = LengthClass::MidBack;
  afro.bangs = haar::Bangs::Curtain;
  afro.parting = haar::Parting::Left;
  afro.afro = true;
  afro = synth.complete_attributes(afro, 3, i);
  CHECK(afro.texture == Texture::Kinky);
  CHECK(afro.curl_radius > 0.f);
  CHECK(afro.volume == haar::Volume::Voluminous);
  CHECK(afro.length == LengthClass::Neck);
  CHECK((afro.bangs == haar::Bangs::None && afro.parting == haar::Parting::None));
}
