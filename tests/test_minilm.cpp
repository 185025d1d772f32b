// all-MiniLM-L6-v2 run natively against the reference (transformers' BertTokenizer and BertModel,
// sentence-transformers' pooling), on the fixture tests/fixtures/text/make_minilm_fixture.py made once:
// 18 prompts with punctuation, hyphens, digits, unknown and over-long words, accents, CJK, Greek and
// Cyrillic, odd spaces and invisible characters, emoji, and one over 256 tokens. Needs the installed
// encoder (scripts/install_deps.sh), as every model trained on it does.
#include <catch2/catch.hpp>

#include <nlohmann/json.hpp>

#include "haar/core/error.h"
#include "haar/core/safetensors.h"
#include "haar/core/sha256.h"
#include "haar/text/minilm.h"
#include "haar/text/tokenizer.h"
#include "test_util.h"

using namespace haar;
namespace fs = std::filesystem;

namespace {

struct Reference {
  std::vector<std::string> prompts;
  TensorMap tensors;
};

const Reference& reference() {
  static const Reference r = [] {
    Reference out;
    Metadata meta;
    out.tensors = read_safetensors(fs::path(HAAR_TEST_DIR) / "fixtures" / "text" / "minilm_reference.safetensors", &meta);
    out.prompts = nlohmann::json::parse(meta.at("prompts")).get<std::vector<std::string>>();
    return out;
  }();
  return r;
}

MiniLMTextEncoder& encoder() {
  static MiniLMTextEncoder e;  // IoError naming scripts/install_deps.sh when it is not installed
  return e;
}

double max_abs(const torch::Tensor& a, const torch::Tensor& b) { return (a - b).abs().max().item<double>(); }

}  // namespace

TEST_CASE("sha256 of the FIPS 180-2 examples", "[minilm]") {
  const auto hex = [](const std::string& s) {
    Sha256 h;
    h.update(s.data(), s.size());
    return h.hex_digest();
  };
  CHECK(hex("") == "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  CHECK(hex("abc") == "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  CHECK(hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq") ==
        "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  Sha256 million;  // a million 'a's in uneven chunks: the buffering across update() calls
  const std::string chunk(997, 'a');
  std::size_t left = 1000000;
  for (; left >= chunk.size(); left -= chunk.size()) million.update(chunk.data(), chunk.size());
  million.update(chunk.data(), left);
  CHECK(million.hex_digest() == "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

TEST_CASE("the tokenizer gives the reference ids on the model's vocabulary", "[minilm]") {
  const Reference& r = reference();
  const WordPieceTokenizer& tok = encoder().tokenizer();
  REQUIRE(r.prompts.size() >= 10);
  for (std::size_t i = 0; i < r.prompts.size(); ++i) {
    INFO("prompt " << i << ": " << r.prompts[i]);
    const torch::Tensor want = r.tensors.at("ids_" + std::to_string(i));
    const TokenBatch b = tok.batch({r.prompts[i]}, MiniLMTextEncoder::kMaxLength);
    REQUIRE(b.ids.size(1) == want.size(0));
    CHECK(b.ids[0].equal(want));
  }
  // Line and paragraph separators split words as Python's str.split() does.
  CHECK(tok.tokens("long\u2028hair\u2029cut") == std::vector<std::string>{"long", "hair", "cut"});
}

TEST_CASE("token states and sentence embeddings equal the reference's, batched with padding", "[minilm]") {
  const Reference& r = reference();
  const TextCondition c = encoder().encode(r.prompts);
  REQUIRE(c.batch() == static_cast<std::int64_t>(r.prompts.size()));
  REQUIRE(c.dim() == 384);
  const torch::Tensor sentences = mean_pooled_sentence(c.context, c.mask);
  double worst_hidden = 0, worst_sentence = 0;
  for (std::size_t i = 0; i < r.prompts.size(); ++i) {
    INFO("prompt " << i << ": " << r.prompts[i]);
    const torch::Tensor hidden = r.tensors.at("hidden_" + std::to_string(i));
    const std::int64_t L = hidden.size(0);
    CHECK(c.mask[static_cast<std::int64_t>(i)].sum().item<std::int64_t>() == L);
    const double dh = max_abs(c.context[static_cast<std::int64_t>(i)].slice(0, 0, L), hidden);
    const double ds = max_abs(sentences[static_cast<std::int64_t>(i)], r.tensors.at("sentence_" + std::to_string(i)));
    CHECK(dh <= 1e-4);
    CHECK(ds <= 1e-4);
    worst_hidden = std::max(worst_hidden, dh);
    worst_sentence = std::max(worst_sentence, ds);
    // Padding rows come out as zeros.
    CHECK(c.context[static_cast<std::int64_t>(i)].slice(0, L).abs().sum().item<double>() == 0.0);
  }
  WARN("max |Δ| hidden " << worst_hidden << ", sentence " << worst_sentence);
  // Meaning, not just numbers: a paraphrase lies nearer than a different hairstyle.
  const TextCondition p = encoder().encode({"hair down to her waist", "very long hair", "a buzz cut"});
  const torch::Tensor s = mean_pooled_sentence(p.context, p.mask);
  CHECK((s[0] * s[1]).sum().item<double>() > (s[0] * s[2]).sum().item<double>());
}

TEST_CASE("the encoder refuses blank prompts and damaged or missing files", "[minilm]") {
  CHECK_THROWS_WITH(encoder().encode({"long hair", " \t\u200b "}), Catch::Contains("prompt 2") && Catch::Contains("empty prompt"));
  CHECK_THROWS_AS(encoder().encode({""}), ConfigError);

  const fs::path missing = test_dir("minilm_missing") / "all-MiniLM-L6-v2";
  CHECK_THROWS_WITH(MiniLMTextEncoder(missing), Catch::Contains(missing.string()) && Catch::Contains("scripts/install_deps.sh"));

  const fs::path dir = test_dir("minilm_truncated");
  fs::copy_file(encoder().dir() / "vocab.txt", dir / "vocab.txt");
  const std::string head = read_text(encoder().dir() / "model.safetensors").substr(0, 1 << 20);
  write_text(dir / "model.safetensors", head);
  CHECK_THROWS_WITH(MiniLMTextEncoder(dir), Catch::Contains((dir / "model.safetensors").string()));
  // A model directory's record of other weights.
  CHECK_THROWS_WITH(MiniLMTextEncoder(encoder().dir(), torch::kCPU, std::string(64, '0')),
                    Catch::Contains("model.safetensors") && Catch::Contains("sha256") && Catch::Contains("install_deps.sh"));
}

TEST_CASE("over-long prompts are cut to 256 tokens", "[minilm]") {
  std::string prompt;
  for (int i = 0; i < 80; ++i) prompt += "long wavy hair with bangs, ";
  const TextCondition c = encoder().encode({prompt, "short hair"});
  CHECK(c.context.size(1) == MiniLMTextEncoder::kMaxLength);
  CHECK(c.mask[1].sum().item<std::int64_t>() == 4);
}
