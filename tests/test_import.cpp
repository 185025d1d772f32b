#include <catch2/catch.hpp>

#include "haar/core/error.h"
#include "haar/data/dataset.h"
#include "haar/data/import.h"
#include "haar/io/hair_io.h"
#include "test_util.h"

using namespace haar;

namespace {

// Ragged strands (7 and 13 points) so the import has to resample.
Strands ragged() {
  Strands s;
  for (int i = 0; i < 6; ++i) {
    const int P = i % 2 ? 7 : 13;
    RowMatrix3f pts(P, 3);
    for (int p = 0; p < P; ++p) pts.row(p) << 0.01f * static_cast<float>(i), 1.8f - 0.2f * static_cast<float>(p) / static_cast<float>(P - 1), 0.f;
    s.add_strand(pts);
  }
  return s;
}

}  // namespace

TEST_CASE("import reads every format, resamples and reads both sidecar layouts", "[import]") {
  const auto dir = test_dir("import_formats");
  const auto in = dir / "in";
  std::filesystem::create_directories(in);
  const Strands s = ragged();
  for (const char* name : {"a.data", "b.hair", "c.bin"}) write_hair(in / name, s);
  WriteOptions ply;
  ply.ply_point_cloud = true;
  write_hair(in / "d.ply", resample_arclength(s, 100), ply);
  write_text(in / "notes.txt", "ignored: not a hair file");
  write_text(in / "a.json", R"(["a short straight bob", "chin-length hair"])");
  write_text(in / "b.json", R"([{"question": "What is the length?", "answer": "it reaches the chin"},
                                {"question_id": 3, "text_frontal": "From frontal view no bangs", "text_back": "From back view straight"}])");
  ImportConfig cfg;
  cfg.align = Eigen::Matrix4f::Identity();
  cfg.align(1, 3) = 0.1f;  // lift by 10 cm

  DatasetWriter w(dir / "d.h5");
  const ImportReport report = import_folder(in, cfg, w);
  w.commit();
  CHECK(report.skipped.empty());
  REQUIRE(report.imported.size() == 4);
  const Dataset d(dir / "d.h5");
  REQUIRE(d.size() == 4);
  for (std::size_t i = 0; i < d.size(); ++i) {
    const Strands got = d.strands(i);
    CHECK(got.num_strands() == 6);
    CHECK(got.uniform_size() == 100);
    CHECK(got.root(0).y() == Approx(1.9f).margin(1e-4));
    CHECK(!d.record(i).attributes);
  }
  CHECK(d.record(0).source == "a.data");
  CHECK(d.record(0).captions == std::vector<std::string>{"a short straight bob", "chin-length hair"});
  CHECK(d.record(1).captions ==
        std::vector<std::string>{"it reaches the chin", "From frontal view no bangs From back view straight"});
  CHECK(d.record(2).captions.empty());
}

TEST_CASE("a corrupt file or bad sidecar is skipped with a message and the rest imports", "[import]") {
  const auto dir = test_dir("import_bad");
  const auto in = dir / "in";
  std::filesystem::create_directories(in);
  write_hair(in / "good.data", ragged());
  write_hair(in / "badjson.data", ragged());
  write_text(in / "badjson.json", "[\"unterminated");
  write_hair(in / "badentry.hair", ragged());
  write_text(in / "badentry.json", "[42]");
  write_text(in / "corrupt.hair", "HAIR garbage that is far too short");
  write_text(in / "corrupt.bin", std::string(3, '\x7f'));

  DatasetWriter w(dir / "d.h5");
  const ImportReport report = import_folder(in, ImportConfig{}, w);
  w.commit();
  REQUIRE(report.imported.size() == 1);
  CHECK(report.imported[0].filename() == "good.data");
  REQUIRE(report.skipped.size() == 4);
  for (const auto& [file, why] : report.skipped) {
    INFO(why);
    CHECK(why.find(file.stem().string()) != std::string::npos);  // the message names the file
  }
  const auto reason = [&](const std::string& name) {
    for (const auto& [file, why] : report.skipped)
      if (file.filename() == name) return why;
    return std::string();
  };
  CHECK(reason("badjson.data").find("invalid JSON") != std::string::npos);
  CHECK(reason("badentry.hair").find("entry 0") != std::string::npos);
  CHECK(Dataset(dir / "d.h5").size() == 1);
}

TEST_CASE("alignment matrices are read and checked", "[import]") {
  const auto dir = test_dir("import_align");
  write_text(dir / "m.txt", "1 0 0 0.5\n0 1 0 0\n0 0 1 0\n0 0 0 1\n");
  CHECK(read_matrix_file(dir / "m.txt")(0, 3) == Approx(0.5f));
  write_text(dir / "short.txt", "1 0 0");
  CHECK_THROWS_AS(read_matrix_file(dir / "short.txt"), IoError);
  write_text(dir / "words.txt", "one two");
  CHECK_THROWS_AS(read_matrix_file(dir / "words.txt"), IoError);
}
