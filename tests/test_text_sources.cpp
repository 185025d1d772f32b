// Text-condition helpers and the two non-trainable condition sources: precomputed embeddings
// (safetensors) and a TorchScript encoder.
#include <catch2/catch.hpp>

#include <torch/script.h>
#include <torch/torch.h>

#include "haar/core/error.h"
#include "haar/core/safetensors.h"
#include "haar/text/condition_walk.h"
#include "haar/text/precomputed_embeddings.h"
#include "haar/text/text_condition.h"
#include "haar/text/torchscript_encoder.h"
#include "test_util.h"

using namespace haar;

namespace {

torch::Tensor bools(std::vector<std::vector<int>> rows) {
  const auto B = static_cast<std::int64_t>(rows.size()), L = static_cast<std::int64_t>(rows[0].size());
  torch::Tensor m = torch::zeros({B, L}, torch::kBool);
  for (std::int64_t b = 0; b < B; ++b)
    for (std::int64_t l = 0; l < L; ++l) m[b][l] = rows[static_cast<std::size_t>(b)][static_cast<std::size_t>(l)] != 0;
  return m;
}

// Lengths -> [B, L] mask with the first len[b] entries true.
torch::Tensor prefix_mask(const std::vector<std::int64_t>& len, std::int64_t L) {
  torch::Tensor ar = torch::arange(L).unsqueeze(0);
  return ar < torch::tensor(len).unsqueeze(1);
}

template <class F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

bool same(const torch::Tensor& a, const torch::Tensor& b) { return a.sizes() == b.sizes() && a.equal(b); }

}  // namespace

TEST_CASE("null_condition is one all-zero real token per row", "[text]") {
  const TextCondition n = null_condition(3, 8);
  CHECK(n.context.sizes() == torch::IntArrayRef({3, 1, 8}));
  CHECK(n.context.scalar_type() == torch::kFloat32);
  CHECK(n.context.abs().sum().item<float>() == 0.0f);
  CHECK(n.mask.sizes() == torch::IntArrayRef({3, 1}));
  CHECK(n.mask.scalar_type() == torch::kBool);
  CHECK(n.mask.all().item<bool>());
  CHECK(n.batch() == 3);
  CHECK(n.dim() == 8);
  CHECK_THROWS_AS(null_condition(2, 0), ShapeError);
}

TEST_CASE("concat_conditions pads to the longest sequence with masked zeros", "[text]") {
  torch::manual_seed(1);
  const TextCondition a{torch::randn({2, 3, 4}), bools({{1, 1, 0}, {1, 1, 1}})};
  const TextCondition b{torch::randn({1, 5, 4}), bools({{1, 1, 1, 1, 0}})};
  const TextCondition c = concat_conditions({a, b});
  REQUIRE(c.context.sizes() == torch::IntArrayRef({3, 5, 4}));
  REQUIRE(c.mask.sizes() == torch::IntArrayRef({3, 5}));
  CHECK(same(c.context.slice(0, 0, 2).slice(1, 0, 3), a.context));
  CHECK(c.context.slice(0, 0, 2).slice(1, 3, 5).abs().sum().item<float>() == 0.0f);
  CHECK(same(c.context.slice(0, 2, 3), b.context));
  CHECK(same(c.mask, bools({{1, 1, 0, 0, 0}, {1, 1, 1, 0, 0}, {1, 1, 1, 1, 0}})));

  // One part: unchanged.
  const TextCondition one = concat_conditions({b});
  CHECK(same(one.context, b.context));
  CHECK(same(one.mask, b.mask));

  // Different widths: both dims named.
  const TextCondition wide{torch::randn({1, 2, 6}), bools({{1, 1}})};
  CHECK_THROWS_AS(concat_conditions({a, wide}), ShapeError);
  CHECK_THROWS_WITH(concat_conditions({a, wide}), Catch::Contains("dim 6") && Catch::Contains("has 4"));
  CHECK_THROWS_AS(concat_conditions({}), ShapeError);
  // A mask that does not match its context.
  CHECK_THROWS_AS(concat_conditions({a, TextCondition{torch::randn({1, 2, 4}), bools({{1, 1, 1}})}}), ShapeError);
}

