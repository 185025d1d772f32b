#include "haar/data/dataset.h"

#include <spdlog/spdlog.h>

#include <cmath>
#include <cstdio>
#include <limits>

#include "haar/core/config.h"
#include "haar/core/child_probe.h"
#include "haar/core/error.h"
#include "haar/core/hdf5_file.h"
#include "haar/core/rng.h"
#include "haar/data/augment.h"
#include "haar/geometry/head.h"
#include "haar/geometry/head_config.h"

namespace fs = std::filesystem;

namespace haar {
namespace {

constexpr const char* kFormat = "haar-dataset";
const char* const kKindNames[] = {"stored", "synth", "augmented"};
const char* const kSplitNames[] = {"train", "val", "test"};

H5WriteOptions compressed(std::int64_t chunk_rows = 0) {
  H5WriteOptions o;
  o.compression = 4;
  o.chunk_rows = chunk_rows;
  return o;
}

std::string strands_group(std::size_t record) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "/strands/%06zu", record);
  return buf;
}

template <class E>
std::string joined_names(const std::vector<E>& values) {
  std::string s;
  for (const E v : values) s += (s.empty() ? "" : ",") + to_string(v);
  return s;
}

// A list of strings as UTF-8 bytes plus offsets (n + 1 entries): h5py reads text[off[i]:off[i+1]].
void write_strings(H5File& f, const std::string& prefix, const std::vector<std::string>& strings) {
  std::vector<std::int64_t> offsets{0};
  std::vector<std::uint8_t> text;
  for (const auto& s : strings) {
    text.insert(text.end(), s.begin(), s.end());
    offsets.push_back(static_cast<std::int64_t>(text.size()));
  }
  f.write(prefix + "_offsets", offsets, {static_cast<std::int64_t>(offsets.size())});
  f.write(prefix + "_text", text, {static_cast<std::int64_t>(text.size())}, compressed());
}

std::vector<std::string> read_strings(const H5File& f, const std::string& prefix, std::size_t count) {
  const auto offsets = f.read<std::int64_t>(prefix + "_offsets", {static_cast<std::int64_t>(count + 1)});
  const auto text = f.read<std::uint8_t>(prefix + "_text");
  std::vector<std::string> out;
  for (std::size_t i = 0; i < count; ++i) {
    if (offsets[i] < 0 || offsets[i] > offsets[i + 1] || offsets[i + 1] > static_cast<std::int64_t>(text.size()))
      throw IoError(f.path().string() + ": " + prefix + "_offsets: entry " + std::to_string(i) + " out of range (file corrupt)");
    out.emplace_back(text.begin() + offsets[i], text.begin() + offsets[i + 1]);
  }
  return out;
}

template <class T>
std::vector<T> column(const std::vector<DatasetRecord>& rs, T (*get)(const DatasetRecord&)) {
  std::vector<T> v;
  v.reserve(rs.size());
  for (const auto& r : rs) v.push_back(get(r));
  return v;
}

template <class E>
std::int8_t attr_code(const DatasetRecord& r, E HairAttributes::*field) {
  return r.attributes ? static_cast<std::int8_t>((*r.attributes).*field) : std::int8_t{-1};
}

template <class E>
E checked_enum(const H5File& f, const char* name, std::int8_t v, std::size_t count) {
  if (v < 0 || static_cast<std::size_t>(v) >= count)
    throw IoError(f.path().string() + ": records/" + name + ": value " + std::to_string(v) + " out of range (file corrupt)");
  return static_cast<E>(v);
}

