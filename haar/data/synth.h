#pragma once
// Procedural hairstyle synthesis: attributes drawn from a configured distribution, then grown on a head
// by a chain of small grooming operators (guides -> interpolate -> clump -> curl -> frizz -> trim ->
// shrinkwrap), each in its own haar/data/synth_*.{h,cpp}. Deterministic: hairstyle `index` of `seed`
// is the same bytes whatever else ran before it.
#include <cstdint>
#include <memory>

#include "haar/data/attributes.h"
#include "haar/geometry/strands.h"

namespace haar {

class ConfigReader;
struct Head;

struct SynthConfig;  // defined in haar/data/synth_config.h: strand counts, attribute weights, operator parameters

// Reads (and finishes) the `synth:` section of configs/data/synth.yaml.
SynthConfig read_synth_config(ConfigReader section);

class Synthesizer {
 public:
  Synthesizer(const Head& head, const SynthConfig& config);
  ~Synthesizer();
  Synthesizer(const Synthesizer&) = delete;
  Synthesizer& operator=(const Synthesizer&) = delete;

  // Draws the attributes of hairstyle `index` (every sensible combination has non-zero probability).
  HairAttributes draw_attributes(std::uint64_t seed, std::uint64_t index) const;

  // `attributes` made consistent after some were set by hand (haar_data sample's flags): the rules that
  // draw_attributes applies (an afro is kinky or curly, voluminous, ear to neck size, with no fringe or
  // parting; a buzz cut is straight, with no fringe or parting; kinky coils neither lie flat nor hang past
  // the shoulders), and a curl size for the texture, drawn when the one given does not
  // fit it. Without that, a straight draw given --texture curly keeps its curl size of 0 and grows straight.
  HairAttributes complete_attributes(HairAttributes attributes, std::uint64_t seed, std::uint64_t index) const;

  // Grows hairstyle `index` with the given attributes: strands root first, config.points points each,
  // rooted on the scalp. Thread-safe (const, no shared mutable state).
  Strands grow(const HairAttributes& attributes, std::uint64_t seed, std::uint64_t index) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace haar
