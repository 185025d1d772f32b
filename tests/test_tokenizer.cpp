#include <catch2/catch.hpp>

#include <algorithm>

#include "haar/core/error.h"
#include "haar/data/attributes.h"
#include "haar/text/captions.h"
#include "haar/text/tokenizer.h"
#include "test_util.h"

using namespace haar;

namespace {

// ids:                  0      1      2      3      4       5     6       7        8      9    10   11
const char* const kVocab = "[PAD]\n[UNK]\n[CLS]\n[SEP]\n[MASK]\nun\n##aff\n##able\nhair\n,\n!\nlong\n"
                           // 12   13  14   15    16  17   18
                           "##er\na\n##b\nwavy\n.\n##s\nbang\n";

std::filesystem::path write_vocab_file(const std::string& test, const std::string& text) {
  const auto p = test_dir(test) / "vocab.txt";
  write_text(p, text);
  return p;
}

WordPieceTokenizer hand_made(const std::string& test) { return WordPieceTokenizer(write_vocab_file(test, kVocab)); }

using Ids = std::vector<std::int64_t>;
using Pieces = std::vector<std::string>;

std::vector<std::int64_t> row(const torch::Tensor& t, std::int64_t b) {
  const torch::Tensor r = t[b].to(torch::kInt64).contiguous();
  return {r.data_ptr<std::int64_t>(), r.data_ptr<std::int64_t>() + r.numel()};
}

}  // namespace

TEST_CASE("wordpiece splits words greedily into the longest pieces", "[tokenizer]") {
  const WordPieceTokenizer tok = hand_made("tok_greedy");
  CHECK(tok.size() == 19);
  CHECK(tok.tokens("unaffable") == Pieces{"un", "##aff", "##able"});
  CHECK(tok.encode("unaffable") == Ids{2, 5, 6, 7, 3});
  CHECK(tok.tokens("longer") == Pieces{"long", "##er"});
  CHECK(tok.tokens("bangs") == Pieces{"bang", "##s"});
  CHECK(tok.encode("") == Ids{2, 3});
  CHECK(tok.tokens("  \t\n ").empty());
}

TEST_CASE("basic tokenization lower-cases, splits punctuation and drops control characters", "[tokenizer]") {
  const WordPieceTokenizer tok = hand_made("tok_basic");
  CHECK(tok.encode("Long, WAVY hair!") == Ids{2, 11, 9, 15, 8, 10, 3});
  CHECK(tok.tokens("long,wavy.hair") == Pieces{"long", ",", "wavy", ".", "hair"});
  CHECK(tok.tokens("long\twavy\r\nhair") == Pieces{"long", "wavy", "hair"});
  CHECK(tok.tokens(std::string("ha\x01ir\x7f ha") + '\0' + "ir") == Pieces{"hair", "hair"});
  CHECK(tok.tokens("\xEF\xBB\xBFhair\xE2\x80\x8B") == Pieces{"hair"});  // BOM and zero-width space
  CHECK(tok.tokens("hair\xC2\xA0wavy") == Pieces{"hair", "wavy"});       // no-break space separates
  CHECK(tok.tokens("ha\xFFir") == Pieces{"hair"});                       // stray byte dropped
}

TEST_CASE("unknown and over-long words become one [UNK]", "[tokenizer]") {
  const WordPieceTokenizer tok = hand_made("tok_unk");
  // "un" matches but "##known" cannot be spelled: the whole word is [UNK], not "un [UNK]".
  CHECK(tok.encode("unknown hair") == Ids{2, 1, 8, 3});
  CHECK(tok.tokens("curly") == Pieces{"[UNK]"});
  CHECK(tok.tokens("h\xC3\xA9ir") == Pieces{"[UNK]"});
  const std::string w100 = "a" + std::string(99, 'b');
  const auto pieces = tok.tokens(w100);
  REQUIRE(pieces.size() == 100);
  CHECK(pieces.front() == "a");
  CHECK(std::all_of(pieces.begin() + 1, pieces.end(), [](const std::string& p) { return p == "##b"; }));
  CHECK(tok.tokens(w100 + "b") == Pieces{"[UNK]"});
  CHECK(tok.tokens(w100 + "b hair") == Pieces{"[UNK]", "hair"});
}