void encode_strands(const Strands& s, int points, const std::string& what, std::vector<float>& roots,
                    std::vector<std::int16_t>& deltas) {
  if (!s.empty() && s.uniform_size() != static_cast<std::size_t>(points))
    throw ShapeError(what + ": strands must all have " + std::to_string(points) + " points; resample them first");
  const std::size_t N = s.num_strands(), P = static_cast<std::size_t>(points);
  roots.resize(3 * N);
  deltas.resize(3 * N * (P - 1));
  for (std::size_t i = 0; i < N; ++i) {
    const auto S = s.strand(i);
    for (int c = 0; c < 3; ++c) {
      roots[3 * i + static_cast<std::size_t>(c)] = S(0, c);
      std::int64_t prev = 0;
      for (std::size_t p = 1; p < P; ++p) {
        const double rel = (static_cast<double>(S(static_cast<Eigen::Index>(p), c)) - S(0, c)) / kDeltaResolution;
        if (!std::isfinite(rel)) throw ShapeError(what + ": strand " + std::to_string(i) + " has a non-finite point");
        const std::int64_t q = std::llround(rel), d = q - prev;
        if (d < std::numeric_limits<std::int16_t>::min() || d > std::numeric_limits<std::int16_t>::max())
          throw ShapeError(what + ": strand " + std::to_string(i) + " has a segment longer than 0.32 m; resample it to more points");
        deltas[(i * (P - 1) + p - 1) * 3 + static_cast<std::size_t>(c)] = static_cast<std::int16_t>(d);
        prev = q;
      }
    }
  }
}

Strands decode_strands(const std::vector<float>& roots, const std::vector<std::int16_t>& deltas, int points) {
  const std::size_t N = roots.size() / 3, P = static_cast<std::size_t>(points);
  std::vector<float> xyz(3 * N * P);
  for (std::size_t i = 0; i < N; ++i)
    for (std::size_t c = 0; c < 3; ++c) {
      std::int64_t q = 0;
      xyz[3 * i * P + c] = roots[3 * i + c];
      for (std::size_t p = 1; p < P; ++p) {
        q += deltas[(i * (P - 1) + p - 1) * 3 + c];
        xyz[3 * (i * P + p) + c] = static_cast<float>(roots[3 * i + c] + q * kDeltaResolution);
      }
    }
  return Strands::from_uniform(std::move(xyz), P);
}

}  // namespace

std::string to_string(RecordKind k) { return kKindNames[static_cast<int>(k)]; }
std::string to_string(Split s) { return kSplitNames[static_cast<int>(s)]; }
Split split_from_string(const std::string& s) {
  for (int i = 0; i < 3; ++i)
    if (s == kSplitNames[i]) return static_cast<Split>(i);
  throw ConfigError("unknown split '" + s + "' (valid: train, val, test)");
}

std::uint64_t strands_hash(const Strands& strands) {
  std::uint64_t h = 0xCBF29CE484222325ull;
  const auto mix = [&h](const void* data, std::size_t bytes) {
    const auto* b = static_cast<const unsigned char*>(data);
    for (std::size_t i = 0; i < bytes; ++i) h = (h ^ b[i]) * 0x100000001B3ull;
  };
  mix(strands.raw_points().data(), strands.raw_points().size() * sizeof(float));
  mix(strands.offsets().data(), strands.offsets().size() * sizeof(std::int64_t));
  return h;
}

Split split_for_key(const std::string& key, double val_fraction, double test_fraction) {
  const double u = static_cast<double>(mix64(hash_purpose(key)) >> 11) * 0x1.0p-53;
  if (u < test_fraction) return Split::Test;
  if (u < test_fraction + val_fraction) return Split::Val;
  return Split::Train;
}

// ---------------------------------------------------------------------------------------------------------
// Writer

DatasetWriter::DatasetWriter(const fs::path& path, int points)
    : path_(path), points_(points), file_(std::make_unique<H5File>(path, H5File::Mode::Create)) {
  if (points < 2) throw ShapeError(path.string() + ": a dataset needs at least 2 points per strand, got " + std::to_string(points));
  file_->create_group("/strands");
  file_->create_group("/latents");  // reserved for per-record latent maps (later issues)
}

DatasetWriter::~DatasetWriter() = default;
DatasetWriter::DatasetWriter(DatasetWriter&&) noexcept = default;

DatasetWriter DatasetWriter::append(const fs::path& path) {
  const Dataset old(path);
  DatasetWriter w(path, old.points());
  for (std::size_t i = 0; i < old.size(); ++i) w.copy_record(old, i, 0);
  return w;
}

