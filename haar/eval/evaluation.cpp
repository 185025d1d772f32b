#include "haar/eval/evaluation.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <map>
#include <cmath>
#include <sstream>
#include <nlohmann/json.hpp>

#include "haar/core/atomic_file.h"
#include "haar/core/error.h"
#include "haar/core/percentile.h"
#include "haar/core/progress.h"
#include "haar/core/rng.h"
#include "haar/data/dataset.h"
#include "haar/data/dataset_synth.h"
#include "haar/diffusion/diffusion_model.h"
#include "haar/diffusion/upsample.h"
#include "haar/eval/attributes.h"
#include "haar/eval/best_of.h"
#include "haar/eval/distribution.h"
#include "haar/geometry/hair_map.h"
#include "haar/geometry/head_config.h"
#include "haar/geometry/mesh_query.h"
#include "haar/geometry/strands_torch.h"
#include "haar/io/io_util.h"
#include "haar/render/contact_sheet.h"
#include "haar/render/histogram.h"
#include "haar/render/strand_renderer.h"
#include "haar/text/captions.h"

namespace fs = std::filesystem;

namespace haar {

std::string splice_generated_report(const std::string& existing, const std::string& generated) {
  const std::string wrapped = std::string(kReportBegin) + "\n" + generated + kReportEnd + "\n";
  const std::size_t begin = existing.find(kReportBegin);
  const std::size_t end = begin == std::string::npos ? std::string::npos : existing.find(kReportEnd, begin);
  if (end == std::string::npos) return "# haar_eval report\n\n" + wrapped;
  std::size_t after = end + std::string(kReportEnd).size();
  if (after < existing.size() && existing[after] == '\n') ++after;
  return existing.substr(0, begin) + wrapped + existing.substr(after);
}

namespace {

// Guide-grid view of a set of hairstyles: latents [N, K, C] and world strands [N, K, 300] at the K valid
// guide texels (all hairstyles share the grid, so every texel is commonly valid).
struct GuideSet {
  std::vector<torch::Tensor> latents, strands;
  std::vector<Strands> dense;  // for plausibility figures
  torch::Tensor latent_tensor() const { return torch::stack(latents); }
  torch::Tensor strand_tensor() const { return torch::stack(strands); }
};

torch::Tensor flat_strands(const Strands& s) { return strands_as_tensor(s).reshape({static_cast<std::int64_t>(s.num_strands()), -1}).clone(); }

torch::Tensor texel_latents(const LatentMap& m) {
  const torch::Tensor flat = m.latents.flatten(1).t();  // [P*P, C]
  return flat.index({m.mask.flatten()}).to(torch::kFloat).cpu();
}

std::vector<float> strand_lengths(const Strands& s) {
  std::vector<float> out;
  for (std::size_t i = 0; i < s.num_strands(); ++i) out.push_back(strand_length(s, i));
  return out;
}

// The texture measurement's curvature per strand (strands shorter than 1 mm skipped).
std::vector<float> strand_curvatures(const Strands& s) {
  std::vector<float> out;
  for (std::size_t i = 0; i < s.num_strands(); ++i)
    if (strand_length(s, i) > 1e-3f) out.push_back(mean_curvature(s.strand(i)));
  return out;
}

std::vector<float> subsample(const std::vector<float>& v, std::size_t every) {
  std::vector<float> out;
  for (std::size_t i = 0; i < v.size(); i += every) out.push_back(v[i]);
  return out;
}

template <class E>
bool allowed(std::uint32_t mask, E v) {
  return mask & value_bit(v);
}

struct Tally {
  int samples = 0, length = 0, length_hits = 0, length_near = 0, length_median_hits = 0, texture = 0, texture_hits = 0, bangs = 0, bangs_hits = 0;
  // Per length-scored hairstyle whose class is read from strand ends: median − 10th-percentile end height.
  std::vector<float> tip_spreads;
  void add(const CaptionAttributes& said, const AttributeMeasurement& m) {
    const HairAttributes& got = m.attributes;
    ++samples;
    if (said.length) {
      ++length;
      length_hits += allowed(said.length, got.length);
      length_median_hits += allowed(said.length, m.median_tip_length);
      if (m.length_from_tips) tip_spreads.push_back(m.median_tip_height - m.tip_height);
      bool near = false;
      for (LengthClass c : all_length_classes())
        if (allowed(said.length, c) && std::abs(static_cast<int>(c) - static_cast<int>(got.length)) <= 1) near = true;
      length_near += near;
    }
    if (said.texture) ++texture, texture_hits += allowed(said.texture, got.texture);
    if (said.bangs) ++bangs, bangs_hits += allowed(said.bangs, got.bangs);
  }
  static double rate(int hits, int n) { return n ? static_cast<double>(hits) / n : std::nan(""); }
  nlohmann::json json() const {
    return {{"length_exact", rate(length_hits, length)},
            {"length_within_one", rate(length_near, length)},
            {"length_median_tip", rate(length_median_hits, length)},
            {"tip_spread_m", tip_spreads.empty() ? std::nan("") : median(tip_spreads)},
            {"texture", rate(texture_hits, texture)},
            {"bangs", rate(bangs_hits, bangs)},
            {"counts", {{"length", length}, {"texture", texture}, {"bangs", bangs}}}};
  }
};

// Asked × measured counts of one attribute, over the scored prompts that name exactly one of its values:
// which way the misses go (e.g. bangs measured whatever the prompt says).
template <class E>
class Confusion {
 public:
  explicit Confusion(const std::vector<E>& values) : values_(values), counts_(values.size(), std::vector<int>(values.size(), 0)) {}
  void add(std::uint32_t said, E got) {
    for (std::size_t a = 0; a < values_.size(); ++a)
      if (said == value_bit(values_[a])) ++counts_[a][index(got)];
  }
  nlohmann::json json() const {
    nlohmann::json j = nlohmann::json::object();
    for (std::size_t a = 0; a < values_.size(); ++a)
      for (std::size_t m = 0; m < values_.size(); ++m)
        if (counts_[a][m]) j[to_string(values_[a])][to_string(values_[m])] = counts_[a][m];
    return j;
  }
  // A markdown table: a row per asked value that some prompt named, a column per measured value.
  std::string markdown(const std::string& attribute) const {
    std::string out = "| " + attribute + ": asked ↓, measured → |";
    for (E v : values_) out += " " + to_string(v) + " |";
    out += "\n| ---";
    for (std::size_t m = 0; m < values_.size(); ++m) out += " | ---";
    out += " |\n";
    for (std::size_t a = 0; a < values_.size(); ++a) {
      if (std::all_of(counts_[a].begin(), counts_[a].end(), [](int c) { return c == 0; })) continue;
      out += "| " + to_string(values_[a]) + " |";
      for (std::size_t m = 0; m < values_.size(); ++m) out += fmt::format(a == m ? " **{}** |" : " {} |", counts_[a][m]);
      out += "\n";
    }
    return out;
  }

