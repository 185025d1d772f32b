#pragma once
// The hairstyle dataset: one HDF5 layout (docs/dataset.md) for imported, procedural and augmented
// hairstyles, with attributes, captions, source and split per record.
//
// Strands are stored only where they cannot be recomputed: imported hairstyles keep theirs (float32
// roots + int16 point-to-point deltas at 10 µm, deflate), procedural and augmented ones keep the
// recipe (generator config, seed, item, parent) and a hash of the strands they produced, and are
// regenerated on demand, since synthesis and augmentation are deterministic. That keeps a 2,000-hairstyle
// synthetic set in kilobytes instead of ~14 GB (docs/dataset.md has the measurements).
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "haar/data/attributes.h"
#include "haar/geometry/strands.h"

namespace haar {

class H5File;
class Augmenter;

inline constexpr int kDatasetVersion = 1;
inline constexpr double kDeltaResolution = 1e-5;  // metres per int16 step of stored strand deltas

enum class RecordKind : std::uint8_t { Stored, Synth, Augmented };
enum class Split : std::uint8_t { Train, Val, Test };
std::string to_string(RecordKind k);
std::string to_string(Split s);
Split split_from_string(const std::string& s);

// How generated records are made again: the resolved config (YAML) of the run and the head it ran on.
struct GeneratorInfo {
  RecordKind kind = RecordKind::Synth;  // Synth or Augmented
  std::string config_yaml;
  std::string head_obj;                 // "" = the shipped default head
  std::uint64_t head_fingerprint = 0;
};

struct DatasetRecord {
  std::optional<HairAttributes> attributes;  // absent for unlabelled (imported) hairstyles
  std::vector<std::string> captions;
  std::string source;  // file path, "synth:<seed>/<index>", "augment:<parent>/<variant>"
  Split split = Split::Train;
  RecordKind kind = RecordKind::Stored;
  std::int32_t generator = -1;  // Synth / Augmented: index into Dataset::generators()
  std::uint64_t seed = 0;       // Synth: run seed; Augmented: the augmentation seed
  std::uint64_t item = 0;       // Synth: hairstyle index; Augmented: variant
  std::int64_t parent = -1;     // Augmented: record the variant was made from
  std::int64_t num_strands = 0;
  std::uint64_t strand_hash = 0;  // strands_hash() of the strands as written
};

// 64-bit FNV-1a over the point and offset bytes, to detect a generator that no longer reproduces a file.
std::uint64_t strands_hash(const Strands& strands);

// Split of an item by a stable hash of its key, so re-imports and appends keep their splits.
Split split_for_key(const std::string& key, double val_fraction, double test_fraction);

class Dataset;

// Writes a dataset file. Nothing is visible at `path` before commit(); then it appears (or replaces the
// old file) by one rename. Appending copies the existing file's records into the new file first, so a
// crash during an append leaves the old file intact (cost: one pass over the stored strands).
class DatasetWriter {
 public:
  DatasetWriter(const std::filesystem::path& path, int points = 100);
  // Opens `path` for appending: its records, generators and strands come first in the rewritten file.
  static DatasetWriter append(const std::filesystem::path& path);
  ~DatasetWriter();
  DatasetWriter(DatasetWriter&&) noexcept;

  // Returns the index of an identical generator already present, else adds it.
  std::int32_t add_generator(const GeneratorInfo& g);
  // Adds one record; `strands` are what the record stands for (stored for RecordKind::Stored, hashed
  // and counted for generated ones). Returns the record index. Strands must be uniform with points().
  std::int64_t add(DatasetRecord record, const Strands& strands);
  // Copies record `index` of `source` (its strands' bytes for stored ones), remapping its generator and
  // shifting its parent by `parent_offset`. Returns the new index.
  std::int64_t copy_record(const Dataset& source, std::size_t index, std::int64_t parent_offset);

  std::size_t size() const { return records_.size(); }
  int points() const { return points_; }
  void commit();

 private:
  std::filesystem::path path_;
  int points_;
  std::unique_ptr<H5File> file_;
  std::vector<DatasetRecord> records_;
  std::vector<GeneratorInfo> generators_;
};

// Read access by record index. Stored strands are read from the file; generated ones are rebuilt:
// augmented records by haar/data/augment from their parent, synthetic ones by the synth source set with
// set_synth_source (haar_data wires the Synthesizer). Rebuilt strands whose hash differs from the
// recorded one log a warning (the generator changed since the file was written).
class Dataset {
 public:
  using SynthSource = std::function<Strands(const GeneratorInfo&, const DatasetRecord&)>;

  // Reads the metadata first in a child process (core/child_probe.h): a file that crashes libhdf5 is an
  // IoError naming it, not a crash of the tool.
  explicit Dataset(const std::filesystem::path& path);
  ~Dataset();

  std::size_t size() const { return records_.size(); }
  int points() const { return points_; }
  const DatasetRecord& record(std::size_t i) const;
  const std::vector<DatasetRecord>& records() const { return records_; }
  const std::vector<GeneratorInfo>& generators() const { return generators_; }
  const std::filesystem::path& path() const { return path_; }

  void set_synth_source(SynthSource source) { synth_ = std::move(source); }
  // Thread-safe for stored and augmented records; synthetic ones as far as the synth source is.
  Strands strands(std::size_t i) const;

  // Raw stored arrays of a Stored record (float32 roots [N,3], int16 deltas [N,P-1,3]), for copying.
  void stored_arrays(std::size_t i, std::vector<float>& roots, std::vector<std::int16_t>& deltas) const;

 private:
  const Augmenter& augmenter(std::int32_t generator) const;

  std::filesystem::path path_;
  struct Unprobed {};
  Dataset(const std::filesystem::path& path, Unprobed);
  // `path`, once its metadata was read in a child process that survived.
  static const std::filesystem::path& probed(const std::filesystem::path& path);
  std::unique_ptr<H5File> file_;
  int points_ = 0;
  std::vector<DatasetRecord> records_;
  std::vector<GeneratorInfo> generators_;
  SynthSource synth_;
  mutable std::mutex mutex_;  // guards file_ reads (HDF5 is not thread-safe) and the augmenter cache
  mutable std::map<std::int32_t, std::unique_ptr<Augmenter>> augmenters_;
};

}  // namespace haar