TEST_CASE("drop_condition replaces the dropped rows by the null condition", "[text]") {
  torch::manual_seed(2);
  const TextCondition c{torch::randn({3, 4, 2}) + 5.0, bools({{1, 1, 0, 0}, {1, 1, 1, 1}, {1, 0, 0, 0}})};
  const TextCondition d = drop_condition(c, torch::tensor({false, true, false}));
  REQUIRE(d.context.sizes() == c.context.sizes());
  CHECK(same(d.context[0], c.context[0]));
  CHECK(same(d.context[2], c.context[2]));
  CHECK(d.context[1].abs().sum().item<float>() == 0.0f);
  CHECK(same(d.mask, bools({{1, 1, 0, 0}, {1, 0, 0, 0}, {1, 0, 0, 0}})));
  CHECK(d.mask.scalar_type() == torch::kBool);

  // Nothing dropped / everything dropped; drop given as 0/1 integers.
  const TextCondition keep = drop_condition(c, torch::zeros({3}, torch::kLong));
  CHECK(same(keep.context, c.context));
  CHECK(same(keep.mask, c.mask));
  const TextCondition all = drop_condition(c, torch::ones({3}, torch::kUInt8));
  CHECK(all.context.abs().sum().item<float>() == 0.0f);
  CHECK(same(all.mask, bools({{1, 0, 0, 0}, {1, 0, 0, 0}, {1, 0, 0, 0}})));

  CHECK_THROWS_AS(drop_condition(c, torch::tensor({true, false})), ShapeError);
  CHECK_THROWS_AS(drop_condition(c, torch::zeros({3, 1}, torch::kBool)), ShapeError);
}

TEST_CASE("select_rows picks rows of context and mask", "[text]") {
  const TextCondition c{torch::arange(3 * 2 * 2, torch::kFloat32).view({3, 2, 2}), bools({{1, 0}, {1, 1}, {1, 0}})};
  const TextCondition s = select_rows(c, torch::tensor({2, 0, 2}, torch::kLong));
  REQUIRE(s.context.sizes() == torch::IntArrayRef({3, 2, 2}));
  CHECK(same(s.context[0], c.context[2]));
  CHECK(same(s.context[1], c.context[0]));
  CHECK(same(s.mask, bools({{1, 0}, {1, 0}, {1, 0}})));
  CHECK_THROWS_AS(select_rows(c, torch::tensor({3}, torch::kLong)), ShapeError);
  CHECK_THROWS_AS(select_rows(c, torch::tensor({0.0f})), ShapeError);
}

TEST_CASE("a prior encoding (model.prior.text: own) follows its rows through concat, drop and select", "[text]") {
  torch::manual_seed(4);
  TextCondition c{torch::randn({2, 3, 4}), bools({{1, 1, 0}, {1, 1, 1}})};
  c.prior_context = torch::randn({2, 3, 4}) + 5.0;
  c.prior_mask = c.mask.clone();
  CHECK(same(c.prior_view().context, c.prior_context));
  // The null condition lends its context: the zero token is the null of either encoder.
  const TextCondition both = concat_conditions({c, null_condition(2, 4)});
  REQUIRE(both.has_prior_encoding());
  REQUIRE(both.prior_context.sizes() == torch::IntArrayRef({4, 3, 4}));
  CHECK(same(both.prior_context.slice(0, 0, 2), c.prior_context));
  CHECK(both.prior_context.slice(0, 2, 4).abs().sum().item<float>() == 0.0f);
  CHECK(same(both.prior_mask, both.mask));
  CHECK(same(both.context.slice(0, 0, 2), c.context));  // the U-Net's encoding as before

  const TextCondition d = drop_condition(c, torch::tensor({true, false}));
  CHECK(d.prior_context[0].abs().sum().item<float>() == 0.0f);
  CHECK(same(d.prior_context[1], c.prior_context[1]));
  CHECK(same(d.prior_mask, d.mask));

  const TextCondition s = select_rows(c, torch::tensor({1, 1}, torch::kLong));
  CHECK(same(s.prior_context[0], c.prior_context[1]));
  CHECK(same(s.prior_context[1], c.prior_context[1]));
  CHECK(same(c.to(torch::kCPU).prior_context, c.prior_context));
  // Without one, nothing is added.
  CHECK(!concat_conditions({null_condition(1, 4)}).has_prior_encoding());
  CHECK(same(null_condition(1, 4).prior_view().context, torch::zeros({1, 1, 4})));
}

