#pragma once
// Dataset records of generated hairstyles, captioned: what `haar_data synth` and `haar_data augment`
// store for each hairstyle they make (docs/dataset.md). Captions are drawn from the attributes with the
// record's own seed and index, so a record does not depend on the others or on the thread count.
#include <cstdint>
#include <optional>

#include "haar/data/attributes.h"
#include "haar/data/dataset.h"

namespace haar {

class Synthesizer;

// Hairstyle `item` of `seed` drawn by `synth` under generator `generator`: its attributes, `captions`
// training captions, its source key "synth:<seed>/<item>" and the split that key hashes to.
DatasetRecord synth_record(const Synthesizer& synth, std::int32_t generator, std::uint64_t seed, std::uint64_t item, int captions,
                           double val_fraction, double test_fraction);

// Variant `variant` of record `parent_index` (`parent`), augmented under generator `generator` with
// `seed`: captioned from its new attributes, or keeping the parent's captions when it has none (nothing
// says in words what changed). It stays in the parent's split, so variants never leak across splits.
DatasetRecord augmented_record(const DatasetRecord& parent, std::size_t parent_index, std::int32_t generator, std::uint64_t seed,
                               std::uint64_t variant, const std::optional<HairAttributes>& attributes, int captions);

}  // namespace haar
