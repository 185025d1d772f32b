#include "haar/text/captions.h"

#include <algorithm>
#include <array>
#include <cctype>

namespace haar {
namespace {

// ---- value sets -------------------------------------------------------------------------------------

template <class E>
constexpr std::uint32_t bits(std::initializer_list<E> values) {
  std::uint32_t m = 0;
  for (E v : values) m |= value_bit(v);
  return m;
}

using L = LengthClass;
// Coarse length words, as the paper's "short, medium or long?" question splits the classes.
constexpr std::uint32_t kShort = bits({L::Buzz, L::Pixie, L::Ear, L::Chin});
constexpr std::uint32_t kMedium = bits({L::Neck, L::Shoulder});
constexpr std::uint32_t kLong = bits({L::Armpit, L::MidBack});
// The comparative questions ("shorter than the shoulders?", "… than the middle of the neck?").
constexpr std::uint32_t kAboveShoulders = kShort | bits({L::Neck});
constexpr std::uint32_t kAboveNeck = kShort;
constexpr std::uint32_t kBelowNeck = bits({L::Shoulder}) | kLong;
constexpr std::uint32_t kAnyBangs = bits({Bangs::Blunt, Bangs::SideSwept, Bangs::Curtain, Bangs::Choppy});
constexpr std::uint32_t kSidePart = bits({Parting::Left, Parting::Right});

enum class Field { Length, Texture, Bangs, Parting, Volume, Afro, None };

// A phrase and the values it allows (0: only the value whose table it is in).
struct Phrase {
  const char* text;
  std::uint32_t mask = 0;
};
using Table = std::vector<std::vector<Phrase>>;  // [enum value] -> synonyms

// ---- vocabulary -------------------------------------------------------------------------------------
// Train and HeldOut share the attribute words (a model should know "curtain bangs" either way) but each
// set adds a few of its own; the frames and nouns are what differ.

const Table& length_adj(CaptionSet s) {
  static const Table train = {
      {{"buzz-cut"}, {"buzzed"}, {"very short buzzed", 0}},
      {{"pixie-length"}, {"pixie-cut"}, {"cropped pixie-length"}},
      {{"ear-length"}, {"short ear-length"}, {"short", kShort}},
      {{"chin-length"}, {"jaw-length"}, {"short", kShort}},
      {{"neck-length"}, {"nape-length"}, {"medium-length", kMedium}},
      {{"shoulder-length"}, {"shoulder-grazing"}, {"medium-length", kMedium}},
      {{"armpit-length"}, {"long", kLong}, {"long armpit-length"}},
      {{"mid-back-length"}, {"very long", kLong}, {"long", kLong}}};
  static const Table heldout = {
      {{"buzzed"}, {"buzz-cut"}},
      {{"pixie-cut"}, {"pixie-length"}},
      {{"earlobe-length"}, {"short", kShort}},
      {{"jawline-length"}, {"chin-length"}},
      {{"neck-length"}, {"medium", kMedium}},
      {{"collarbone-length"}, {"shoulder-length"}},
      {{"armpit-length"}, {"long", kLong}},
      {{"waist-skimming long", kLong}, {"mid-back-length"}}};
  return s == CaptionSet::Train ? train : heldout;
}

const Table& length_pred(CaptionSet s) {
  static const Table train = {
      {{"a buzz cut"}, {"buzzed very short"}, {"clipped into a buzz cut"}, {"shorter than the middle of the neck", kAboveNeck}},
      {{"pixie length"}, {"cut into a short pixie"}, {"shorter than the middle of the neck", kAboveNeck}},
      {{"ear-length"}, {"cut at ear level"}, {"short, ending at the ears"}, {"shorter than the shoulders", kAboveShoulders}},
      {{"chin-length"}, {"cut at the chin"}, {"reaching the chin"}, {"shorter than the middle of the neck", kAboveNeck}},
      {{"neck-length"}, {"reaching the middle of the neck"}, {"shorter than the shoulders", kAboveShoulders},
       {"of medium length", kMedium}},
      {{"shoulder-length"}, {"down to the shoulders"}, {"resting on the shoulders"},
       {"longer than the middle of the neck", kBelowNeck}},
      {{"armpit-length"}, {"long", kLong}, {"longer than the shoulders", kLong}, {"reaching the armpits"}},
      {{"mid-back length"}, {"very long", kLong}, {"reaching the middle of the back"},
       {"longer than the shoulders", kLong}}};
  static const Table heldout = {
      {{"shaved into a buzz cut"}, {"buzzed"}},
      {{"cropped into a pixie"}, {"pixie length"}},
      {{"earlobe-length"}, {"cut at ear level"}},
      {{"jawline-length"}, {"cut at the chin"}},
      {{"grazing the nape"}, {"neck-length"}},
      {{"collarbone-length"}, {"longer than the middle of the neck", kBelowNeck}},
      {{"falling past the shoulders", kLong}, {"armpit-length"}},
      {{"halfway down the back"}, {"mid-back length"}}};
  return s == CaptionSet::Train ? train : heldout;
}

const Table& texture_adj(CaptionSet s) {
  static const Table train = {{{"straight"}, {"poker-straight"}, {"smooth straight"}},
                              {{"wavy"}, {"softly wavy"}, {"loose wavy"}, {"beachy wavy"}},
                              {{"curly"}, {"springy curly"}, {"ringlet-curled"}},
                              {{"kinky"}, {"coily"}, {"kinky-coily"}, {"tightly coiled"}}};
  static const Table heldout = {{{"straight"}, {"pin-straight"}},
                                {{"wavy"}, {"undulating"}},
                                {{"curly"}, {"spiral-curled"}},
                                {{"coily"}, {"zigzag-coiled"}}};
  return s == CaptionSet::Train ? train : heldout;
}

const Table& texture_pred(CaptionSet s) {
  static const Table train = {{{"straight"}, {"straight and smooth"}},
                              {{"wavy"}, {"full of soft waves"}, {"loosely wavy"}},
                              {{"curly"}, {"full of curls"}, {"in defined curls"}},
                              {{"kinky"}, {"coily"}, {"tightly coiled"}, {"kinky and coily"}}};
  static const Table heldout = {{{"pin-straight"}, {"straight"}},
                                {{"undulating"}, {"wavy"}},
                                {{"spiral-curled"}, {"curly"}},
                                {{"zigzag-coiled"}, {"kinky"}}};
  return s == CaptionSet::Train ? train : heldout;
}

const Table& bangs_np(CaptionSet s) {
  static const Table train = {
      {{"no bangs"}, {"no fringe"}},
      {{"blunt bangs"}, {"straight bangs"}, {"a blunt fringe"}, {"straight-cut bangs"}},
      {{"side-swept bangs"}, {"a side-swept fringe"}, {"bangs swept to one side"}},
      {{"curtain bangs"}, {"a curtain fringe"}, {"face-framing curtain bangs"}},
      {{"choppy bangs"}, {"a choppy fringe"}, {"short choppy bangs"}, {"uneven choppy bangs"}}};
  static const Table heldout = {{{"a bare forehead without bangs"}, {"no bangs"}},
                                {{"a heavy blunt fringe"}, {"straight bangs"}},
                                {{"sideswept bangs"}, {"a side-swept fringe"}},
                                {{"curtain-style bangs"}, {"curtain bangs"}},
                                {{"piecey choppy bangs"}, {"choppy bangs"}}};
  return s == CaptionSet::Train ? train : heldout;
}

const Table& parting_np(CaptionSet s) {
  static const Table train = {{{"no visible part"}, {"no parting"}},
                              {{"a left side part"}, {"a part on the left"}, {"a side part on the left"}},
                              {{"a right side part"}, {"a part on the right"}, {"a side part on the right"}},
                              {{"a middle part"}, {"a centre parting"}, {"a center part"}}};
  static const Table heldout = {{{"no discernible parting"}, {"no parting"}},
                                {{"a deep side part on the left"}, {"a left side part"}},
                                {{"a deep side part on the right"}, {"a right side part"}},
                                {{"a central parting"}, {"a middle part"}}};
  return s == CaptionSet::Train ? train : heldout;
}

const Table& parting_pred(CaptionSet s) {
  static const Table train = {{{"not parted"}, {"worn without a visible part"}},
                              {{"parted on the left"}, {"parted on the left side"}},
                              {{"parted on the right"}, {"parted on the right side"}},
                              {{"parted in the middle"}, {"parted in the centre"}, {"center-parted"}}};
  static const Table heldout = {{{"worn with no discernible parting"}},
                                {{"parted to the left"}},
                                {{"parted to the right"}},
                                {{"parted down the middle"}}};
  return s == CaptionSet::Train ? train : heldout;
}

const Table& volume_adj(CaptionSet s) {
  static const Table train = {{{"flat"}, {"sleek"}, {"flat-lying"}},
                              {{"natural-volume"}, {"moderately full"}},
                              {{"voluminous"}, {"full-bodied"}, {"big voluminous"}}};
  static const Table heldout = {{{"sleek"}, {"flat"}}, {{"moderately full"}}, {{"bouncy voluminous"}}};
  return s == CaptionSet::Train ? train : heldout;
}

const Table& volume_pred(CaptionSet s) {
  static const Table train = {{{"flat against the head"}, {"sleek and flat"}},
                              {{"of moderate volume"}, {"natural in volume"}},
                              {{"voluminous"}, {"full of volume"}, {"very full and voluminous"}}};
  static const Table heldout = {{{"lying flat"}}, {{"of moderate volume"}}, {{"bouncy and voluminous"}}};
  return s == CaptionSet::Train ? train : heldout;
}

const std::vector<Phrase>& afro_sentence(CaptionSet s, bool afro) {
  static const std::vector<Phrase> train_yes = {{"There are clear afro features."}, {"It is an afro-textured hairstyle."}};
  static const std::vector<Phrase> train_no = {{"There are no afro features."}, {"It has no afro features."}};
  static const std::vector<Phrase> held_yes = {{"The shape reads as an afro."}};
  static const std::vector<Phrase> held_no = {{"Nothing about it is afro-like."}};
  if (s == CaptionSet::Train) return afro ? train_yes : train_no;
  return afro ? held_yes : held_no;
}

// Named styles (as named_style() spells them) and the lengths they imply.
struct Style {
  const char* name;
  const char* noun;  // how a caption names it
  std::uint32_t length;
  bool afro;
};
const std::vector<Style>& styles() {
  static const std::vector<Style> s = {{"buzz cut", "buzz cut", bits({L::Buzz}), false},
                                       {"pixie cut", "pixie cut", bits({L::Pixie}), false},
                                       {"pixie", "pixie", bits({L::Pixie}), false},
                                       {"bob", "bob", bits({L::Ear, L::Chin}), false},
                                       {"lob", "lob", bits({L::Neck}), false},
                                       {"shag", "shag", bits({L::Ear, L::Chin, L::Neck, L::Shoulder}), false},
                                       {"long layered", "long layered cut", kLong, false},
                                       {"afro", "afro", 0, true}};
  return s;
}

struct Noun {
  const char* text;
  const char* with_article;
  bool plural;
};
const std::vector<Noun>& nouns(CaptionSet s) {
  static const std::vector<Noun> train = {{"hair", "hair", false}, {"hairstyle", "a hairstyle", false},
                                          {"haircut", "a haircut", false}};
  static const std::vector<Noun> heldout = {{"hairdo", "a hairdo", false}, {"mane", "a mane", false},
                                            {"locks", "locks", true}, {"tresses", "tresses", true},
                                            {"coiffure", "a coiffure", false}};
  return s == CaptionSet::Train ? train : heldout;
}

// ---- templates --------------------------------------------------------------------------------------
// Slots: {length_adj} {length_pred} {texture_adj} {texture_pred} {bangs} {parting_np} {parting_pred}
// {volume_adj} {volume_pred} {afro} {style} {a_style} {noun} {a_noun} {is} {has}; a_* add the article.
// Sentence templates end in '.', and make_captions strings several into one VQA-like answer.

const std::vector<std::string>& templates(CaptionSet s) {
  static const std::vector<std::string> train = {
      "{length_adj} {texture_adj} {noun}",
      "{texture_adj} {noun} with {bangs}",
      "{length_adj} {noun} with {bangs}",
      "{length_adj} {texture_adj} {noun} with {bangs} and {parting_np}",
      "{volume_adj} {texture_adj} {noun}",
      "{style}",
      "{texture_adj} {style}",
      "{length_adj} {noun}, {parting_pred}",
      "{volume_adj} {length_adj} {texture_adj} {noun} with {bangs}",
      "{noun} that is {length_pred} and {texture_pred}",
      "{texture_adj} {noun}, {length_pred}, with {bangs}",
      "{a_style} with {bangs}",
      "The {noun} {is} {length_pred}.",
      "The {noun} {is} {texture_pred}.",
      "The hairstyle has {bangs}.",
      "The {noun} {is} {parting_pred}.",
      "The hairstyle is {volume_pred}.",
      "{afro}",
      "It is {a_style}.",
      "Relative to the body, the {noun} {is} {length_pred}.",
      "The texture of the {noun} is {texture_pred}.",
      "The hairstyle is {length_adj} and {texture_pred}, with {bangs}.",
      "It looks like {a_style}, {parting_pred}.",
      "In terms of length the {noun} {is} {length_pred}.",
      "The hairstyle has {bangs} and {parting_np}.",
  };
  static const std::vector<std::string> heldout = {
      "{length_adj} {texture_adj} {noun} featuring {bangs}",
      "{a_noun} with {bangs} and {parting_np}",
      "{texture_adj} {noun}, {length_pred}",
      "{volume_adj} {noun} styled as {a_style}",
      "Imagine {a_noun} that {is} {length_pred} and {texture_pred}.",
      "My {noun} {is} {texture_pred} and {parting_pred}.",
      "Picture {a_noun}: {length_adj}, {volume_adj}, with {bangs}.",
      "Their {noun} {is} {length_pred}.",
      "Their {noun} {has} {bangs}.",
      "A look with {texture_adj} {noun}. {afro}",
      "{a_noun} cut like {a_style}",
  };
  return s == CaptionSet::Train ? train : heldout;
}

// Sentence templates only, i.e. the ones a VQA answer is strung together from.
bool is_sentence(const std::string& t) { return !t.empty() && t.back() == '.'; }

template <class T>
const T& pick(const std::vector<T>& v, Rng& rng) {
  return v[std::uniform_int_distribution<std::size_t>(0, v.size() - 1)(rng)];
}

void merge(std::uint32_t& into, std::uint32_t mask) {
  // Truthful mentions always overlap; on a contradiction (free text) keep both rather than nothing.
  into = (into & mask) ? (into & mask) : (into | mask);
}

void merge(CaptionAttributes& into, Field f, std::uint32_t mask, bool flag) {
  switch (f) {
    case Field::Length: merge(into.length, mask); break;
    case Field::Texture: merge(into.texture, mask); break;
    case Field::Bangs: merge(into.bangs, mask); break;
    case Field::Parting: merge(into.parting, mask); break;
    case Field::Volume: merge(into.volume, mask); break;
    case Field::Afro: into.afro = flag; break;
    case Field::None: break;
  }
}

template <class E>
std::string phrase_from(const Table& table, E value, Field f, CaptionAttributes& says, Rng& rng) {
  const Phrase& p = pick(table[static_cast<std::size_t>(value)], rng);
  merge(says, f, p.mask ? p.mask : value_bit(value), false);
  return p.text;
}

const Style* find_style(const std::string& name) {
  for (const Style& s : styles())
    if (name == s.name) return &s;
  return nullptr;
}

std::string with_article(const std::string& w) {
  return (std::string("aeiou").find(w[0]) != std::string::npos ? "an " : "a ") + w;
}

// Fills one slot; returns false when the hairstyle has nothing for it (no named style).
bool fill_slot(const std::string& slot, const HairAttributes& a, CaptionSet s, const Noun& noun,
               CaptionAttributes& says, Rng& rng, std::string& out) {
  if (slot == "length_adj") out = phrase_from(length_adj(s), a.length, Field::Length, says, rng);
  else if (slot == "length_pred") out = phrase_from(length_pred(s), a.length, Field::Length, says, rng);
  else if (slot == "texture_adj") out = phrase_from(texture_adj(s), a.texture, Field::Texture, says, rng);
  else if (slot == "texture_pred") out = phrase_from(texture_pred(s), a.texture, Field::Texture, says, rng);
  else if (slot == "bangs") out = phrase_from(bangs_np(s), a.bangs, Field::Bangs, says, rng);
  else if (slot == "parting_np") out = phrase_from(parting_np(s), a.parting, Field::Parting, says, rng);
  else if (slot == "parting_pred") out = phrase_from(parting_pred(s), a.parting, Field::Parting, says, rng);
  else if (slot == "volume_adj") out = phrase_from(volume_adj(s), a.volume, Field::Volume, says, rng);
  else if (slot == "volume_pred") out = phrase_from(volume_pred(s), a.volume, Field::Volume, says, rng);
  else if (slot == "afro") {
    out = pick(afro_sentence(s, a.afro), rng).text;
    says.afro = a.afro;
  } else if (slot == "style" || slot == "a_style") {
    const Style* style = find_style(named_style(a));
    if (!style) return false;
    out = slot == "style" ? style->noun : with_article(style->noun);
    if (style->length) merge(says.length, style->length);
    if (style->afro) says.afro = true;
  } else if (slot == "noun") out = noun.text;
  else if (slot == "a_noun") out = noun.with_article;
  else if (slot == "is") out = noun.plural ? "are" : "is";
  else if (slot == "has") out = noun.plural ? "have" : "has";
  return true;
}

RenderedCaption render(const std::string& tmpl, const HairAttributes& a, CaptionSet s, const Noun& noun, Rng& rng) {
  RenderedCaption r;
  std::size_t pos = 0;
  while (pos < tmpl.size()) {
    const std::size_t open = tmpl.find('{', pos);
    if (open == std::string::npos) {
      r.text += tmpl.substr(pos);
      break;
    }
    const std::size_t close = tmpl.find('}', open);
    r.text += tmpl.substr(pos, open - pos);
    std::string filled;
    if (!fill_slot(tmpl.substr(open + 1, close - open - 1), a, s, noun, r.says, rng, filled)) return {};
    r.text += filled;
    pos = close + 1;
  }
  if (is_sentence(tmpl)) r.text[0] = static_cast<char>(std::toupper(static_cast<unsigned char>(r.text[0])));
  return r;
}

// A VQA-like answer: 1–4 sentence templates, optionally with the "From frontal/back view" prefix that
// the authors' annotation pipeline puts on every answer (reference §8.2).
std::string sentence_answer(const HairAttributes& a, CaptionSet s, Rng& rng) {
  const auto& all = templates(s);
  std::vector<int> sentences;
  for (int i = 0; i < static_cast<int>(all.size()); ++i)
    if (is_sentence(all[static_cast<std::size_t>(i)])) sentences.push_back(i);
  std::shuffle(sentences.begin(), sentences.end(), rng);
  const int want = std::uniform_int_distribution<int>(1, 4)(rng);
  const Noun& noun = pick(nouns(s), rng);
  std::string text;
  int used = 0;
  for (int t : sentences) {
    if (used == want) break;
    const RenderedCaption part = render(all[static_cast<std::size_t>(t)], a, s, noun, rng);
    if (part.text.empty()) continue;
    text += (used++ ? " " : "") + part.text;
  }
  if (std::uniform_int_distribution<int>(0, 2)(rng) == 0) {
    text[0] = static_cast<char>(std::tolower(static_cast<unsigned char>(text[0])));
    text = (std::uniform_int_distribution<int>(0, 1)(rng) ? "From frontal view " : "From back view ") + text;
  }
  return text;
}

// ---- parser -----------------------------------------------------------------------------------------

// Lower case, every non-alphanumeric as a space, single spaces, one space at each end: phrases then
// match as " phrase " on whole words, and "side-swept" equals "side swept".
std::string normalise(const std::string& text) {
  std::string out = " ";
  for (unsigned char c : text) {
    const char n = std::isalnum(c) ? static_cast<char>(std::tolower(c)) : ' ';
    if (n != ' ' || out.back() != ' ') out += n;
  }
  if (out.back() != ' ') out += ' ';
  return out;
}

struct Pattern {
  std::string phrase;  // normalised, with the surrounding spaces
  Field field;
  std::uint32_t mask;
  bool flag;  // the afro value
};

void add_table(std::vector<Pattern>& out, const Table& table, Field f) {
  for (std::size_t v = 0; v < table.size(); ++v)
    for (const Phrase& p : table[v]) out.push_back({normalise(p.text), f, p.mask ? p.mask : 1u << v, false});
}

// Every phrase the generator can emit plus free-text variants, longest first so that a phrase is
// consumed before the words inside it.
const std::vector<Pattern>& patterns() {
  static const std::vector<Pattern> all = [] {
    std::vector<Pattern> p;
    for (CaptionSet s : {CaptionSet::Train, CaptionSet::HeldOut}) {
      add_table(p, length_adj(s), Field::Length);
      add_table(p, length_pred(s), Field::Length);
      add_table(p, texture_adj(s), Field::Texture);
      add_table(p, texture_pred(s), Field::Texture);
      add_table(p, bangs_np(s), Field::Bangs);
      add_table(p, parting_np(s), Field::Parting);
      add_table(p, parting_pred(s), Field::Parting);
      add_table(p, volume_adj(s), Field::Volume);
      add_table(p, volume_pred(s), Field::Volume);
      for (bool afro : {false, true})
        for (const Phrase& ph : afro_sentence(s, afro)) p.push_back({normalise(ph.text), Field::Afro, 0, afro});
    }
    for (const Style& st : styles()) {
      if (st.length) p.push_back({normalise(st.name), Field::Length, st.length, false});
      if (st.afro) p.push_back({normalise(st.name), Field::Afro, 0, true});
    }
    const auto add = [&](const char* text, Field f, std::uint32_t mask, bool flag = false) {
      p.push_back({normalise(text), f, mask, flag});
    };
    for (const char* t : {"short", "very short", "cropped"}) add(t, Field::Length, kShort);
    for (const char* t : {"medium", "medium length", "mid length"}) add(t, Field::Length, kMedium);
    for (const char* t : {"long", "long length"}) add(t, Field::Length, kLong);
    add("buzz", Field::Length, bits({L::Buzz}));
    add("ear length", Field::Length, bits({L::Ear}));
    add("mid back", Field::Length, bits({L::MidBack}));
    add("middle of the back", Field::Length, bits({L::MidBack}));
    add("shoulders", Field::Length, bits({L::Shoulder}));
    add("shoulder", Field::Length, bits({L::Shoulder}));
    add("armpit", Field::Length, bits({L::Armpit}));
    // How people name lengths by the body (free-form prompts, data/prompts/eval_freeform.txt).
    for (const char* t : {"waist", "waist length", "down to the waist", "down to her waist", "down to his waist"})
      add(t, Field::Length, bits({L::MidBack}));
    for (const char* t : {"past the shoulders", "past her shoulders", "past his shoulders", "below the shoulders"})
      add(t, Field::Length, kLong);
    add("shorter than the shoulder", Field::Length, kAboveShoulders);
    add("longer than the shoulder", Field::Length, kLong);
    add("shorter than the middle of the neck", Field::Length, kAboveNeck);
    add("longer than the middle of the neck", Field::Length, kBelowNeck);
    add("straight", Field::Texture, value_bit(Texture::Straight));
    for (const char* t : {"waves", "wave", "wavy"}) add(t, Field::Texture, value_bit(Texture::Wavy));
    for (const char* t : {"curls", "curl", "curly", "ringlets"}) add(t, Field::Texture, value_bit(Texture::Curly));
    for (const char* t : {"kinky", "coils", "coily", "coiled", "tight coils", "kinky curls"})
      add(t, Field::Texture, value_bit(Texture::Kinky));
    for (const char* t : {"bangs", "bang", "fringe"}) add(t, Field::Bangs, kAnyBangs);
    for (const char* t : {"no bang", "without bangs", "without a fringe", "without fringe", "bare forehead"})
      add(t, Field::Bangs, value_bit(Bangs::None));
    for (const char* t : {"blunt bang", "straight bang", "blunt cut bangs"}) add(t, Field::Bangs, value_bit(Bangs::Blunt));
    for (const char* t : {"side swept bang", "swept bangs", "side bangs", "asymmetrical bangs"})
      add(t, Field::Bangs, value_bit(Bangs::SideSwept));
    for (const char* t : {"curtain bang"}) add(t, Field::Bangs, value_bit(Bangs::Curtain));
    for (const char* t : {"choppy bang", "short bangs", "short bang", "short fringe"})
      add(t, Field::Bangs, value_bit(Bangs::Choppy));
    for (const char* t : {"no part", "unparted", "no visible parting", "without a part", "without a parting"})
      add(t, Field::Parting, value_bit(Parting::None));
    for (const char* t : {"side part", "side parting", "side parted"}) add(t, Field::Parting, kSidePart);
    for (const char* t : {"left part", "left parting", "parting on the left", "part on the left side"})
      add(t, Field::Parting, value_bit(Parting::Left));
    for (const char* t : {"right part", "right parting", "parting on the right", "part on the right side"})
      add(t, Field::Parting, value_bit(Parting::Right));
    for (const char* t : {"centre part", "center part", "middle parting", "center parting", "parted in the center",
                          "central part", "centre parted", "middle parted"})
      add(t, Field::Parting, value_bit(Parting::Centre));
    for (const char* t : {"no afro", "no afro features", "not afro"}) add(t, Field::Afro, 0, false);
    for (const char* t : {"afro", "afro features", "afro textured"}) add(t, Field::Afro, 0, true);
    for (const char* t : {"flat", "low volume"}) add(t, Field::Volume, value_bit(Volume::Flat));
    for (const char* t : {"normal volume", "medium volume", "natural volume"}) add(t, Field::Volume, value_bit(Volume::Normal));
    for (const char* t : {"volume", "lots of volume", "high volume", "voluminous", "full bodied"})
      add(t, Field::Volume, value_bit(Volume::Voluminous));
    // Duplicates (a phrase in several tables with the same meaning) would only merge with themselves.
    std::stable_sort(p.begin(), p.end(), [](const Pattern& a, const Pattern& b) { return a.phrase.size() > b.phrase.size(); });
    return p;
  }();
  return all;
}

}  // namespace

bool operator==(const CaptionAttributes& a, const CaptionAttributes& b) {
  return a.length == b.length && a.texture == b.texture && a.bangs == b.bangs && a.parting == b.parting &&
         a.volume == b.volume && a.afro == b.afro;
}

CaptionAgreement caption_agreement(const CaptionAttributes& said, const HairAttributes& actual) {
  CaptionAgreement g;
  const auto check = [&](std::uint32_t mask, std::uint32_t bit) {
    if (!mask) return;
    ++g.mentioned;
    g.satisfied += (mask & bit) != 0;
  };
  check(said.length, value_bit(actual.length));
  check(said.texture, value_bit(actual.texture));
  check(said.bangs, value_bit(actual.bangs));
  check(said.parting, value_bit(actual.parting));
  check(said.volume, value_bit(actual.volume));
  if (said.afro) {
    ++g.mentioned;
    g.satisfied += *said.afro == actual.afro;
  }
  return g;
}

int num_caption_templates(CaptionSet set) { return static_cast<int>(templates(set).size()); }

RenderedCaption render_caption_template(const HairAttributes& a, CaptionSet set, int template_index, Rng& rng) {
  const Noun& noun = pick(nouns(set), rng);
  return render(templates(set).at(static_cast<std::size_t>(template_index)), a, set, noun, rng);
}

std::vector<std::string> make_captions(const HairAttributes& a, std::uint64_t seed, std::uint64_t index, int count,
                                       CaptionSet set) {
  Rng rng = make_rng(seed, set == CaptionSet::Train ? "captions" : "captions/heldout", index);
  const auto& all = templates(set);
  std::vector<int> phrases;
  for (int i = 0; i < static_cast<int>(all.size()); ++i)
    if (!is_sentence(all[static_cast<std::size_t>(i)])) phrases.push_back(i);
  std::vector<std::string> out;
  // Bounded, so a count beyond the distinct captions a hairstyle has returns fewer instead of hanging.
  for (int attempt = 0; static_cast<int>(out.size()) < count && attempt < 50 * count; ++attempt) {
    std::string text;
    if (std::uniform_int_distribution<int>(0, 1)(rng)) {
      text = render_caption_template(a, set, pick(phrases, rng), rng).text;
    } else {
      text = sentence_answer(a, set, rng);
    }
    // Duplicates add nothing to training; a hairstyle has far more distinct captions than are asked for.
    if (!text.empty() && std::find(out.begin(), out.end(), text) == out.end()) out.push_back(text);
  }
  return out;
}

const std::vector<std::string>& heldout_marker_words() {
  static const std::vector<std::string> words = [] {
    std::vector<std::string> w;
    for (const Noun& n : nouns(CaptionSet::HeldOut)) w.push_back(n.text);
    return w;
  }();
  return words;
}

CaptionAttributes parse_caption(const std::string& text) {
  std::string t = normalise(text);
  CaptionAttributes says;
  for (const Pattern& p : patterns()) {
    for (std::size_t pos = t.find(p.phrase); pos != std::string::npos; pos = t.find(p.phrase)) {
      merge(says, p.field, p.mask, p.flag);
      // A barrier word keeps the words on either side from joining into a new phrase.
      t.replace(pos, p.phrase.size(), " | ");
    }
  }
  return says;
}

}  // namespace haar
