#pragma once
// `haar_eval`: how good a trained model is, in one report.
//   distribution  MMD / COV / 1-NNA between generated and held-out reference hairstyles (equal sizes),
//                 with distances in the VAE latent space and on decoded strands (eval/distribution.h);
//                 generated sample i is conditioned on reference i's caption.
//   faithfulness  K samples per prompt (held-out phrasings of held-out hairstyles' attributes, plus the
//                 user's prompts), scored with the geometric attribute measurement: length exact and
//                 within one class, texture, bangs; beside them the ceiling, each held-out phrasing
//                 scored on the reference it describes, as stored and as decoded the way samples are.
//   plausibility  penetration (points inside the head), strand-length and curvature histograms against
//                 the references, scalp coverage (bald texels).
// Writes report.json, report.md and the plots into the output directory.
#include <filesystem>
#include <string>
#include <vector>

#include "haar/diffusion/generate.h"

namespace haar {

class Dataset;
class DiffusionModel;

struct EvalOptions {
  int reference = 64;            // held-out hairstyles in the distribution comparison (val split)
  int prompts = 32;              // held-out-phrasing prompts for faithfulness
  int per_prompt = 4;            // samples per prompt
  std::vector<std::string> user_prompts;
  // The set each user prompt belongs to (a prompt file's name), parallel to user_prompts; each set is
  // also scored on its own (report.json's faithfulness.user_prompt_sets). Empty = one set.
  std::vector<std::string> user_prompt_sets;
  std::int64_t dense_strands = 10000;  // strands per generated hairstyle for measurement
  GenerateOptions sampling;      // steps, cfg, sampler, seed, batch
  int candidates = 1;            // best-of-N per sample (best_of.h); 1 = the model alone
};

struct EvalSummary {
  double nna_latent = 0, nna_strands = 0, cov_latent = 0, mmd_latent = 0;
  double length_exact = 0, length_within_one = 0, texture = 0, bangs = 0;
  double penetration = 0, penetration_raw = 0, bald_fraction = 0;  // after / before the push-out
  bool memorisation_flag = false;
};

EvalSummary run_evaluation(DiffusionModel& model, const Dataset& dataset, const EvalOptions& options,
                           const std::filesystem::path& out_dir);

// report.md is either the generated report alone or a curated document that embeds it between these
// markers (docs/eval/report.md): a new run replaces only the text between them, so the prose around the
// tables survives re-evaluation. `existing` without both markers (or empty) is replaced whole, by a
// report of its own title and the marked tables.
inline constexpr const char* kReportBegin = "<!-- haar_eval:begin -->";
inline constexpr const char* kReportEnd = "<!-- haar_eval:end -->";
std::string splice_generated_report(const std::string& existing, const std::string& generated);

}  // namespace haar
