// The product's benchmark table (docs/benchmarks.md): U-Net forward at the cpu and paper configs,
// haar_sample end to end with its split, VAE decoding of 100k strands, upsampling, rendering and the
// synthesis of one hairstyle, haar_edit with its default settings — with machine, threads and LibTorch
// version. Writes JSON and Markdown.
#include <spdlog/spdlog.h>
#include <sys/utsname.h>

#include <algorithm>
#include <chrono>
#include <fstream>
#include <nlohmann/json.hpp>

#include "bench_util.h"
#include "haar/core/app.h"
#include "haar/core/atomic_file.h"
#include "haar/core/config.h"
#include "haar/core/paths.h"
#include "haar/core/runtime.h"
#include "haar/data/synth.h"
#include "haar/data/synth_config.h"
#include "haar/diffusion/diffusion_model.h"
#include "haar/diffusion/edit.h"
#include "haar/diffusion/generate.h"
#include "haar/diffusion/hairstyle_files.h"
#include "haar/diffusion/upsample.h"
#include "haar/geometry/head_config.h"
#include "haar/geometry/mesh_query.h"
#include "haar/render/strand_renderer.h"
#include "haar/text/minilm.h"
#include "haar/text/text_transformer.h"
#include "haar/text/tokenizer.h"

namespace fs = std::filesystem;
using namespace haar;
using namespace haar::bench;

