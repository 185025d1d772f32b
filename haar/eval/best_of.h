#pragma once
// Best-of-N sampling (haar_sample --candidates, opt-in): several candidate samples per prompt, keeping the
// one whose decoded guide strands satisfy the most of what the prompt states, as measured on the
// geometry (attributes.h). A verifier turns N× the sampling time into faithfulness on whatever the
// caption vocabulary can state (haar/text/captions.h). Prompts that state nothing the parser knows
// keep candidate 0.
#include <torch/torch.h>

#include <cstdint>
#include <string>
#include <vector>

#include "haar/diffusion/generate.h"
#include "haar/text/captions.h"

namespace haar {

// Candidate c of the row with noise stream `id`: c = 0 is the row's own stream, so one candidate is
// plain sampling and its result does not change when more are asked for.
std::uint64_t candidate_noise_id(std::uint64_t id, int c);

// Draws a prompt gets: `candidates`, or 1 when it states nothing the parser knows (nothing to select on).
int candidates_for(const std::string& prompt, int candidates);

// Index of the first candidate with the most stated attributes satisfied (caption_agreement).
std::size_t best_candidate(const CaptionAttributes& said, const std::vector<HairAttributes>& measured);

// sample_latents for rows (cond row i, prompts[i], noise_ids[i]) with candidates_for(prompts[i]) draws each;
// candidates are decoded on `guides` and measured on `head`. Returns the kept normalised latents
// [N, C, P, P]; `chosen`, when given, receives each row's kept candidate index. With candidates = 1 it is
// sample_latents itself.
torch::Tensor sample_best_of(DiffusionModel& model, const TextCondition& cond, const std::vector<std::string>& prompts,
                             const std::vector<std::uint64_t>& noise_ids, const GenerateOptions& options, int candidates, const Head& head,
                             const ScalpMap& guides, const SampleProgressFn& progress = {}, std::vector<int>* chosen = nullptr);

}  // namespace haar