TEST_CASE("accessors map tokens and ids both ways", "[tokenizer]") {
  const WordPieceTokenizer tok = hand_made("tok_access");
  CHECK(tok.pad_id() == 0);
  CHECK(tok.unk_id() == 1);
  CHECK(tok.cls_id() == 2);
  CHECK(tok.sep_id() == 3);
  CHECK(tok.id("hair") == 8);
  CHECK(tok.id("##able") == 7);
  CHECK(tok.id("curly") == -1);
  CHECK(tok.token(8) == "hair");
  CHECK(tok.token(0) == "[PAD]");
  CHECK_THROWS_AS(tok.token(19), ShapeError);
  CHECK_THROWS_AS(tok.token(-1), ShapeError);

  // Special tokens need not come first: ids are whatever line they are on.
  const WordPieceTokenizer moved(write_vocab_file("tok_access_moved", "hair\r\n[SEP]\r\n[CLS]\r\n[UNK]\r\n[PAD]\r\n"));
  CHECK(moved.pad_id() == 4);
  CHECK(moved.encode("hair wavy") == Ids{2, 0, 3, 1});
}

TEST_CASE("batch pads to the longest sequence and truncation keeps [SEP]", "[tokenizer]") {
  const WordPieceTokenizer tok = hand_made("tok_batch");
  const TokenBatch b = tok.batch({"hair", "unaffable", ""}, 16);
  REQUIRE(b.ids.sizes().vec() == Ids{3, 5});
  REQUIRE(b.mask.sizes().vec() == Ids{3, 5});
  CHECK(b.ids.scalar_type() == torch::kInt64);
  CHECK(b.mask.scalar_type() == torch::kBool);
  CHECK(row(b.ids, 0) == Ids{2, 8, 3, 0, 0});
  CHECK(row(b.ids, 1) == Ids{2, 5, 6, 7, 3});
  CHECK(row(b.ids, 2) == Ids{2, 3, 0, 0, 0});
  CHECK(row(b.mask, 0) == Ids{1, 1, 1, 0, 0});
  CHECK(row(b.mask, 1) == Ids{1, 1, 1, 1, 1});
  CHECK(row(b.mask, 2) == Ids{1, 1, 0, 0, 0});

  const TokenBatch t = tok.batch({"long wavy hair, unaffable", "hair"}, 4);
  REQUIRE(t.ids.sizes().vec() == Ids{2, 4});
  CHECK(row(t.ids, 0) == Ids{2, 11, 15, 3});
  CHECK(row(t.ids, 1) == Ids{2, 8, 3, 0});
  CHECK(row(t.mask, 0) == Ids{1, 1, 1, 1});
  CHECK(row(t.mask, 1) == Ids{1, 1, 1, 0});

  CHECK(row(tok.batch({"unaffable"}, 2).ids, 0) == Ids{2, 3});
  CHECK_THROWS_AS(tok.batch({"hair"}, 1), ShapeError);
  CHECK(tok.batch({}, 8).ids.size(0) == 0);
}

TEST_CASE("write_vocab lays out specials, characters, then words by count", "[tokenizer]") {
  const auto dir = test_dir("tok_write_layout");
  WordPieceTokenizer::write_vocab({"ab AB c", "ab, dd dd"}, dir / "vocab.txt");
  CHECK(read_text(dir / "vocab.txt") ==
        "[PAD]\n[UNK]\n[CLS]\n[SEP]\n[MASK]\n"
        ",\na\nb\nc\nd\n##,\n##a\n##b\n##c\n##d\n"
        "ab\ndd\n");  // ab x3, dd x2; ',' and 'c' are characters already

  // Input order does not matter: ties are alphabetical.
  WordPieceTokenizer::write_vocab({"zz yy xx yy"}, dir / "a.txt");
  WordPieceTokenizer::write_vocab({"xx yy", "yy zz"}, dir / "b.txt");
  CHECK(read_text(dir / "a.txt") == read_text(dir / "b.txt"));
  const WordPieceTokenizer ab(dir / "a.txt");
  CHECK(ab.id("yy") < ab.id("xx"));
  CHECK(ab.id("xx") < ab.id("zz"));

  // min_count leaves rare words to be spelled from characters.
  WordPieceTokenizer::write_vocab({"hair hair hair wavy", "wavy bob"}, dir / "m.txt", 2);
  const WordPieceTokenizer m(dir / "m.txt");
  CHECK(m.id("[MASK]") == 4);
  CHECK(m.id("hair") >= 0);
  CHECK(m.id("hair") < m.id("wavy"));
  CHECK(m.id("bob") == -1);
  CHECK(m.tokens("bob") == Pieces{"b", "##o", "##b"});
  CHECK(m.tokens("Hair") == Pieces{"hair"});

  CHECK_THROWS_AS(WordPieceTokenizer::write_vocab({"hair"}, dir / "z.txt", 0), ShapeError);
  write_text(dir / "plain_file", "x");  // a file where a directory should be: the write must fail loudly
  CHECK_THROWS_AS(WordPieceTokenizer::write_vocab({"hair"}, dir / "plain_file" / "v.txt"), IoError);
}