std::int32_t DatasetWriter::add_generator(const GeneratorInfo& g) {
  for (std::size_t i = 0; i < generators_.size(); ++i) {
    const auto& o = generators_[i];
    if (o.kind == g.kind && o.config_yaml == g.config_yaml && o.head_obj == g.head_obj && o.head_fingerprint == g.head_fingerprint)
      return static_cast<std::int32_t>(i);
  }
  generators_.push_back(g);
  return static_cast<std::int32_t>(generators_.size() - 1);
}

std::int64_t DatasetWriter::add(DatasetRecord r, const Strands& strands) {
  const std::size_t index = records_.size();
  const std::string what = path_.string() + ": record " + std::to_string(index) + " (" + r.source + ")";
  if (r.kind != RecordKind::Stored && (r.generator < 0 || static_cast<std::size_t>(r.generator) >= generators_.size()))
    throw ShapeError(what + ": generated records need a generator added first");
  if (r.kind == RecordKind::Augmented && (r.parent < 0 || static_cast<std::size_t>(r.parent) >= index))
    throw ShapeError(what + ": an augmented record's parent must be an earlier record");
  r.num_strands = static_cast<std::int64_t>(strands.num_strands());
  if (r.kind == RecordKind::Stored) {
    std::vector<float> roots;
    std::vector<std::int16_t> deltas;
    encode_strands(strands, points_, what, roots, deltas);
    const std::int64_t N = r.num_strands;
    file_->write(strands_group(index) + "/roots", roots, {N, 3}, compressed(4096));
    file_->write(strands_group(index) + "/deltas", deltas, {N, points_ - 1, 3}, compressed(256));
    // Hash what a reader gets back (the 10 µm quantised strands), so it can verify the file.
    r.strand_hash = strands_hash(decode_strands(roots, deltas, points_));
  } else {
    if (!strands.empty() && strands.uniform_size() != static_cast<std::size_t>(points_))
      throw ShapeError(what + ": strands must all have " + std::to_string(points_) + " points");
    r.strand_hash = strands_hash(strands);
  }
  records_.push_back(std::move(r));
  return static_cast<std::int64_t>(index);
}

std::int64_t DatasetWriter::copy_record(const Dataset& source, std::size_t index, std::int64_t parent_offset) {
  DatasetRecord r = source.record(index);
  if (source.points() != points_)
    throw ShapeError(source.path().string() + ": has " + std::to_string(source.points()) + " points per strand, " +
                     path_.string() + " has " + std::to_string(points_));
  if (r.generator >= 0) r.generator = add_generator(source.generators()[static_cast<std::size_t>(r.generator)]);
  if (r.parent >= 0) r.parent += parent_offset;
  const std::size_t out = records_.size();
  if (r.kind == RecordKind::Stored) {
    std::vector<float> roots;
    std::vector<std::int16_t> deltas;
    source.stored_arrays(index, roots, deltas);
    file_->write(strands_group(out) + "/roots", roots, {r.num_strands, 3}, compressed(4096));
    file_->write(strands_group(out) + "/deltas", deltas, {r.num_strands, points_ - 1, 3}, compressed(256));
  }
  records_.push_back(std::move(r));
  return static_cast<std::int64_t>(out);
}