namespace {

UNetOptions unet_from(const fs::path& config) {
  ConfigReader root = ConfigReader::from_file(config);
  ConfigReader model = root.section("model", true);
  return read_unet_options(model.section("unet"));
}

std::string cpu_name() {
  std::ifstream in("/proc/cpuinfo");
  for (std::string line; std::getline(in, line);)
    if (line.rfind("model name", 0) == 0) return line.substr(line.find(':') + 2);
  return "unknown CPU";
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"bench_pipeline: the benchmark table of docs/benchmarks.md"};
  CommonOptions common;
  add_common_options(app, common);
  std::string model_dir = (data_dir() / "models" / "default").string(), json_out = "out/bench/pipeline.json", md_out = "out/bench/pipeline.md";
  int runs = 3, steps = 50;
  bool paper = true, edit = true;
  std::int64_t strands = 100000;
  app.add_option("--model", model_dir, "Model directory for the end-to-end run")->capture_default_str();
  app.add_option("--runs", runs, "Timed runs per micro-benchmark (median)")->capture_default_str();
  app.add_option("--steps", steps, "Sampling steps of the end-to-end run")->capture_default_str();
  app.add_option("--strands", strands, "Dense strands of the end-to-end run")->capture_default_str();
  app.add_option("--paper", paper, "Also time the paper-config U-Net (860 M parameters, ~3.5 GB)")->capture_default_str();
  app.add_option("--edit", edit, "Also time haar_edit with configs/edit.yaml's defaults on the end-to-end hairstyle (~2.5 min)")
      ->capture_default_str();
  app.add_option("--json", json_out, "JSON output")->capture_default_str();
  app.add_option("--md", md_out, "Markdown table output")->capture_default_str();
  return run_app(app, argc, argv, [&] {
    apply_common_options(common);
    keep_freed_memory();
    const torch::Device device(select_device(common.device));
    nlohmann::json j;
    utsname u{};
    uname(&u);
    j["machine"] = {{"cpu", cpu_name()},      {"cores", hardware_threads()}, {"threads", torch::get_num_threads()},
                    {"device", device.str()}, {"torch", torch_version()},    {"kernel", std::string(u.release)}};
    std::vector<std::pair<std::string, double>> rows;  // (what, seconds)

    // U-Net forward, batch 2 (one CFG pair), 32×32 guides, in fp32 and bf16 (with the relative error of bf16).
    for (const char* preset : {"cpu", "paper"}) {
      if (std::string(preset) == "paper" && !paper) continue;
      torch::manual_seed(0);
      UNet unet(unet_from(config_dir() / "diffusion" / (std::string(preset) + ".yaml")));
      randomise_zero_parameters(*unet);
      unet->to(device);
      unet->eval();
      torch::InferenceMode guard;
      const auto& o = unet->options();
      const torch::Tensor x = torch::randn({2, o.in_channels, 32, 32}, device), s = torch::full({2}, 1.0, device);
      const torch::Tensor ctx = torch::randn({2, 8, o.context_dim}, device);
      const double t32 = median_time(runs, [&] { unet->forward(x, s, ctx); });
      const torch::Tensor y32 = unet->forward(x, s, ctx);
      unet->set_precision(Precision::BF16);
      const double t16 = median_time(runs, [&] { unet->forward(x, s, ctx); });
      const double rel = (unet->forward(x, s, ctx) - y32).norm().item<double>() / y32.norm().item<double>();
      j["unet"][preset] = {{"fp32_s", t32}, {"bf16_s", t16}, {"bf16_relative_error", rel}};
      rows.push_back({std::string("U-Net forward, ") + preset + " config, batch 2, fp32", t32});
      rows.push_back({std::string("U-Net forward, ") + preset + " config, batch 2, bf16 (relative error " + fmt::format("{:.1e}", rel) + ")", t16});
    }

    // One prompt encoded, tokenizer included: the shipped frozen encoder beside the from-scratch 3-layer,
    // 128-wide transformer of the previous default (random weights: its cost does not depend on them).
    {
      MiniLMTextEncoder minilm(MiniLMTextEncoder::default_dir(), device);
      const std::vector<std::string> prompt{"long wavy hair with curtain bangs"};
      minilm.encode(prompt);
      const double t_minilm = median_time(runs, [&] { minilm.encode(prompt); });
      TextTransformerOptions o;
      o.vocab_size = minilm.tokenizer().size();
      o.width = 128, o.layers = 3, o.heads = 4, o.max_length = 48;
      TextTransformer scratch(o);
      scratch->to(device);
      scratch->eval();
      const auto encode_scratch = [&] {
        torch::InferenceMode guard;
        const TokenBatch b = minilm.tokenizer().batch(prompt, o.max_length);
        scratch->forward(b.ids.to(device), b.mask.to(device));
      };
      encode_scratch();
      const double t_scratch = median_time(runs, encode_scratch);
      j["text_encoding"] = {{"minilm_s", t_minilm}, {"transformer_s", t_scratch}, {"ratio", t_minilm / t_scratch}};
      rows.push_back({"text encoding, one prompt: all-MiniLM-L6-v2 (tokenizer + 6 layers × 384)", t_minilm});
      rows.push_back({fmt::format("text encoding, one prompt: the previous default's 3 × 128 transformer (MiniLM takes {:.1f}× as long)",
                                  t_minilm / t_scratch),
                      t_scratch});
    }

    // haar_sample end to end, split by stage.
    {
      const auto t0 = Clock::now();
      DiffusionModel model(model_dir, device);
      const Head head = load_configured_head({});
      const ScalpMap guides = guide_scalp(head, model.config().guide_resolution);
      const ScalpMap target = load_or_build_scalp_map(head.scalp, resolution_for_strands(head.scalp, strands), head_fingerprint(head));
      const HeadSdf sdf = load_or_build_head_sdf(head.mesh);
      const double t_load = since(t0);
      auto t1 = Clock::now();
      const TextCondition c = model.encode({"long wavy hair with curtain bangs"});
      const double t_text = since(t1);
      GenerateOptions g;
      g.steps = steps;
      t1 = Clock::now();
      const torch::Tensor z = sample_latents(*model.net(), c, {0}, g);
      const double t_denoise = since(t1);
      t1 = Clock::now();
      const LatentMap map = guide_latent_map(z[0], model.config().normalizer, guides);
      const Strands guide_strands = decode_latent_map(*model.vae(), guides, map, device);
      const double t_guides = since(t1);
      t1 = Clock::now();
      Strands dense = upsample_hairstyle(*model.vae(), map, guides, target, {}, device, strands);
      const double t_dense = since(t1);
      t1 = Clock::now();
      Strands pushed_guides = guide_strands;
      push_out_of_head(pushed_guides, sdf);
      push_out_of_head(dense, sdf);
      const double t_push = since(t1);
      t1 = Clock::now();
      write_hairstyle_files("out/bench/e2e", dense, pushed_guides, map, head, {"data", "png"}, {{"prompt", "bench"}});
      const double t_write = since(t1);
      const double total = since(t0);
      j["haar_sample"] = {
          {"load_s", t_load},     {"text_s", t_text},   {"denoise_s", t_denoise}, {"guides_s", t_guides}, {"upsample_decode_s", t_dense},
          {"push_out_s", t_push}, {"write_s", t_write}, {"total_s", total},       {"steps", steps},       {"strands", dense.num_strands()}};
      rows.push_back({"haar_sample end to end (" + std::to_string(steps) + " steps, " + std::to_string(dense.num_strands()) + " strands)", total});
      rows.push_back({"  · load model, scalp maps + head SDF", t_load});
      rows.push_back({"  · text encoding", t_text});
      rows.push_back({"  · denoising (CFG pair per step)", t_denoise});
      rows.push_back({"  · guide decoding", t_guides});
      rows.push_back({"  · upsampling + dense decoding", t_dense});
      rows.push_back({"  · pushing strands out of the head", t_push});
      rows.push_back({"  · writing .data + PNG (3 views)", t_write});

      // The paper-config network (random weights: no trained one ships) in bf16, through the same
      // sampling, upsampling, decoding (also bf16, as `haar_sample --precision bf16`) and push-out;
      // model loading is not part of this figure.
      if (paper) {
        ConfigReader root = ConfigReader::from_file(config_dir() / "diffusion" / "paper.yaml");
        const DiffusionModelConfig pc = read_diffusion_model_config(root.section("model", true));
        const WordPieceTokenizer tok(MiniLMTextEncoder::default_dir() / "vocab.txt");  // sizes the paper net's embedding
        torch::manual_seed(0);
        HaarDiffusion net(pc, tok.size());
        randomise_zero_parameters(*net);
        net->to(device);
        net->eval();
        net->unet->set_precision(Precision::BF16);
        auto tp = Clock::now();
        TextCondition pcond;
        {
          torch::NoGradGuard no_grad;
          pcond = encode_with_transformer(*net, tok, {"long wavy hair with curtain bangs"}, device);
        }
        const double p_text = since(tp);
        tp = Clock::now();
        const torch::Tensor pz = sample_latents(*net, pcond, {0}, g);
        const double p_denoise = since(tp);
        tp = Clock::now();
        model.vae()->set_decoder_precision(Precision::BF16);
        const DecodedHairstyle ph = decode_hairstyle(model, pz[0], guides, target, {}, strands, &sdf);
        model.vae()->set_decoder_precision(Precision::FP32);  // the rows below time fp32 decoding
        const double p_decode = since(tp);
        tp = Clock::now();
        write_hairstyle_files("out/bench/e2e_paper", ph.dense, ph.guides, ph.map, head, {"data", "png"}, {{"prompt", "bench"}});
        const double p_write = since(tp), p_total = p_text + p_denoise + p_decode + p_write;
        j["haar_sample_paper_bf16"] = {{"text_s", p_text},   {"denoise_s", p_denoise}, {"upsample_decode_s", p_decode},    {"write_s", p_write},
                                       {"total_s", p_total}, {"steps", steps},         {"strands", ph.dense.num_strands()}};
        rows.push_back({"haar_sample, paper config in bf16 (" + std::to_string(steps) + " steps, " + std::to_string(ph.dense.num_strands()) +
                            " strands; excl. model load)",
                        p_total});
        rows.push_back({"  · denoising (CFG pair per step, bf16)", p_denoise});
        const double rest = p_text + p_decode + p_write;
        rows.push_back({fmt::format("  · text + decoding + upsampling + push-out + writing ({:.1f} % of the total)", 100 * rest / p_total), rest});
      }

      // haar_edit as the tool runs it with configs/edit.yaml (issue #6: ≤ 3 min on 2 cores), on the hairstyle
      // above: inversion, fine-tuning, the α walk, then every state upsampled to the tool's 20k strands,
      // pushed out of the head and written.
      if (edit) {
        EditOptions eo = read_edit_options(ConfigReader::from_file(config_dir() / "edit.yaml").section("edit", true));
        check_edit_options(eo);
        use_model_prior_guidance(eo, model);
        eo.sampling.seed = common.seed;
        constexpr std::int64_t kEditStrands = 20000;
        const EditResult r = edit_latents(model, map, "short hair", eo);
        auto te = Clock::now();
        const ScalpMap edit_target = load_or_build_scalp_map(head.scalp, resolution_for_strands(head.scalp, kEditStrands), head_fingerprint(head));
        for (std::size_t i = 0; i < r.latents.size(); ++i) {
          const DecodedHairstyle h = decode_hairstyle(model, r.latents[i], guides, edit_target, {}, kEditStrands, &sdf);
          write_hairstyle_files("out/bench/edit/state_" + std::to_string(i), h.dense, h.guides, h.map, head, {"data", "png"}, {{"prompt", "bench"}});
        }
        const double e_states = since(te), e_total = r.seconds[0] + r.seconds[1] + r.seconds[2] + e_states;
        j["haar_edit"] = {{"inversion_s", r.seconds[0]},
                          {"finetune_s", r.seconds[1]},
                          {"walk_s", r.seconds[2]},
                          {"states_s", e_states},
                          {"total_s", e_total},
                          {"inversion_steps", eo.inversion_steps},
                          {"finetune_steps", eo.finetune ? eo.finetune_steps : 0},
                          {"states", r.latents.size()}};
        rows.push_back({fmt::format("haar_edit, configs/edit.yaml ({} inversion + {} fine-tuning steps, {} states of {}k strands; excl. model load)",
                                    eo.inversion_steps, eo.finetune ? eo.finetune_steps : 0, r.latents.size(), kEditStrands / 1000),
                        e_total});
        rows.push_back({"  · textual inversion", r.seconds[0]});
        rows.push_back({"  · fine-tuning a copy of the denoiser", r.seconds[1]});
        rows.push_back({fmt::format("  · the α walk ({} sampling runs)", r.latents.size()), r.seconds[2]});
        rows.push_back({"  · upsampling, decoding and writing the states", e_states});
      }

      // Components on their own.
      torch::InferenceMode guard;
      const torch::Tensor lat = torch::randn({100000, model.vae()->options().latent}, device);
      rows.push_back({"VAE decoding, 100k strands (batched 8192)", median_time(runs, [&] {
                        for (std::int64_t s = 0; s < lat.size(0); s += 8192)
                          model.vae()->decode(lat.slice(0, s, std::min<std::int64_t>(lat.size(0), s + 8192)));
                      })});
      rows.push_back({"head SDF build (once per head; then read from the cache)", median_time(runs, [&] { HeadSdf built(head.mesh); })});
      const torch::Tensor sim = torch::ones({guides.T, guides.T});
      rows.push_back({"upsampling latents to " + std::to_string(target.num_valid()) + " texels (mixed)",
                      median_time(runs, [&] { upsample_latent_map(map, sim, target, {}); })});
      RenderOptions ro;
      rows.push_back(
          {"render 1024², " + std::to_string(dense.num_strands()) + " strands", median_time(runs, [&] { render_hair(dense, &head.mesh, ro); })});
      const SynthConfig sc = read_synth_config(ConfigReader::from_file(config_dir() / "data" / "synth.yaml").section("synth"));
      const Synthesizer synth(head, sc);
      int k = 0;
      rows.push_back({"synthesis of one hairstyle", median_time(runs, [&] {
                        synth.grow(synth.draw_attributes(1, static_cast<std::uint64_t>(k)), 1, static_cast<std::uint64_t>(k));
                        ++k;
                      })});
    }

    for (const auto& [what, s] : rows) j["rows"].push_back({{"what", what}, {"seconds", s}});
    fs::create_directories(fs::path(json_out).parent_path());
    write_file_atomic(
        json_out, [&](std::ostream& o) { o << j.dump(2) << '\n'; }, false);
    write_file_atomic(
        md_out,
        [&](std::ostream& o) {
          o << "Machine: " << j["machine"]["cpu"].get<std::string>() << ", " << j["machine"]["cores"].get<int>() << " cores, "
            << j["machine"]["threads"].get<int>() << " LibTorch threads, device " << device.str() << ", LibTorch " << torch_version()
            << ".\n\n| what | time |\n| --- | --- |\n";
          for (const auto& [what, s] : rows)
            o << "| " << what << " | " << (s < 1 ? fmt::format("{:.1f} ms", 1000 * s) : fmt::format("{:.2f} s", s)) << " |\n";
        },
        false);
    for (const auto& [what, s] : rows) std::printf("%-64s %10.4f s\n", what.c_str(), s);
    return 0;
  });
}