TEST_CASE("walk_conditions: the ends are the conditions themselves, the prior encoding walks alike", "[text]") {
  torch::manual_seed(5);
  TextCondition a{torch::randn({1, 2, 4}), bools({{1, 1}})};
  TextCondition b{torch::randn({1, 3, 4}), bools({{1, 1, 1}})};
  const TextCondition w = walk_conditions(a, b, {0.0, 0.5, 1.0});
  REQUIRE(w.context.sizes() == torch::IntArrayRef({3, 3, 4}));
  CHECK(same(w.context[0].slice(0, 0, 2), a.context[0]));
  CHECK(same(w.mask[0], bools({{1, 1, 0}})[0]));
  CHECK(same(w.context[2], b.context[0]));
  CHECK(same(w.mask[2], b.mask[0]));
  CHECK(torch::allclose(w.context[1].slice(0, 0, 2), 0.5 * (a.context[0] + b.context[0].slice(0, 0, 2))));
  CHECK(same(w.mask[1], bools({{1, 1, 1}})[0]));
  CHECK(!w.has_prior_encoding());
  a.prior_context = torch::randn({1, 2, 4}), a.prior_mask = a.mask;
  b.prior_context = torch::randn({1, 3, 4}), b.prior_mask = b.mask;
  const TextCondition p = walk_conditions(a, b, {0.0, 1.0});
  REQUIRE(p.has_prior_encoding());
  CHECK(same(p.prior_context[1], b.prior_context[0]));
  CHECK(same(p.context[1], b.context[0]));
  CHECK_THROWS_AS(walk_conditions(concat_conditions({a, a}), b, {0.5}), ShapeError);
  CHECK_THROWS_AS(walk_conditions(a, b, {}), ShapeError);
}

TEST_CASE("precomputed embeddings round-trip through safetensors and look up by caption", "[text]") {
  const auto dir = test_dir("text_precomputed");
  torch::manual_seed(3);
  const std::vector<std::string> captions = {"long straight hair", "short curly hair", "a bob with bangs"};
  const torch::Tensor emb = torch::randn({3, 5, 4});
  const torch::Tensor mask = prefix_mask({2, 3, 5}, 5);
  const auto file = dir / "emb.safetensors";
  PrecomputedEmbeddings::write(file, captions, emb, mask);

  const PrecomputedEmbeddings table(file);
  CHECK(table.size() == 3);
  CHECK(table.dim() == 4);
  CHECK(table.tokens() == 5);
  CHECK(table.captions() == captions);
  CHECK(table.contains("short curly hair"));
  CHECK_FALSE(table.contains("Short curly hair"));

  // Rows in the requested order; trailing all-padding columns dropped (longest selected row has 3 tokens).
  const TextCondition c = table.lookup({"short curly hair", "long straight hair"});
  REQUIRE(c.context.sizes() == torch::IntArrayRef({2, 3, 4}));
  CHECK(c.context.scalar_type() == torch::kFloat32);
  CHECK(same(c.context[0], emb[1].slice(0, 0, 3)));
  CHECK(same(c.context[1], emb[0].slice(0, 0, 3)));
  CHECK(same(c.mask, bools({{1, 1, 1}, {1, 1, 0}})));
  const TextCondition full = table.lookup({"a bob with bangs"});
  CHECK(same(full.context[0], emb[2]));
  CHECK(full.mask.all().item<bool>());

  // The metadata is readable by any safetensors reader.
  Metadata md;
  read_safetensors(file, &md);
  CHECK(md.at("captions") == R"(["long straight hair","short curly hair","a bob with bangs"])");

  // Missing caption: names the file, the caption and the fix.
  CHECK_THROWS_AS(table.lookup({"long straight hair", "pink mohawk", "blue"}), IoError);
  CHECK_THROWS_WITH(table.lookup({"long straight hair", "pink mohawk", "blue"}),
                    Catch::Contains(file.string()) && Catch::Contains("'pink mohawk'") &&
                        Catch::Contains("PrecomputedEmbeddings::write"));
}