void DatasetWriter::commit() {
  H5File& f = *file_;
  const auto R = static_cast<std::int64_t>(records_.size());
  f.set_attr("/", "format", std::string(kFormat));
  f.set_attr("/", "version", static_cast<std::int64_t>(kDatasetVersion));
  f.set_attr("/", "points", static_cast<std::int64_t>(points_));
  f.set_attr("/", "delta_resolution", kDeltaResolution);
  f.set_attr("/", "num_records", R);

  const auto enum_column = [&](const char* name, auto field, const std::string& names) {
    std::vector<std::int8_t> v;
    for (const auto& r : records_) v.push_back(attr_code(r, field));
    const std::string ds = std::string("/records/") + name;
    f.write(ds, v, {R});
    f.set_attr(ds, "names", names);
  };
  enum_column("length", &HairAttributes::length, joined_names(all_length_classes()));
  enum_column("texture", &HairAttributes::texture, joined_names(all_textures()));
  enum_column("bangs", &HairAttributes::bangs, joined_names(all_bangs()));
  enum_column("parting", &HairAttributes::parting, joined_names(all_partings()));
  enum_column("volume", &HairAttributes::volume, joined_names(all_volumes()));
  f.write("/records/afro", column<std::int8_t>(records_, [](const DatasetRecord& r) {
            return r.attributes ? static_cast<std::int8_t>(r.attributes->afro) : std::int8_t{-1};
          }), {R});
  f.write("/records/curl_radius", column<float>(records_, [](const DatasetRecord& r) {
            return r.attributes ? r.attributes->curl_radius : std::nanf("");
          }), {R});
  f.write("/records/split", column<std::uint8_t>(records_, [](const DatasetRecord& r) { return static_cast<std::uint8_t>(r.split); }), {R});
  f.set_attr("/records/split", "names", std::string("train,val,test"));
  f.write("/records/kind", column<std::uint8_t>(records_, [](const DatasetRecord& r) { return static_cast<std::uint8_t>(r.kind); }), {R});
  f.set_attr("/records/kind", "names", std::string("stored,synth,augmented"));
  f.write("/records/generator", column<std::int32_t>(records_, [](const DatasetRecord& r) { return r.generator; }), {R});
  f.write("/records/seed", column<std::uint64_t>(records_, [](const DatasetRecord& r) { return r.seed; }), {R});
  f.write("/records/item", column<std::uint64_t>(records_, [](const DatasetRecord& r) { return r.item; }), {R});
  f.write("/records/parent", column<std::int64_t>(records_, [](const DatasetRecord& r) { return r.parent; }), {R});
  f.write("/records/num_strands", column<std::int64_t>(records_, [](const DatasetRecord& r) { return r.num_strands; }), {R});
  f.write("/records/strand_hash", column<std::uint64_t>(records_, [](const DatasetRecord& r) { return r.strand_hash; }), {R});
  write_strings(f, "/records/source", column<std::string>(records_, [](const DatasetRecord& r) { return r.source; }));

  std::vector<std::int64_t> caption_start{0};
  std::vector<std::string> captions;
  for (const auto& r : records_) {
    captions.insert(captions.end(), r.captions.begin(), r.captions.end());
    caption_start.push_back(static_cast<std::int64_t>(captions.size()));
  }
  f.write("/records/caption_start", caption_start, {R + 1});
  f.create_group("/captions");
  write_strings(f, "/captions/caption", captions);

  const auto G = static_cast<std::int64_t>(generators_.size());
  f.create_group("/generators");
  std::vector<std::uint8_t> kinds;
  std::vector<std::uint64_t> fingerprints;
  std::vector<std::string> configs, heads;
  for (const auto& g : generators_) {
    kinds.push_back(static_cast<std::uint8_t>(g.kind));
    fingerprints.push_back(g.head_fingerprint);
    configs.push_back(g.config_yaml);
    heads.push_back(g.head_obj);
  }
  f.write("/generators/kind", kinds, {G});
  f.write("/generators/head_fingerprint", fingerprints, {G});
  write_strings(f, "/generators/config", configs);
  write_strings(f, "/generators/head_obj", heads);
  f.commit();
}

// ---------------------------------------------------------------------------------------------------------
// Reader

// libhdf5 1.10.8 crashes on some corrupted files (a use-after-free in H5Aexists: fuzz/findings/hdf5/).
const fs::path& Dataset::probed(const fs::path& path) {
  if (fs::is_regular_file(path)) {
    const auto died = crash_in_child([&] { (void)Dataset(path, Unprobed{}); }, 30.0);
    if (died) throw IoError(path.string() + ": corrupted HDF5 file: the HDF5 library " + *died + " reading its metadata");
  }
  return path;
}

Dataset::Dataset(const fs::path& path) : Dataset(probed(path), Unprobed{}) {}

