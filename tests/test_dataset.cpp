#include <catch2/catch.hpp>
#include <unistd.h>

#include <csignal>
#include <filesystem>

#include "haar/core/child_probe.h"
#include "haar/core/error.h"
#include "haar/core/hdf5_file.h"
#include "haar/data/augment.h"
#include "haar/data/dataset.h"
#include "haar/geometry/head.h"
#include "haar/geometry/head_config.h"
#include "test_util.h"

using namespace haar;

namespace {

Strands wavy(int n, int P, float phase) {
  Strands s;
  for (int i = 0; i < n; ++i) {
    RowMatrix3f pts(P, 3);
    for (int p = 0; p < P; ++p) {
      const float t = static_cast<float>(p) / static_cast<float>(P - 1);
      pts.row(p) << 0.01f * static_cast<float>(i) + 0.01f * std::sin(9 * t + phase), 1.85f - 0.3f * t, 0.02f * t;
    }
    s.add_strand(pts);
  }
  return s;
}

DatasetRecord labelled(const std::string& source, LengthClass l, Split split) {
  DatasetRecord r;
  HairAttributes a;
  a.length = l;
  a.texture = Texture::Wavy;
  a.curl_radius = 0.01f;
  a.bangs = Bangs::SideSwept;
  r.attributes = a;
  r.captions = {"wavy " + to_string(l) + " hair", "side-swept bangs"};
  r.source = source;
  r.split = split;
  return r;
}

float max_error(const Strands& a, const Strands& b) {
  REQUIRE(a.num_points() == b.num_points());
  return (a.all_points() - b.all_points()).cwiseAbs().maxCoeff();
}

}  // namespace

TEST_CASE("dataset round-trips records and stored strands", "[dataset]") {
  const auto dir = test_dir("dataset_roundtrip");
  const Strands s0 = wavy(30, 100, 0.f), s1 = wavy(12, 100, 1.f);
  {
    DatasetWriter w(dir / "d.h5");
    w.add(labelled("a.data", LengthClass::Chin, Split::Train), s0);
    DatasetRecord unl;
    unl.source = "b.hair";
    unl.split = Split::Test;
    w.add(unl, s1);
    CHECK(!std::filesystem::exists(dir / "d.h5"));  // nothing visible before commit
    w.commit();
  }
  const Dataset d(dir / "d.h5");
  REQUIRE(d.size() == 2);
  CHECK(d.points() == 100);
  const DatasetRecord& r = d.record(0);
  REQUIRE(r.attributes);
  CHECK(*r.attributes == *labelled("", LengthClass::Chin, Split::Train).attributes);
  CHECK(r.captions == std::vector<std::string>{"wavy chin hair", "side-swept bangs"});
  CHECK(r.source == "a.data");
  CHECK(r.split == Split::Train);
  CHECK(r.num_strands == 30);
  CHECK(!d.record(1).attributes);
  CHECK(d.record(1).captions.empty());
  CHECK(d.record(1).split == Split::Test);
  CHECK(max_error(d.strands(0), s0) <= 0.5e-5f + 1e-6f);  // 10 µm quantisation
  CHECK(max_error(d.strands(1), s1) <= 0.5e-5f + 1e-6f);
  CHECK(strands_hash(d.strands(0)) == r.strand_hash);
  CHECK_THROWS_AS(d.record(2), ShapeError);

  H5File f(dir / "d.h5", H5File::Mode::Read);  // the layout docs/dataset.md promises to Python
  CHECK(f.attr_string("/records/length", "names").rfind("buzz,pixie,ear", 0) == 0);
  CHECK(f.read<std::int8_t>("/records/length") == std::vector<std::int8_t>{3, -1});
  CHECK(f.shape("/strands/000000/deltas") == Shape{30, 99, 3});
  CHECK(f.has("/latents"));
}

TEST_CASE("dataset append keeps the old records and adds new ones", "[dataset]") {
  const auto dir = test_dir("dataset_append");
  {
    DatasetWriter w(dir / "d.h5");
    w.add(labelled("a", LengthClass::Ear, Split::Train), wavy(5, 100, 0.f));
    w.commit();
  }
  {
    DatasetWriter w = DatasetWriter::append(dir / "d.h5");
    CHECK(w.size() == 1);
    w.add(labelled("b", LengthClass::Neck, Split::Val), wavy(7, 100, 2.f));
    w.commit();
  }
  const Dataset d(dir / "d.h5");
  REQUIRE(d.size() == 2);
  CHECK(d.record(0).source == "a");
  CHECK(d.record(1).source == "b");
  CHECK(d.record(1).split == Split::Val);
  CHECK(max_error(d.strands(0), wavy(5, 100, 0.f)) < 1e-5f);
  CHECK(d.strands(1).num_strands() == 7);
}

