#include <catch2/catch.hpp>

#include <set>
#include <sstream>

#include "haar/text/captions.h"

using namespace haar;

namespace {

// Hairstyle k of the full attribute grid (every value of every field), in an order that visits every
// value of each field within a few steps.
HairAttributes grid_attributes(int k) {
  HairAttributes a;
  a.length = all_length_classes()[static_cast<std::size_t>(k % 8)];
  a.texture = all_textures()[static_cast<std::size_t>((k / 8) % 4)];
  a.bangs = all_bangs()[static_cast<std::size_t>((k / 32) % 5)];
  a.parting = all_partings()[static_cast<std::size_t>((k / 160) % 4)];
  a.volume = all_volumes()[static_cast<std::size_t>((k / 640) % 3)];
  a.afro = (k / 1920) % 2 == 1;
  return a;
}
constexpr int kGridSize = 8 * 4 * 5 * 4 * 3 * 2;

bool has_word(const std::string& text, const std::string& word) {
  std::string t;
  for (unsigned char c : text) t += std::isalnum(c) ? static_cast<char>(std::tolower(c)) : ' ';
  std::istringstream in(t);
  for (std::string w; in >> w;)
    if (w == word) return true;
  return false;
}

}  // namespace

TEST_CASE("captions are deterministic, distinct and vary with the index", "[captions]") {
  const HairAttributes a = grid_attributes(1234);
  const auto c1 = make_captions(a, 7, 3, 8);
  CHECK(c1 == make_captions(a, 7, 3, 8));
  CHECK(c1.size() == 8);
  CHECK(std::set<std::string>(c1.begin(), c1.end()).size() == c1.size());
  CHECK(c1 != make_captions(a, 7, 4, 8));
  CHECK(c1 != make_captions(a, 8, 3, 8));
  CHECK(make_heldout_captions(a, 7, 3, 5) == make_heldout_captions(a, 7, 3, 5));
}

TEST_CASE("held-out captions never occur among training captions", "[captions]") {
  std::set<std::string> train, heldout;
  for (int k = 0; k < kGridSize; ++k) {
    const HairAttributes a = grid_attributes(k);
    for (const std::string& c : make_captions(a, 1, static_cast<std::uint64_t>(k), 6)) {
      for (const std::string& w : heldout_marker_words()) {
        INFO(c);
        CHECK_FALSE(has_word(c, w));
      }
      train.insert(c);
    }
    for (const std::string& c : make_heldout_captions(a, 1, static_cast<std::uint64_t>(k), 3)) {
      bool marked = false;
      for (const std::string& w : heldout_marker_words()) marked |= has_word(c, w);
      INFO(c);
      CHECK(marked);
      heldout.insert(c);
    }
  }
  for (const std::string& c : heldout) {
    INFO(c);
    CHECK(train.count(c) == 0);
  }
  CHECK(train.size() > 10000);  // varied, not one template
}

TEST_CASE("every template parses back to what it says", "[captions]") {
  for (CaptionSet set : {CaptionSet::Train, CaptionSet::HeldOut}) {
    for (int t = 0; t < num_caption_templates(set); ++t) {
      int rendered = 0;
      for (int k = 0; k < 60; ++k) {
        const HairAttributes a = grid_attributes((k * 397 + t * 31) % kGridSize);
        Rng rng = make_rng(5, "test", static_cast<std::uint64_t>(k));
        const RenderedCaption r = render_caption_template(a, set, t, rng);
        if (r.text.empty()) continue;
        ++rendered;
        const CaptionAttributes parsed = parse_caption(r.text);
        INFO(r.text);
        CHECK(parsed == r.says);
        const CaptionAgreement g = caption_agreement(parsed, a);
        CHECK(g.mentioned > 0);
        CHECK(g.satisfied == g.mentioned);
      }
      INFO("template " << t);
      CHECK(rendered > 0);
    }
  }
}

TEST_CASE("generated captions agree with their attributes", "[captions]") {
  for (int k = 0; k < kGridSize; k += 7) {
    const HairAttributes a = grid_attributes(k);
    for (const std::string& c : make_captions(a, 2, static_cast<std::uint64_t>(k), 5)) {
      const CaptionAgreement g = caption_agreement(parse_caption(c), a);
      INFO(c);
      CHECK(g.mentioned > 0);
      CHECK(g.satisfied == g.mentioned);
    }
  }
}

TEST_CASE("free text parses to the attributes it names", "[captions]") {
  const auto bit = [](auto v) { return value_bit(v); };
  CaptionAttributes p = parse_caption("long wavy hair with curtain bangs");
  CHECK(p.length == (bit(LengthClass::Armpit) | bit(LengthClass::MidBack)));
  CHECK(p.texture == bit(Texture::Wavy));
  CHECK(p.bangs == bit(Bangs::Curtain));
  CHECK(p.parting == 0);
  CHECK_FALSE(p.afro);

  p = parse_caption("Straight bangs over SHOULDER-LENGTH curly hair, parted on the left.");
  CHECK(p.bangs == bit(Bangs::Blunt));
  CHECK(p.texture == bit(Texture::Curly));
  CHECK(p.length == bit(LengthClass::Shoulder));
  CHECK(p.parting == bit(Parting::Left));

  p = parse_caption("a chin length bob, no bangs, no afro features");
  CHECK(p.length == bit(LengthClass::Chin));
  CHECK(p.bangs == bit(Bangs::None));
  CHECK(p.afro == false);

  p = parse_caption("From back view the hairstyle is shorter than the middle of the neck.");
  CHECK(p.length == (bit(LengthClass::Buzz) | bit(LengthClass::Pixie) | bit(LengthClass::Ear) | bit(LengthClass::Chin)));

  p = parse_caption("big kinky afro with a side part");
  CHECK(p.afro == true);
  CHECK(p.texture == bit(Texture::Kinky));
  CHECK(p.parting == (bit(Parting::Left) | bit(Parting::Right)));

  p = parse_caption("voluminous hair with a fringe");
  CHECK(p.volume == bit(Volume::Voluminous));
  CHECK(p.bangs == (bit(Bangs::Blunt) | bit(Bangs::SideSwept) | bit(Bangs::Curtain) | bit(Bangs::Choppy)));
  CHECK(parse_caption("a nice day") == CaptionAttributes{});

  // Lengths by the body and a bare forehead, as free-form prompts say them (data/prompts/eval_freeform.txt).
  p = parse_caption("hair down to her waist in loose ringlets");
  CHECK(p.length == bit(LengthClass::MidBack));
  CHECK(p.texture == bit(Texture::Curly));
  CHECK(parse_caption("waist-length sleek hair").length == bit(LengthClass::MidBack));
  CHECK(parse_caption("straight hair that falls past her shoulders").length == (bit(LengthClass::Armpit) | bit(LengthClass::MidBack)));
  CHECK(parse_caption("long wavy hair and a bare forehead").bangs == bit(Bangs::None));
}