Dataset::Dataset(const fs::path& path, Unprobed) : path_(path), file_(std::make_unique<H5File>(path, H5File::Mode::Read)) {
  const H5File& f = *file_;
  const std::string where = path.string();
  if (!f.has_attr("/", "format") || f.attr_string("/", "format") != kFormat)
    throw IoError(where + ": not a haar dataset (no format='haar-dataset' attribute); make one with haar_data import or synth");
  const std::int64_t version = f.attr_int("/", "version");
  if (version != kDatasetVersion)
    throw IoError(where + ": dataset version " + std::to_string(version) + ", this build reads version " + std::to_string(kDatasetVersion));
  points_ = static_cast<int>(f.attr_int("/", "points"));
  const std::int64_t R = f.attr_int("/", "num_records");
  if (points_ < 2 || R < 0) throw IoError(where + ": invalid points/num_records attributes (file corrupt)");
  const std::size_t n = static_cast<std::size_t>(R);
  const Shape shape{R};

  const auto G = f.shape("/generators/kind").at(0);
  const auto kinds = f.read<std::uint8_t>("/generators/kind", {G});
  const auto fingerprints = f.read<std::uint64_t>("/generators/head_fingerprint", {G});
  const auto configs = read_strings(f, "/generators/config", static_cast<std::size_t>(G));
  const auto heads = read_strings(f, "/generators/head_obj", static_cast<std::size_t>(G));
  for (std::size_t g = 0; g < static_cast<std::size_t>(G); ++g) {
    if (kinds[g] != static_cast<std::uint8_t>(RecordKind::Synth) && kinds[g] != static_cast<std::uint8_t>(RecordKind::Augmented))
      throw IoError(where + ": generators/kind[" + std::to_string(g) + "] is not synth or augmented (file corrupt)");
    generators_.push_back({static_cast<RecordKind>(kinds[g]), configs[g], heads[g], fingerprints[g]});
  }

  const auto length = f.read<std::int8_t>("/records/length", shape), texture = f.read<std::int8_t>("/records/texture", shape),
             bangs = f.read<std::int8_t>("/records/bangs", shape), parting = f.read<std::int8_t>("/records/parting", shape),
             volume = f.read<std::int8_t>("/records/volume", shape), afro = f.read<std::int8_t>("/records/afro", shape);
  const auto curl = f.read<float>("/records/curl_radius", shape);
  const auto split = f.read<std::uint8_t>("/records/split", shape), kind = f.read<std::uint8_t>("/records/kind", shape);
  const auto generator = f.read<std::int32_t>("/records/generator", shape);
  const auto seed = f.read<std::uint64_t>("/records/seed", shape), item = f.read<std::uint64_t>("/records/item", shape);
  const auto parent = f.read<std::int64_t>("/records/parent", shape), num = f.read<std::int64_t>("/records/num_strands", shape);
  const auto hash = f.read<std::uint64_t>("/records/strand_hash", shape);
  const auto sources = read_strings(f, "/records/source", n);
  const auto caption_start = f.read<std::int64_t>("/records/caption_start", {R + 1});
  const auto captions = read_strings(f, "/captions/caption", static_cast<std::size_t>(caption_start.back() < 0 ? 0 : caption_start.back()));

  records_.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    DatasetRecord& r = records_[i];
    const std::string rec = where + ": record " + std::to_string(i);
    if (length[i] >= 0) {
      HairAttributes a;
      a.length = checked_enum<LengthClass>(f, "length", length[i], all_length_classes().size());
      a.texture = checked_enum<Texture>(f, "texture", texture[i], all_textures().size());
      a.bangs = checked_enum<Bangs>(f, "bangs", bangs[i], all_bangs().size());
      a.parting = checked_enum<Parting>(f, "parting", parting[i], all_partings().size());
      a.volume = checked_enum<Volume>(f, "volume", volume[i], all_volumes().size());
      a.afro = afro[i] > 0;
      a.curl_radius = curl[i];
      r.attributes = a;
    }
    r.split = checked_enum<Split>(f, "split", static_cast<std::int8_t>(split[i]), 3);
    r.kind = checked_enum<RecordKind>(f, "kind", static_cast<std::int8_t>(kind[i]), 3);
    r.generator = generator[i];
    r.seed = seed[i];
    r.item = item[i];
    r.parent = parent[i];
    r.num_strands = num[i];
    r.strand_hash = hash[i];
    r.source = sources[i];
    if (caption_start[i] < 0 || caption_start[i] > caption_start[i + 1] || caption_start[i + 1] > static_cast<std::int64_t>(captions.size()))
      throw IoError(rec + ": caption range out of bounds (file corrupt)");
    r.captions.assign(captions.begin() + caption_start[i], captions.begin() + caption_start[i + 1]);
    const bool generated = r.kind != RecordKind::Stored;
    if (generated && (r.generator < 0 || r.generator >= G || generators_[static_cast<std::size_t>(r.generator)].kind != r.kind))
      throw IoError(rec + ": generator index " + std::to_string(r.generator) + " invalid (file corrupt)");
    if (r.kind == RecordKind::Augmented && (r.parent < 0 || r.parent >= static_cast<std::int64_t>(i)))
      throw IoError(rec + ": parent " + std::to_string(r.parent) + " is not an earlier record (file corrupt)");
  }
}