TEST_CASE("a vocabulary of training captions spells every caption without [UNK]", "[tokenizer]") {
  std::vector<std::string> captions;
  for (int k = 0; k < 24; ++k) {
    HairAttributes a;
    a.length = all_length_classes()[static_cast<std::size_t>(k % 8)];
    a.texture = all_textures()[static_cast<std::size_t>((k / 2) % 4)];
    a.bangs = all_bangs()[static_cast<std::size_t>((k / 3) % 5)];
    a.parting = all_partings()[static_cast<std::size_t>(k % 4)];
    a.volume = all_volumes()[static_cast<std::size_t>(k % 3)];
    a.afro = k % 7 == 0;
    for (std::string& c : make_captions(a, 3, static_cast<std::uint64_t>(k), 6)) captions.push_back(std::move(c));
  }
  REQUIRE(captions.size() > 100);
  const auto dir = test_dir("tok_write_captions");
  WordPieceTokenizer::write_vocab(captions, dir / "vocab.txt", 3);
  const WordPieceTokenizer tok(dir / "vocab.txt");
  CHECK(tok.pad_id() == 0);
  CHECK(tok.unk_id() == 1);
  CHECK(tok.cls_id() == 2);
  CHECK(tok.sep_id() == 3);
  CHECK(tok.id("hair") >= 0);  // frequent words get their own token
  std::size_t pieces = 0, words = 0;
  for (const std::string& c : captions) {
    const auto ids = tok.encode(c);
    INFO(c);
    CHECK(std::count(ids.begin(), ids.end(), tok.unk_id()) == 0);
    pieces += ids.size() - 2;
    words += tok.tokens(c).size();
  }
  CHECK(pieces == words);

  // Deterministic: the same corpus writes the same bytes.
  WordPieceTokenizer::write_vocab(captions, dir / "again.txt", 3);
  CHECK(read_text(dir / "vocab.txt") == read_text(dir / "again.txt"));
}

TEST_CASE("malformed vocabulary files are rejected with the file named", "[tokenizer]") {
  const auto dir = test_dir("tok_errors");
  const auto missing = dir / "nope.txt";
  CHECK_THROWS_AS(WordPieceTokenizer(missing), IoError);
  CHECK_THROWS_WITH(WordPieceTokenizer(missing), Catch::Contains("nope.txt") && Catch::Contains("not found"));

  const auto empty = write_vocab_file("tok_errors_empty", "");
  CHECK_THROWS_AS(WordPieceTokenizer(empty), IoError);
  CHECK_THROWS_WITH(WordPieceTokenizer(empty), Catch::Contains(empty.string()) && Catch::Contains("empty"));

  const auto dup = write_vocab_file("tok_errors_dup", "[PAD]\n[UNK]\nhair\n[CLS]\nhair\n[SEP]\n");
  CHECK_THROWS_AS(WordPieceTokenizer(dup), IoError);
  CHECK_THROWS_WITH(WordPieceTokenizer(dup), Catch::Contains(dup.string() + ":5") && Catch::Contains("'hair'") &&
                                                 Catch::Contains("line 3"));

  const auto no_sep = write_vocab_file("tok_errors_nosep", "[PAD]\n[UNK]\n[CLS]\nhair\n");
  CHECK_THROWS_AS(WordPieceTokenizer(no_sep), IoError);
  CHECK_THROWS_WITH(WordPieceTokenizer(no_sep), Catch::Contains(no_sep.string()) && Catch::Contains("[SEP]"));
  const auto no_pad_unk = write_vocab_file("tok_errors_nopad", "[CLS]\n[SEP]\n");
  CHECK_THROWS_WITH(WordPieceTokenizer(no_pad_unk), Catch::Contains("missing special token(s) [PAD], [UNK] ("));

  const auto blank = write_vocab_file("tok_errors_blank", "[PAD]\n[UNK]\n\n[CLS]\n[SEP]\n");
  CHECK_THROWS_WITH(WordPieceTokenizer(blank), Catch::Contains(blank.string() + ":3"));

  CHECK_THROWS_AS(WordPieceTokenizer(dir), IoError);
}