TEST_CASE("augmented records are regenerated from their parent", "[dataset]") {
  const auto dir = test_dir("dataset_augmented");
  const Head head = load_configured_head({});
  const Augmenter aug(head, AugmentConfig{});
  {
    DatasetWriter w(dir / "d.h5");
    w.add(labelled("p", LengthClass::Shoulder, Split::Val), wavy(20, 100, 0.f));
    w.commit();
  }
  Strands variant;
  {
    DatasetWriter w = DatasetWriter::append(dir / "d.h5");
    GeneratorInfo g;
    g.kind = RecordKind::Augmented;
    g.config_yaml = "augment: {}\n";
    g.head_fingerprint = head_fingerprint(head);
    const auto gen = w.add_generator(g);
    CHECK(w.add_generator(g) == gen);
    // The reader augments the parent as stored (10 µm quantised), so the writer must too.
    const Dataset old(dir / "d.h5");
    const auto v = aug.apply(old.strands(0), old.record(0).attributes, 11, 2);
    variant = v.strands;
    DatasetRecord r;
    r.kind = RecordKind::Augmented;
    r.generator = gen;
    r.parent = 0;
    r.seed = 11;
    r.item = 2;
    r.attributes = v.attributes;
    r.source = "augment:0/2";
    DatasetRecord orphan = r;
    orphan.parent = 5;
    CHECK_THROWS_AS(w.add(orphan, variant), ShapeError);
    w.add(r, variant);
    w.commit();
  }
  const Dataset d(dir / "d.h5");
  REQUIRE(d.size() == 2);
  CHECK(d.record(1).kind == RecordKind::Augmented);
  CHECK(d.strands(1).raw_points() == variant.raw_points());
  DatasetRecord synth;
  synth.kind = RecordKind::Synth;
  DatasetWriter w(dir / "e.h5");
  CHECK_THROWS_AS(w.add(synth, variant), ShapeError);  // a generated record needs its generator
}

TEST_CASE("bad dataset files give an IoError naming the file", "[dataset]") {
  const auto dir = test_dir("dataset_bad");
  write_text(dir / "junk.h5", "not hdf5 at all");
  try {
    Dataset d(dir / "junk.h5");
    FAIL("no error");
  } catch (const IoError& e) {
    CHECK(std::string(e.what()).find("junk.h5") != std::string::npos);
  }
  {
    H5File f(dir / "other.h5", H5File::Mode::Create);
    f.write<float>("/x", std::vector<float>{1, 2}, {2});
    f.commit();
  }
  try {
    Dataset d(dir / "other.h5");
    FAIL("no error");
  } catch (const IoError& e) {
    CHECK(std::string(e.what()).find("other.h5: not a haar dataset") != std::string::npos);
  }
  CHECK_THROWS_AS(Dataset(dir / "missing.h5"), IoError);
  CHECK_THROWS_AS(DatasetWriter::append(dir / "missing.h5"), IoError);
}

TEST_CASE("splits follow a stable hash of the key", "[dataset]") {
  int counts[3] = {0, 0, 0};
  for (int i = 0; i < 2000; ++i) ++counts[static_cast<int>(split_for_key("item" + std::to_string(i), 0.1, 0.2))];
  CHECK(counts[1] == Approx(200).margin(60));
  CHECK(counts[2] == Approx(400).margin(80));
  CHECK(split_for_key("abc", 0.1, 0.2) == split_for_key("abc", 0.1, 0.2));
  CHECK(split_from_string("val") == Split::Val);
  CHECK_THROWS_AS(split_from_string("dev"), ConfigError);
}

TEST_CASE("a dataset file that crashes libhdf5 is a one-line error, not a crash", "[dataset]") {
  // fuzz/findings/hdf5/: a use-after-free inside libhdf5 1.10.8 (H5Aexists) that segfaulted haar_data
  // stats; the metadata is read first in a child process (core/child_probe.h).
  const std::filesystem::path file =
      std::filesystem::path(HAAR_TEST_DIR).parent_path() / "fuzz" / "findings" / "hdf5" / "libhdf5-use-after-free-H5Aexists.h5";
  REQUIRE(std::filesystem::exists(file));
  try {
    haar::Dataset ds(file);
    // An HDF5 library with the bug fixed may read it, or reject it as any corrupt file.
    SUCCEED("read without a crash");
  } catch (const haar::IoError& e) {
    CHECK_THAT(e.what(), Catch::Contains("libhdf5-use-after-free-H5Aexists.h5"));
  }
}

TEST_CASE("crash_in_child reports a child's crash and exit code, and nothing for a finished or stuck probe", "[core]") {
  CHECK_FALSE(haar::crash_in_child([] {}, 10).has_value());
  CHECK_FALSE(haar::crash_in_child([] { throw std::runtime_error("the caller repeats it"); }, 10).has_value());
  CHECK_THAT(*haar::crash_in_child([] { std::raise(SIGSEGV); }, 10), Catch::Contains("signal 11"));
  CHECK_THAT(*haar::crash_in_child([] { std::_Exit(3); }, 10), Catch::Contains("exit code 3"));
  CHECK_FALSE(haar::crash_in_child([] { ::pause(); }, 0.3).has_value());  // inconclusive: killed, the caller goes on
}