TEST_CASE("precomputed embeddings: [N, D] pooled vectors in float16, no mask", "[text]") {
  const auto dir = test_dir("text_precomputed_fp16");
  torch::manual_seed(4);
  const torch::Tensor emb = torch::randn({2, 6}).to(torch::kFloat16);
  const auto file = dir / "pooled.safetensors";
  PrecomputedEmbeddings::write(file, {"a", "b"}, emb);
  const PrecomputedEmbeddings table(file);
  CHECK(table.dim() == 6);
  CHECK(table.tokens() == 1);
  const TextCondition c = table.lookup({"b", "a", "b"});
  REQUIRE(c.context.sizes() == torch::IntArrayRef({3, 1, 6}));
  CHECK(c.context.scalar_type() == torch::kFloat32);
  CHECK(same(c.context.select(1, 0), emb.index_select(0, torch::tensor({1, 0, 1})).to(torch::kFloat32)));
  CHECK(c.mask.all().item<bool>());
  // Stored as float16 (half the bytes), in the [N, D] form.
  const TensorMap t = read_safetensors(file);
  CHECK(t.at("embeddings").scalar_type() == torch::kFloat16);
  CHECK(t.at("embeddings").sizes() == torch::IntArrayRef({2, 6}));
  CHECK(t.count("mask") == 0);
}

TEST_CASE("precomputed embeddings: write and read reject malformed data", "[text]") {
  const auto dir = test_dir("text_precomputed_bad");
  const torch::Tensor emb = torch::randn({2, 3, 4});
  CHECK_THROWS_AS(PrecomputedEmbeddings::write(dir / "x.safetensors", {"a"}, emb), ShapeError);
  CHECK_THROWS_AS(PrecomputedEmbeddings::write(dir / "x.safetensors", {"a", "a"}, emb), ShapeError);
  CHECK_THROWS_AS(PrecomputedEmbeddings::write(dir / "x.safetensors", {"a", "b"}, emb, prefix_mask({3, 0}, 3)),
                  ShapeError);
  CHECK_THROWS_AS(PrecomputedEmbeddings::write(dir / "x.safetensors", {"a", "b"}, emb, prefix_mask({1, 1}, 4)),
                  ShapeError);
  CHECK_FALSE(std::filesystem::exists(dir / "x.safetensors"));

  const auto garbage = dir / "garbage.safetensors";
  write_text(garbage, "this is not a safetensors file at all");
  CHECK_THROWS_AS(PrecomputedEmbeddings(garbage), IoError);
  CHECK_THROWS_AS(PrecomputedEmbeddings(dir / "absent.safetensors"), IoError);

  const auto no_captions = dir / "no_captions.safetensors";
  write_safetensors(no_captions, {{"embeddings", emb}});
  CHECK_THROWS_WITH(PrecomputedEmbeddings(no_captions),
                    Catch::Contains(no_captions.string()) && Catch::Contains("'captions'"));

  const auto wrong_count = dir / "wrong_count.safetensors";
  write_safetensors(wrong_count, {{"embeddings", emb}}, {{"captions", R"(["only one"])"}});
  CHECK_THROWS_WITH(PrecomputedEmbeddings(wrong_count), Catch::Contains("1 captions") && Catch::Contains("2 rows"));

  const auto bad_json = dir / "bad_json.safetensors";
  write_safetensors(bad_json, {{"embeddings", emb}}, {{"captions", "[\"a\", "}});
  CHECK_THROWS_AS(PrecomputedEmbeddings(bad_json), IoError);

  const auto int_emb = dir / "int_emb.safetensors";
  write_safetensors(int_emb, {{"embeddings", torch::zeros({2, 3, 4}, torch::kLong)}}, {{"captions", R"(["a","b"])"}});
  CHECK_THROWS_WITH(PrecomputedEmbeddings(int_emb), Catch::Contains("'embeddings'") && Catch::Contains("[N, L, D]"));

  const auto bad_mask = dir / "bad_mask.safetensors";
  write_safetensors(bad_mask, {{"embeddings", emb}, {"mask", torch::ones({2, 2}, torch::kBool)}},
                    {{"captions", R"(["a","b"])"}});
  CHECK_THROWS_WITH(PrecomputedEmbeddings(bad_mask), Catch::Contains("'mask'"));

  // A uint8 mask written by another tool is accepted.
  const auto u8_mask = dir / "u8_mask.safetensors";
  write_safetensors(u8_mask, {{"embeddings", emb}, {"mask", prefix_mask({1, 3}, 3).to(torch::kUInt8)}},
                    {{"captions", R"(["a","b"])"}});
  CHECK(same(PrecomputedEmbeddings(u8_mask).lookup({"a"}).mask, bools({{1}})));
}

