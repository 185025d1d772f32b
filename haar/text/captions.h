#pragma once
// Natural-language captions of hairstyle attributes, in the vocabulary of the HAAR paper's VQA questions
// (supplementary "List of prompts": length classes buzz cut … mid-back, short/medium/long, straight/
// wavy/curly/kinky, the bang kinds, parting, afro features), and a parser that reads those attributes back
// out of free text.
//
// Two disjoint phrasing sets: Train captions go into datasets; HeldOut captions use their own templates
// and hair nouns ("hairdo", "mane", "locks", …) that no Train caption contains, so a model evaluated on
// them is tested on phrasings it never saw.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "haar/core/rng.h"
#include "haar/data/attributes.h"

namespace haar {

enum class CaptionSet { Train, HeldOut };

// What a caption says about each attribute, as the set of values it allows: bit k of a mask is enum
// value k ("long" allows armpit and mid-back; "bangs" allows every kind except none). A zero mask means
// the caption does not mention that attribute.
struct CaptionAttributes {
  std::uint32_t length = 0;
  std::uint32_t texture = 0;
  std::uint32_t bangs = 0;
  std::uint32_t parting = 0;
  std::uint32_t volume = 0;
  std::optional<bool> afro;
};

template <class E>
constexpr std::uint32_t value_bit(E v) {
  return 1u << static_cast<unsigned>(v);
}

bool operator==(const CaptionAttributes& a, const CaptionAttributes& b);

// How many attributes a caption mentions, and how many of those allow the hairstyle's value: the
// prompt-following score of a generated hairstyle (with measured attributes) against its prompt.
struct CaptionAgreement {
  int mentioned = 0;
  int satisfied = 0;
};
CaptionAgreement caption_agreement(const CaptionAttributes& said, const HairAttributes& actual);

// `count` captions of `a`, drawn from stream (seed, "captions", index): a mix of short prompt-like
// phrases ("long wavy hair with curtain bangs") and VQA-like sentence answers, each mentioning a random
// subset of the attributes, no two alike (fewer than `count` only if the hairstyle has fewer distinct
// captions). Deterministic.
std::vector<std::string> make_captions(const HairAttributes& a, std::uint64_t seed, std::uint64_t index, int count,
                                       CaptionSet set = CaptionSet::Train);
inline std::vector<std::string> make_heldout_captions(const HairAttributes& a, std::uint64_t seed,
                                                      std::uint64_t index, int count) {
  return make_captions(a, seed, index, count, CaptionSet::HeldOut);
}

// One caption from one template, with what it says; for tests and for inspecting the template set.
// A template may not apply to `a` (it names a style and `a` has none): then the text is empty.
struct RenderedCaption {
  std::string text;
  CaptionAttributes says;
};
int num_caption_templates(CaptionSet set);
RenderedCaption render_caption_template(const HairAttributes& a, CaptionSet set, int template_index, Rng& rng);

// Hair nouns that only HeldOut captions use; every HeldOut caption contains one as a whole word.
const std::vector<std::string>& heldout_marker_words();

// Reads the attributes mentioned in free text (case, punctuation and hyphens ignored): length words,
// coarse lengths and comparatives ("longer than the shoulders"), textures, bang kinds and "no bangs",
// parting, volume, afro, and named styles (a "bob" implies ear or chin length). Longer phrases win over
// the words inside them ("straight bangs" is a bang kind, not a texture). Several mentions of one
// attribute intersect.
CaptionAttributes parse_caption(const std::string& text);

}  // namespace haar
