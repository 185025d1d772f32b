#pragma once
// Wiring of the procedural synthesiser into datasets: the generator record a synth run stores, and the
// source that regenerates its hairstyles when a dataset is read.
#include <string>

#include "haar/data/dataset.h"

namespace haar {

struct Head;

// The generator entry of a synth run: its resolved config (`synth:` section, YAML) and head.
GeneratorInfo synth_generator_info(const std::string& resolved_config_yaml, const std::string& head_obj, const Head& head);

// Regenerates Synth records with the Synthesizer their generator describes (one per generator, built
// on first use; thread-safe). Throws IoError when the head no longer matches the stored fingerprint.
Dataset::SynthSource make_synth_source(const std::filesystem::path& dataset_path);

}  // namespace haar