TEST_CASE("load_condition_file reads one embedding for sampling", "[text]") {
  const auto dir = test_dir("text_condition_file");
  torch::manual_seed(5);
  const torch::Tensor vec = torch::randn({8});
  write_safetensors(dir / "vec.safetensors", {{"embedding", vec}});
  const TextCondition a = load_condition_file(dir / "vec.safetensors");
  CHECK(a.context.sizes() == torch::IntArrayRef({1, 1, 8}));
  CHECK(same(a.context.view({8}), vec));
  CHECK(a.mask.all().item<bool>());

  const torch::Tensor seq = torch::randn({4, 8}).to(torch::kFloat16);
  write_safetensors(dir / "seq.safetensors", {{"embedding", seq}});
  const TextCondition b = load_condition_file(dir / "seq.safetensors");
  CHECK(b.context.sizes() == torch::IntArrayRef({1, 4, 8}));
  CHECK(b.context.scalar_type() == torch::kFloat32);
  CHECK(same(b.context[0], seq.to(torch::kFloat32)));
  CHECK(same(b.mask, bools({{1, 1, 1, 1}})));

  const torch::Tensor rows = torch::randn({1, 3, 8});
  PrecomputedEmbeddings::write(dir / "one.safetensors", {"the caption"}, rows, prefix_mask({2}, 3));
  const TextCondition c = load_condition_file(dir / "one.safetensors");
  CHECK(same(c.context, rows.slice(1, 0, 2)));
  CHECK(same(c.mask, bools({{1, 1}})));

  PrecomputedEmbeddings::write(dir / "two.safetensors", {"x", "y"}, torch::randn({2, 8}));
  CHECK_THROWS_WITH(load_condition_file(dir / "two.safetensors"),
                    Catch::Contains("2 precomputed embeddings") && Catch::Contains("exactly one row"));
  write_safetensors(dir / "other.safetensors", {{"weights", vec}});
  CHECK_THROWS_WITH(load_condition_file(dir / "other.safetensors"),
                    Catch::Contains((dir / "other.safetensors").string()) && Catch::Contains("'embedding' [D] or [L, D]"));
  write_safetensors(dir / "cube.safetensors", {{"embedding", torch::randn({1, 2, 8})}});
  CHECK_THROWS_AS(load_condition_file(dir / "cube.safetensors"), IoError);
  CHECK_THROWS_AS(load_condition_file(dir / "absent.safetensors"), IoError);
}

namespace {

// A scripted embedding-table "encoder": context[b, l] = table[ids[b, l]] where mask is true, else 0.
void save_table_encoder(const std::filesystem::path& file, const torch::Tensor& table, bool wrong_shape = false,
                        std::int64_t dim_attribute = -1) {
  torch::jit::Module m(wrong_shape ? "BadEnc" : "TableEnc");
  m.register_parameter("table", table, /*is_buffer=*/false);
  if (dim_attribute > 0) m.register_attribute("dim", c10::IntType::get(), dim_attribute);
  if (wrong_shape)
    m.define(R"(
def forward(self, ids, mask):
    return self.table.index_select(0, ids.reshape(-1))
)");
  else
    m.define(R"(
def forward(self, ids, mask):
    flat = self.table.index_select(0, ids.reshape(-1))
    out = flat.reshape([ids.size(0), ids.size(1), self.table.size(1)])
    return out * mask.unsqueeze(-1).to(out.dtype)
)");
  m.save(file.string());
}

}  // namespace

