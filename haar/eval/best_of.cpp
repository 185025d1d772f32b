#include "haar/eval/best_of.h"

#include <spdlog/spdlog.h>

#include "haar/core/error.h"
#include "haar/core/rng.h"
#include "haar/diffusion/diffusion_model.h"
#include "haar/eval/attributes.h"
#include "haar/geometry/landmarks.h"

namespace haar {

std::uint64_t candidate_noise_id(std::uint64_t id, int c) { return c == 0 ? id : derive_seed(id, "candidate", static_cast<std::uint64_t>(c)); }

namespace {

bool states_anything(const CaptionAttributes& said) { return caption_agreement(said, HairAttributes{}).mentioned > 0; }

}  // namespace

int candidates_for(const std::string& prompt, int candidates) { return states_anything(parse_caption(prompt)) ? candidates : 1; }

std::size_t best_candidate(const CaptionAttributes& said, const std::vector<HairAttributes>& measured) {
  std::size_t best = 0;
  int best_score = -1;
  for (std::size_t c = 0; c < measured.size(); ++c) {
    const int score = caption_agreement(said, measured[c]).satisfied;
    if (score > best_score) best = c, best_score = score;
  }
  return best;
}

torch::Tensor sample_best_of(DiffusionModel& model, const TextCondition& cond, const std::vector<std::string>& prompts,
                             const std::vector<std::uint64_t>& noise_ids, const GenerateOptions& options, int candidates, const Head& head,
                             const ScalpMap& guides, const SampleProgressFn& progress, std::vector<int>* chosen) {
  const std::size_t rows = noise_ids.size();
  if (candidates < 1) throw ConfigError("candidates: " + std::to_string(candidates) + " must be at least 1");
  if (prompts.size() != rows || static_cast<std::size_t>(cond.batch()) != rows)
    throw ShapeError("sample_best_of: " + std::to_string(prompts.size()) + " prompts and " + std::to_string(cond.batch()) + " conditions for " +
                     std::to_string(rows) + " noise ids");
  if (chosen) chosen->assign(rows, 0);
  if (candidates == 1) return sample_latents(*model.net(), cond, noise_ids, options, progress);

  // Candidate c of row r is draw first[r] + c.
  std::vector<CaptionAttributes> said;
  std::vector<std::int64_t> source, first;
  std::vector<std::uint64_t> ids;
  for (std::size_t r = 0; r < rows; ++r) {
    said.push_back(parse_caption(prompts[r]));
    first.push_back(static_cast<std::int64_t>(ids.size()));
    for (int c = 0; c < (states_anything(said.back()) ? candidates : 1); ++c) {
      source.push_back(static_cast<std::int64_t>(r));
      ids.push_back(candidate_noise_id(noise_ids[r], c));
    }
  }
  first.push_back(static_cast<std::int64_t>(ids.size()));
  const torch::Tensor source_rows = torch::tensor(source, torch::kLong);
  const TextCondition all = select_rows(cond, source_rows.to(cond.context.device()));
  const torch::Tensor z = sample_latents(*model.net(), all, ids, options, progress);

  torch::NoGradGuard no_grad;
  const HeadLandmarks landmarks = head_landmarks(head);
  std::vector<std::int64_t> keep;
  for (std::size_t r = 0; r < rows; ++r) {
    const std::int64_t n = first[r + 1] - first[r];
    std::size_t best = 0;
    if (n > 1) {
      std::vector<HairAttributes> measured;
      for (std::int64_t c = 0; c < n; ++c) {
        const torch::Tensor zc = z[first[r] + c];
        const Strands s = decode_latent_map(*model.vae(), guides, guide_latent_map(zc, model.config().normalizer, guides), model.device());
        measured.push_back(measure_attributes(s, head, landmarks));
        spdlog::debug("best of {}: \"{}\" candidate {}: length {}, texture {}, bangs {}", n, prompts[r], c, to_string(measured.back().length),
                      to_string(measured.back().texture), to_string(measured.back().bangs));
      }
      best = best_candidate(said[r], measured);
      const CaptionAgreement a = caption_agreement(said[r], measured[best]);
      spdlog::debug("best of {}: \"{}\" keeps candidate {} ({} of {} stated attributes measured)", n, prompts[r], best, a.satisfied, a.mentioned);
    }
    if (chosen) (*chosen)[r] = static_cast<int>(best);
    keep.push_back(first[r] + static_cast<std::int64_t>(best));
  }
  return z.index_select(0, torch::tensor(keep, torch::kLong).to(z.device()));
}

}  // namespace haar
