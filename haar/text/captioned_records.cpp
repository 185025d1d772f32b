#include "haar/text/captioned_records.h"

#include <string>

#include "haar/data/synth.h"
#include "haar/text/captions.h"

namespace haar {

DatasetRecord synth_record(const Synthesizer& synth, std::int32_t generator, std::uint64_t seed, std::uint64_t item, int captions,
                           double val_fraction, double test_fraction) {
  DatasetRecord r;
  r.kind = RecordKind::Synth;
  r.generator = generator;
  r.seed = seed;
  r.item = item;
  r.attributes = synth.draw_attributes(seed, item);
  r.captions = make_captions(*r.attributes, seed, item, captions);
  r.source = "synth:" + std::to_string(seed) + "/" + std::to_string(item);
  r.split = split_for_key(r.source, val_fraction, test_fraction);
  return r;
}

DatasetRecord augmented_record(const DatasetRecord& parent, std::size_t parent_index, std::int32_t generator, std::uint64_t seed,
                               std::uint64_t variant, const std::optional<HairAttributes>& attributes, int captions) {
  DatasetRecord r;
  r.kind = RecordKind::Augmented;
  r.generator = generator;
  r.parent = static_cast<std::int64_t>(parent_index);
  r.seed = seed;
  r.item = variant;
  r.attributes = attributes;
  r.captions = attributes ? make_captions(*attributes, seed, variant, captions) : parent.captions;
  r.source = "augment:" + std::to_string(parent_index) + "/" + std::to_string(variant);
  r.split = parent.split;
  return r;
}

}  // namespace haar