TEST_CASE("a TorchScript text encoder loads and encodes token ids", "[text]") {
  const auto dir = test_dir("text_torchscript");
  torch::manual_seed(6);
  const torch::Tensor table = torch::randn({10, 5});
  const auto file = dir / "enc.pt";
  save_table_encoder(file, table);

  TorchScriptTextEncoder enc(file, torch::kCPU);
  CHECK(enc.dim() == 5);
  const torch::Tensor ids = torch::tensor({3, 1, 4, 1, 5, 9}, torch::kLong).view({2, 3});
  const torch::Tensor mask = bools({{1, 1, 1}, {1, 1, 0}});
  const TextCondition c = enc.encode(ids, mask);
  REQUIRE(c.context.sizes() == torch::IntArrayRef({2, 3, 5}));
  CHECK(c.context.scalar_type() == torch::kFloat32);
  CHECK(same(c.context[0], table.index_select(0, torch::tensor({3, 1, 4}))));
  CHECK(same(c.context[1][0], table[1]));
  CHECK(same(c.context[1][1], table[5]));
  CHECK(c.context[1][2].abs().sum().item<float>() == 0.0f);  // the mask reached the module
  CHECK(same(c.mask, mask));

  // The context is an ordinary tensor: a model under training may use it.
  CHECK_FALSE(c.context.is_inference());
  torch::Tensor w = torch::ones({5}, torch::requires_grad());
  (c.context * w).sum().backward();
  CHECK(w.grad().defined());

  // int32 ids are accepted; bad inputs are ShapeErrors.
  CHECK(same(enc.encode(ids.to(torch::kInt), mask).context, c.context));
  CHECK_THROWS_AS(enc.encode(ids.view({6}), mask.view({6})), ShapeError);
  CHECK_THROWS_AS(enc.encode(ids, bools({{1, 1}, {1, 1}})), ShapeError);
  CHECK_THROWS_AS(enc.encode(ids, bools({{1, 1, 1}, {0, 0, 0}})), ShapeError);
  CHECK_THROWS_AS(enc.encode(ids.to(torch::kFloat32), mask), ShapeError);
  CHECK_THROWS_AS(enc.encode(torch::tensor({{42}}, torch::kLong), bools({{1}})), ShapeError);  // id out of range
  const std::string e = error_of([&] { enc.encode(torch::tensor({{42}}, torch::kLong), bools({{1}})); });
  CHECK_THAT(e, Catch::Contains("index out of range") && Catch::Contains(file.string()));
  CHECK(e.find('\n') == std::string::npos);
}

TEST_CASE("a TorchScript text encoder rejects wrong output shapes and unreadable files", "[text]") {
  const auto dir = test_dir("text_torchscript_bad");
  const auto bad = dir / "bad.pt";
  save_table_encoder(bad, torch::randn({10, 5}), /*wrong_shape=*/true);
  TorchScriptTextEncoder enc(bad);
  const torch::Tensor ids = torch::zeros({2, 3}, torch::kLong);
  CHECK_THROWS_AS(enc.encode(ids, torch::ones({2, 3}, torch::kBool)), ShapeError);
  CHECK_THROWS_WITH(enc.encode(ids, torch::ones({2, 3}, torch::kBool)),
                    Catch::Contains("[6, 5]") && Catch::Contains("[2, 3, D]"));
  CHECK_THROWS_AS(enc.dim(), ShapeError);

  // A declared `dim` attribute is reported without a forward and enforced on the output.
  const auto declared = dir / "declared.pt";
  save_table_encoder(declared, torch::randn({10, 5}), /*wrong_shape=*/false, /*dim_attribute=*/7);
  TorchScriptTextEncoder enc7(declared);
  CHECK(enc7.dim() == 7);
  CHECK_THROWS_WITH(enc7.encode(ids, torch::ones({2, 3}, torch::kBool)), Catch::Contains("[2, 3, 7]"));

  const auto garbage = dir / "garbage.pt";
  write_text(garbage, "not a zip archive");
  CHECK_THROWS_AS(TorchScriptTextEncoder(garbage), IoError);
  const std::string e = error_of([&] { TorchScriptTextEncoder{garbage}; });
  CHECK_THAT(e, Catch::Contains(garbage.string()));
  CHECK(e.find('\n') == std::string::npos);
  CHECK_THROWS_AS(TorchScriptTextEncoder(dir / "absent.pt"), IoError);
}