Dataset::~Dataset() = default;

const DatasetRecord& Dataset::record(std::size_t i) const {
  if (i >= records_.size())
    throw ShapeError(path_.string() + ": record " + std::to_string(i) + " out of range (" + std::to_string(records_.size()) + " records)");
  return records_[i];
}

void Dataset::stored_arrays(std::size_t i, std::vector<float>& roots, std::vector<std::int16_t>& deltas) const {
  const DatasetRecord& r = record(i);
  if (r.kind != RecordKind::Stored) throw ShapeError(path_.string() + ": record " + std::to_string(i) + " has no stored strands");
  const std::lock_guard<std::mutex> lock(mutex_);
  roots = file_->read<float>(strands_group(i) + "/roots", {r.num_strands, 3});
  deltas = file_->read<std::int16_t>(strands_group(i) + "/deltas", {r.num_strands, points_ - 1, 3});
}

const Augmenter& Dataset::augmenter(std::int32_t generator) const {
  const std::lock_guard<std::mutex> lock(mutex_);
  auto& slot = augmenters_[generator];
  if (!slot) {
    const GeneratorInfo& g = generators_[static_cast<std::size_t>(generator)];
    HeadConfig hc;
    hc.obj = g.head_obj;
    const Head head = load_configured_head(hc);
    if (head_fingerprint(head) != g.head_fingerprint)
      throw IoError(path_.string() + ": generator " + std::to_string(generator) + " ran on a different head than '" +
                    (g.head_obj.empty() ? std::string("the default head") : g.head_obj) + "' is now; restore that head file");
    ConfigReader root = ConfigReader::from_string(g.config_yaml, path_.string() + ":generators/config[" + std::to_string(generator) + "]");
    slot = std::make_unique<Augmenter>(head, read_augment_config(root.section("augment")));
  }
  return *slot;
}

Strands Dataset::strands(std::size_t i) const {
  const DatasetRecord& r = record(i);
  Strands s;
  switch (r.kind) {
    case RecordKind::Stored: {
      std::vector<float> roots;
      std::vector<std::int16_t> deltas;
      stored_arrays(i, roots, deltas);
      return decode_strands(roots, deltas, points_);
    }
    case RecordKind::Synth:
      if (!synth_)
        throw ConfigError(path_.string() + ": record " + std::to_string(i) +
                          " is procedural; regenerating it needs the synthesizer (Dataset::set_synth_source)");
      s = synth_(generators_[static_cast<std::size_t>(r.generator)], r);
      break;
    case RecordKind::Augmented: {
      const auto parent = static_cast<std::size_t>(r.parent);
      s = augmenter(r.generator).apply(strands(parent), records_[parent].attributes, r.seed, r.item).strands;
      break;
    }
  }
  if (strands_hash(s) != r.strand_hash)
    spdlog::warn("{}: record {} ({}) regenerated differently from when it was written: the generator or its config changed",
                 path_.string(), i, r.source);
  return s;
}

}  // namespace haar