 private:
  std::size_t index(E v) const { return static_cast<std::size_t>(std::find(values_.begin(), values_.end(), v) - values_.begin()); }
  std::vector<E> values_;
  std::vector<std::vector<int>> counts_;
};

std::string pct(double v) { return std::isnan(v) ? "—" : fmt::format("{:.1f} %", 100 * v); }
std::string cm(double metres) { return std::isnan(metres) ? "—" : fmt::format("{:.1f} cm", 100 * metres); }

}  // namespace

EvalSummary run_evaluation(DiffusionModel& model, const Dataset& dataset, const EvalOptions& o, const fs::path& out_dir) {
  const Head head = load_configured_head({});
  const int P = model.config().guide_resolution;
  const ScalpMap guides = guide_scalp(head, P);
  const std::vector<std::int32_t> texels = guides.valid_texels();
  const torch::Device device = model.device();
  const ScalpMap dense_scalp =
      load_or_build_scalp_map(head.scalp, resolution_for_strands(head.scalp, o.dense_strands), head_fingerprint(head));
  const HeadSdf sdf = load_or_build_head_sdf(head.mesh);
  const HeadLandmarks landmarks = head_landmarks(head);
  fs::create_directories(out_dir);

  // Reference: held-out hairstyles with captions.
  std::vector<std::size_t> ref_index;
  for (std::size_t i = 0; i < dataset.size() && static_cast<int>(ref_index.size()) < o.reference; ++i)
    if (dataset.record(i).split == Split::Val && !dataset.record(i).captions.empty() && dataset.record(i).attributes) ref_index.push_back(i);
  if (ref_index.size() < 2) throw IoError(dataset.path().string() + ": fewer than 2 captioned held-out (val) hairstyles to evaluate against");
  const std::int64_t N = static_cast<std::int64_t>(ref_index.size());

  GuideSet ref, gen;
  std::vector<LatentMap> ref_maps;  // encoded, for the ceiling of the faithfulness scores
  {
    Progress bar("reference", N);
    for (std::size_t i : ref_index) {
      const Strands s = dataset.strands(i);
      const HairMap hm = build_hair_map(guides, s);
      ref.strands.push_back(flat_strands(hair_strands_world(hm, guides, s, texels)));
      ref_maps.push_back(encode_hair_map(*model.vae(), guides, s, device));
      ref.latents.push_back(texel_latents(ref_maps.back()));
      ref.dense.push_back(s);
      bar.tick();
    }
    bar.done();
  }

  // Generated: one sample per reference caption, each with its own noise stream.
  std::vector<std::string> prompts;
  for (std::size_t i : ref_index) prompts.push_back(dataset.record(i).captions.front());
  const auto generate = [&](const std::vector<std::string>& ps, std::uint64_t first_id, const char* label) {
    std::vector<std::uint64_t> ids(ps.size());
    for (std::size_t i = 0; i < ids.size(); ++i) ids[i] = first_id + i;
    std::int64_t draws = 0;
    for (const auto& p : ps) draws += candidates_for(p, o.candidates);
    Progress bar(label, draws * evaluations_per_sample(o.sampling.sampler.sampler, o.sampling.steps));
    const torch::Tensor z =
        sample_best_of(model, model.encode(ps), ps, ids, o.sampling, o.candidates, head, guides, [&](std::int64_t d, std::int64_t) { bar.set(d); });
    bar.done();
    return z;
  };
  // Raw decoder output: the plausibility section measures penetration before and after the push-out.
  const auto decode = [&](const torch::Tensor& normalised, std::uint64_t id) {
    UpsampleOptions uo;
    uo.seed = derive_seed(o.sampling.seed, "eval/upsample", id);
    return decode_hairstyle(model, normalised, guides, dense_scalp, uo, o.dense_strands, nullptr);
  };
  const torch::Tensor z = generate(prompts, 0, "generate");
  std::vector<Image> gen_cells, ref_cells;
  const RenderOptions ro = preview_render_options(256);
  for (std::int64_t i = 0; i < N; ++i) {
    DecodedHairstyle h = decode(z[i], static_cast<std::uint64_t>(i));
    gen.latents.push_back(texel_latents(h.map));
    gen.strands.push_back(flat_strands(h.guides));
    gen.dense.push_back(std::move(h.dense));
    if (i < 8) {
      gen_cells.push_back(render_hair(gen.dense.back(), &head.mesh, ro));
      ref_cells.push_back(render_hair(ref.dense[static_cast<std::size_t>(i)], &head.mesh, ro));
    }
  }

  // Distribution metrics.
  const auto metrics_on = [&](const torch::Tensor& s, const torch::Tensor& r) {
    const torch::Tensor ms = torch::ones({s.size(0), s.size(1)}, torch::kBool), mr = torch::ones({r.size(0), r.size(1)}, torch::kBool);
    return distribution_metrics(texel_distances(s, ms, r, mr), texel_distances(s, ms, s, ms), texel_distances(r, mr, r, mr));
  };
  const DistributionMetrics latent = metrics_on(gen.latent_tensor(), ref.latent_tensor());
  const DistributionMetrics strands = metrics_on(gen.strand_tensor(), ref.strand_tensor());

  // Faithfulness on held-out phrasings (and user prompts).
  Tally heldout, user;
  std::map<std::string, Tally> user_sets;
  if (!o.user_prompt_sets.empty() && o.user_prompt_sets.size() != o.user_prompts.size())
    throw ShapeError("run_evaluation: user_prompt_sets must name a set for each user prompt");
  std::vector<std::string> fp;
  std::vector<CaptionAttributes> said;
  std::vector<std::size_t> described;  // the reference each held-out phrasing describes
  for (std::size_t k = 0; k < ref_index.size() && static_cast<int>(fp.size()) < o.prompts; ++k) {
    const DatasetRecord& r = dataset.record(ref_index[k]);
    for (const auto& c : make_heldout_captions(*r.attributes, o.sampling.seed, ref_index[k], 1)) {
      fp.push_back(c);
      said.push_back(parse_caption(c));
      described.push_back(k);
    }
  }
  const std::size_t n_heldout = fp.size();
  // The ceiling of the held-out scores: each phrasing scored on the hairstyle it describes, as stored
  // (what the measurement allows) and encoded, then decoded and upsampled exactly as a sample is (what
  // the VAE and the upsampler allow a perfect denoiser).
  Tally ceiling_stored, ceiling_decoded;
  Progress ceiling_bar("ceiling", static_cast<std::int64_t>(n_heldout));
  for (std::size_t p = 0; p < n_heldout; ++p) {
    const std::size_t k = described[p];
    const LatentMap& m = ref_maps[k];
    const torch::Tensor x0 = model.config().normalizer.normalise(m.latents.to(device).unsqueeze(0), m.mask.to(device).view({1, 1, P, P}));
    ceiling_stored.add(said[p], measure_hair(ref.dense[k], head, landmarks));
    ceiling_decoded.add(said[p], measure_hair(decode(x0[0], 2000000 + k).dense, head, landmarks));
    ceiling_bar.tick();
  }
  ceiling_bar.done();
  for (const auto& u : o.user_prompts) fp.push_back(u), said.push_back(parse_caption(u));
  std::vector<std::string> rows;
  std::vector<std::size_t> owner;
  for (std::size_t p = 0; p < fp.size(); ++p)
    for (int k = 0; k < o.per_prompt; ++k) rows.push_back(fp[p]), owner.push_back(p);
  nlohmann::json per_prompt = nlohmann::json::array();
  Confusion<LengthClass> length_confusion(all_length_classes());
  Confusion<Texture> texture_confusion(all_textures());
  Confusion<Bangs> bangs_confusion(all_bangs());
  if (!rows.empty()) {
    const torch::Tensor zf = generate(rows, 1000000, "faithfulness");
    Progress bar("measure", static_cast<std::int64_t>(rows.size()));
    for (std::size_t i = 0; i < rows.size(); ++i) {
      const AttributeMeasurement m = measure_hair(decode(zf[static_cast<std::int64_t>(i)], 1000000 + i).dense, head, landmarks);
      const HairAttributes& got = m.attributes;
      (owner[i] < n_heldout ? heldout : user).add(said[owner[i]], m);
      if (owner[i] >= n_heldout && !o.user_prompt_sets.empty()) user_sets[o.user_prompt_sets[owner[i] - n_heldout]].add(said[owner[i]], m);
      length_confusion.add(said[owner[i]].length, got.length);
      texture_confusion.add(said[owner[i]].texture, got.texture);
      bangs_confusion.add(said[owner[i]].bangs, got.bangs);
      per_prompt.push_back({{"prompt", rows[i]},
                            {"length", to_string(got.length)},
                            {"length_median_tip", to_string(m.median_tip_length)},
                            {"texture", to_string(got.texture)},
                            {"bangs", to_string(got.bangs)}});
      bar.tick();
    }
    bar.done();
  }

  // Plausibility.
  double pen_gen = 0, pen_raw = 0, pen_ref = 0, bald_gen = 0, bald_ref = 0;
  std::vector<float> len_gen, len_ref, curv_gen, curv_ref;
  const auto bald = [](const torch::Tensor& flat) {  // guide strands shorter than 3 mm
    const torch::Tensor p = flat.view({flat.size(0), -1, 3});
    return ((p.slice(1, 1) - p.slice(1, 0, -1)).norm(2, 2).sum(1) < 0.003f).to(torch::kDouble).mean().item<double>();
  };
  for (std::int64_t i = 0; i < N; ++i) {
    // Raw decoder output, then what haar_sample writes (points pushed out of the head).
    pen_raw += penetration_fraction(gen.dense[static_cast<std::size_t>(i)], sdf) / static_cast<double>(N);
    push_out_of_head(gen.dense[static_cast<std::size_t>(i)], sdf);
    pen_gen += penetration_fraction(gen.dense[static_cast<std::size_t>(i)], sdf) / static_cast<double>(N);
    pen_ref += penetration_fraction(ref.dense[static_cast<std::size_t>(i)], sdf) / static_cast<double>(N);
    bald_gen += bald(gen.strands[static_cast<std::size_t>(i)]) / static_cast<double>(N);
    bald_ref += bald(ref.strands[static_cast<std::size_t>(i)]) / static_cast<double>(N);
    for (auto [set, len, curv] : {std::tuple{&gen, &len_gen, &curv_gen}, std::tuple{&ref, &len_ref, &curv_ref}}) {
      const Strands& s = set->dense[static_cast<std::size_t>(i)];
      const std::size_t every = std::max<std::size_t>(1, s.num_strands() / 500);
      const auto l = subsample(strand_lengths(s), every), c = subsample(strand_curvatures(s), every);
      len->insert(len->end(), l.begin(), l.end());
      curv->insert(curv->end(), c.begin(), c.end());
    }
  }
  write_png(out_dir / "lengths.png", histogram_plot({{"generated", len_gen}, {"reference", len_ref}}, "strand length", "cm", 100.f));
  write_png(out_dir / "curvature.png", histogram_plot({{"generated", curv_gen}, {"reference", curv_ref}}, "strand curvature", "turning per metre (rad/m)"));
  SheetOptions so;
  so.columns = static_cast<int>(gen_cells.size());
  std::vector<Image> cells = gen_cells;
  cells.insert(cells.end(), ref_cells.begin(), ref_cells.end());
  std::vector<std::string> labels;
  for (std::size_t i = 0; i < gen_cells.size(); ++i) labels.push_back("generated: " + prompts[i]);
  for (std::size_t i = 0; i < ref_cells.size(); ++i) labels.push_back("reference #" + std::to_string(ref_index[i]));
  write_png(out_dir / "samples.png", contact_sheet(cells, labels, so));

  EvalSummary sum;
  sum.nna_latent = latent.nna;
  sum.nna_strands = strands.nna;
  sum.cov_latent = latent.cov;
  sum.mmd_latent = latent.mmd;
  const nlohmann::json hj = heldout.json();
  sum.length_exact = hj["length_exact"].get<double>();
  sum.length_within_one = hj["length_within_one"].get<double>();
  sum.texture = hj["texture"].get<double>();
  sum.bangs = hj["bangs"].get<double>();
  sum.penetration = pen_gen;
  sum.penetration_raw = pen_raw;
  sum.bald_fraction = bald_gen;
  // Generated samples closer to the references than the references are to each other: copies.
  sum.memorisation_flag = latent.nna < 0.35 || strands.nna < 0.35;

  const auto dist_json = [](const DistributionMetrics& m) {
    return nlohmann::json{{"mmd", m.mmd}, {"cov", m.cov}, {"1nna", m.nna}, {"1nna_generated", m.nna_generated},
                          {"1nna_reference", m.nna_reference}, {"generated", m.generated}, {"reference", m.reference}};
  };
  nlohmann::json j;
  j["model"] = model.dir().string();
  j["dataset"] = dataset.path().string();
  j["sampling"] = {{"steps", o.sampling.steps},
                   {"cfg", o.sampling.cfg_scale},
                   {"prior_cfg", o.sampling.prior_cfg_scale ? nlohmann::json(*o.sampling.prior_cfg_scale) : nlohmann::json()},
                   {"prior_sigma_min", o.sampling.prior_sigma_min},
                   {"sampler", to_string(o.sampling.sampler.sampler)},
                   {"seed", o.sampling.seed},
                   {"candidates", o.candidates}};
  j["distribution"] = {{"latent", dist_json(latent)}, {"strands", dist_json(strands)}, {"memorisation_flag", sum.memorisation_flag}};
  nlohmann::json sets_json = nlohmann::json::object();
  for (const auto& [name, t] : user_sets) sets_json[name] = t.json();
  j["faithfulness"] = {{"heldout_phrasings", hj},
                       {"heldout_ceiling", {{"stored", ceiling_stored.json()}, {"decoded", ceiling_decoded.json()}}},
                       {"user_prompts", user.json()},
                       {"user_prompt_sets", sets_json},
                       {"confusion", {{"length", length_confusion.json()}, {"texture", texture_confusion.json()}, {"bangs", bangs_confusion.json()}}},
                       {"prompts", n_heldout},
                       {"per_prompt", o.per_prompt},
                       {"samples", per_prompt}};
  j["plausibility"] = {{"penetration_generated", pen_gen}, {"penetration_generated_raw", pen_raw}, {"penetration_reference", pen_ref}, {"bald_generated", bald_gen},
                       {"bald_reference", bald_ref}, {"dense_strands", o.dense_strands}};
  write_file_atomic(out_dir / "report.json", [&](std::ostream& s) { s << j.dump(2) << '\n'; }, false);
  std::ostringstream s;  // the generated markdown
  s << "## The model as `haar_eval` reports it\n\nModel `" << model.dir().string() << "`, references: " << N << " held-out hairstyles of `"
    << dataset.path().string() << "`; " << o.sampling.steps << " " << to_string(o.sampling.sampler.sampler) << " steps, CFG "
    << o.sampling.cfg_scale
    << (o.sampling.prior_cfg_scale ? fmt::format(" (prior mean {}{})", *o.sampling.prior_cfg_scale,
                                                 o.sampling.prior_sigma_min > 0 ? fmt::format(" at σ ≥ {}", o.sampling.prior_sigma_min) : "")
                                   : "")
    << ", seed " << o.sampling.seed << (o.candidates > 1 ? fmt::format(", best of {} candidates", o.candidates) : "") << ".\n\n"
    << "## Distribution (generated vs held-out, " << N << " each)\n\n| space | MMD | COV | 1-NNA |\n| --- | --- | --- | --- |\n"
    << fmt::format("| VAE latents | {:.4f} | {:.3f} | {:.3f} |\n", latent.mmd, latent.cov, latent.nna)
    << fmt::format("| decoded strands (m) | {:.4f} | {:.3f} | {:.3f} |\n\n", strands.mmd, strands.cov, strands.nna)
    << "1-NNA: 0.5 is ideal, 1 means separable sets, far below 0.5 means the samples copy the references"
    << (sum.memorisation_flag ? " — **flagged: possible memorisation**" : "") << ".\n\n"
    << "## Prompt faithfulness (" << n_heldout << " held-out phrasings × " << o.per_prompt << " samples)\n\n"
    << "| attribute | accuracy | the described references, as stored | … decoded as samples are | prompts mentioning it |\n"
    << "| --- | --- | --- | --- | --- |\n";
  const nlohmann::json cs = ceiling_stored.json(), cd = ceiling_decoded.json();
  for (const auto& [label, key, n] : {std::tuple{"length (exact class)", "length_exact", heldout.length},
                                      std::tuple{"length (within one class)", "length_within_one", heldout.length},
                                      std::tuple{"texture", "texture", heldout.texture}, std::tuple{"bangs", "bangs", heldout.bangs}})
    s << "| " << label << " | " << pct(hj[key].get<double>()) << " | " << pct(cs[key].get<double>()) << " | " << pct(cd[key].get<double>())
      << " | " << n << " |\n";
  s << fmt::format("| length read from the median strand end (diagnostic) | {} | {} | {} | {} |\n", pct(hj["length_median_tip"].get<double>()),
                   pct(cs["length_median_tip"].get<double>()), pct(cd["length_median_tip"].get<double>()), heldout.length);
  s << "\nThe reference columns score each phrasing on the held-out hairstyle it was written from: as stored, and encoded, "
       "then decoded and upsampled as a sample is (what a perfect denoiser could reach).\n\n"
    << "The length class is read from the lowest tenth of the side and back strands' ends, so ends that spread over more "
       "than one band read as the longer class; the diagnostic row reads the median end instead. The ends' spread, "
       "median minus 10th percentile of their heights (median over hairstyles): "
    << fmt::format("{} generated, {} in the references as stored, {} decoded as samples are.\n\n", cm(hj["tip_spread_m"].get<double>()),
                   cm(cs["tip_spread_m"].get<double>()), cm(cd["tip_spread_m"].get<double>()));
  if (!o.user_prompts.empty())
    s << "User prompts: length " << pct(user.json()["length_exact"].get<double>()) << ", texture " << pct(user.json()["texture"].get<double>())
      << ", bangs " << pct(user.json()["bangs"].get<double>()) << ".\n\n";
  if (user_sets.size() > 1) {
    s << "| user prompts | length (exact) | length (within one) | texture | bangs |\n| --- | --- | --- | --- | --- |\n";
    for (const auto& [name, t] : user_sets) {
      const nlohmann::json tj = t.json();
      s << fmt::format("| {} ({} samples) | {} | {} | {} | {} |\n", name, t.samples, pct(tj["length_exact"].get<double>()),
                       pct(tj["length_within_one"].get<double>()), pct(tj["texture"].get<double>()), pct(tj["bangs"].get<double>()));
    }
    s << "\n";
  }
  if (!rows.empty())
    s << "Asked against measured, over every scored prompt (held-out and user) that names one value:\n\n"
      << length_confusion.markdown("length") << "\n"
      << texture_confusion.markdown("texture") << "\n"
      << bangs_confusion.markdown("bangs") << "\n";
  s << "## Physical plausibility\n\n| | generated | reference |\n| --- | --- | --- |\n"
    << fmt::format("| points inside the head (as written, after the push-out) | {:.3f} % | {:.3f} % |\n", 100 * pen_gen, 100 * pen_ref)
    << fmt::format("| points inside the head (raw decoder output) | {:.3f} % | — |\n", 100 * pen_raw)
    << fmt::format("| bald guide texels (strand < 3 mm) | {:.1f} % | {:.1f} % |\n\n", 100 * bald_gen, 100 * bald_ref)
    << "![lengths](lengths.png)\n\n![curvature](curvature.png)\n\n![samples: generated (top) and reference (bottom)](samples.png)\n";
  const fs::path md = out_dir / "report.md";
  const std::string text = splice_generated_report(fs::exists(md) ? io::load_file(md) : std::string(), s.str());
  write_file_atomic(md, [&](std::ostream& out) { out << text; }, false);
  spdlog::info("1-NNA latent {:.3f} strands {:.3f}; length {} (±1: {}), texture {}, bangs {}; penetration {:.3f} % (raw {:.3f} %)",
               latent.nna, strands.nna, pct(sum.length_exact), pct(sum.length_within_one), pct(sum.texture), pct(sum.bangs),
               100 * pen_gen, 100 * pen_raw);
  return sum;
}

}  // namespace haar
