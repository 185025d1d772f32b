#include "haar/models/strand_vae.h"

#include "haar/core/config.h"
#include "haar/core/error.h"
#include "haar/core/safetensors.h"
#include "haar/io/checkpoint_torch.h"
#include "haar/io/torch_checkpoint.h"
#include "haar/models/module_state.h"
#include "haar/models/strand_pca.h"

namespace haar {

StrandVAEOptions read_strand_vae_options(ConfigReader c) {
  StrandVAEOptions o;
  o.encoder = c.get_choice("encoder", o.encoder, {"conv", "resnet50", "pca"});
  o.decoder = c.get_choice("decoder", o.decoder, {"mlp", "siren", "pca"});
  if ((o.encoder == "pca") != (o.decoder == "pca"))
    c.fail("decoder", "pca is one basis shared by encoder and decoder; set both to pca or neither (got " + o.encoder + " + " + o.decoder + ")");
  o.latent = c.get_in_range("latent", o.latent, 1, 4096);
  o.points = c.get_in_range("points", o.points, 3, 4096);
  o.encoder_width = c.get_in_range("encoder_width", o.encoder_width, 8, 8192);
  o.decoder_width = c.get_in_range("decoder_width", o.decoder_width, 8, 8192);
  o.decoder_layers = c.get_in_range("decoder_layers", o.decoder_layers, 1, 64);
  o.input_scale = c.get_in_range("input_scale", o.input_scale, 1e-3, 1e6);
  if (o.encoder == "pca")
    if (const std::string why = pca_latent_problem(o.latent, o.points); !why.empty()) c.fail("latent", why);
  c.finish();
  return o;
}

StrandVAEImpl::StrandVAEImpl(const StrandVAEOptions& o) : options_(o) {
  CodecOptions enc{o.latent, o.points, o.encoder_width, 0};
  // The reference SIREN is 8 x 256 whatever the MLP settings say.
  CodecOptions dec = o.decoder == "siren" ? CodecOptions{o.latent, o.points, 256, 8}
                                          : CodecOptions{o.latent, o.points, o.decoder_width, o.decoder_layers};
  encoder_ = register_module("encoder", make_strand_encoder(o.encoder, enc));
  decoder_ = register_module("decoder", make_strand_decoder(o.decoder, dec));
}

std::pair<torch::Tensor, torch::Tensor> StrandVAEImpl::encode(const torch::Tensor& strands) {
  if (strands.dim() != 3 || strands.size(1) != options_.points || strands.size(2) != 3)
    throw ShapeError("strand VAE: expected strands [B, " + std::to_string(options_.points) + ", 3], got " +
                     c10::str(strands.sizes()));
  const torch::Tensor out = encoder_->forward(strands * options_.input_scale);
  auto halves = out.chunk(2, 1);
  return {halves[0], halves[1]};
}

torch::Tensor StrandVAEImpl::decode(const torch::Tensor& z) {
  if (z.dim() != 2 || z.size(1) != options_.latent)
    throw ShapeError("strand VAE: expected latents [B, " + std::to_string(options_.latent) + "], got " +
                     c10::str(z.sizes()));
  // The decoder runs in its weights' dtype; the prefix sum is always float32, since bf16 rounding would
  // pile up along the strand.
  const torch::Tensor segments = decoder_->forward(z.to(decoder_dtype_)).to(torch::kFloat) / options_.input_scale;
  return torch::cat({torch::zeros({z.size(0), 1, 3}, segments.options()), segments.cumsum(1)}, 1);
}

void StrandVAEImpl::set_decoder_precision(Precision p) {
  if (options_.decoder != "mlp") return;
  decoder_dtype_ = p == Precision::BF16 ? torch::kBFloat16 : torch::kFloat;
  decoder_->to(decoder_dtype_);
}

StrandVAEOutput StrandVAEImpl::forward(const torch::Tensor& strands, const torch::Tensor& noise) {
  StrandVAEOutput out;
  std::tie(out.mu, out.logvar) = encode(strands);
  if (noise.defined() && !noise.sizes().equals(out.mu.sizes()))
    throw ShapeError("strand VAE: noise must be " + c10::str(out.mu.sizes()) + ", got " + c10::str(noise.sizes()));
  out.z = noise.defined() ? out.mu + torch::exp(0.5 * out.logvar) * noise : out.mu;
  out.recon = decode(out.z);
  return out;
}

double StrandVAEImpl::fit_pca(const torch::Tensor& strands) {
  if (!is_pca())
    throw ConfigError("strand VAE: fit_pca needs model.encoder and model.decoder pca, not " + options_.encoder + " + " + options_.decoder);
  if (strands.dim() != 3 || strands.size(1) != options_.points || strands.size(2) != 3)
    throw ShapeError("strand VAE: expected strands [N, " + std::to_string(options_.points) + ", 3] to fit, got " + c10::str(strands.sizes()));
  const StrandPcaBasis basis = fit_pca_basis((strands.slice(1, 1) * options_.input_scale).reshape({strands.size(0), -1}), options_.latent);
  std::dynamic_pointer_cast<PcaEncoder>(encoder_)->set_basis(basis);
  std::dynamic_pointer_cast<PcaDecoder>(decoder_)->set_basis(basis);
  return basis.total_variance > 0 ? basis.variance.sum().item<double>() / basis.total_variance : 1.0;
}

void load_strand_prior(StrandVAE& model, const Checkpoint& ckpt, const std::string& source) {
  const StrandVAEOptions& o = model->options();
  if (o.encoder != "resnet50" || o.decoder != "siren")
    throw ConfigError("load_strand_prior: the published prior needs model.encoder: resnet50 and model.decoder: siren");
  if (o.input_scale != 1.0)
    throw ConfigError(source + ": the published strand prior works in metres; set model.input_scale: 1 (got " + std::to_string(o.input_scale) + ")");
  for (const char* part : {"encoder", "decoder"}) {
    const auto tensors = ckpt.sub(part);
    if (tensors.empty()) throw IoError(source + ": no '" + std::string(part) + "' state dict; is this strand_ckpt.pth?");
    load_state_dict(*model->named_children()[part], tensors, source + " [" + part + "]");
  }
}

void load_strand_prior(StrandVAE& model, const std::filesystem::path& checkpoint) {
  load_strand_prior(model, read_torch_checkpoint(checkpoint), checkpoint.string());
}

}  // namespace haar

namespace haar {

std::string strand_vae_options_difference(const StrandVAEOptions& recorded, const StrandVAEOptions& actual) {
  const auto differ = [](const std::string& key, const std::string& have, const std::string& want) {
    return have == want ? std::string() : key + " is " + have + ", not " + want;
  };
  for (const std::string& d :
       {differ("encoder", actual.encoder, recorded.encoder), differ("decoder", actual.decoder, recorded.decoder),
        differ("latent", std::to_string(actual.latent), std::to_string(recorded.latent)),
        differ("points", std::to_string(actual.points), std::to_string(recorded.points)),
        differ("encoder_width", std::to_string(actual.encoder_width), std::to_string(recorded.encoder_width)),
        differ("decoder_width", std::to_string(actual.decoder_width), std::to_string(recorded.decoder_width)),
        differ("decoder_layers", std::to_string(actual.decoder_layers), std::to_string(recorded.decoder_layers)),
        differ("input_scale", std::to_string(actual.input_scale), std::to_string(recorded.input_scale))})
    if (!d.empty()) return d;
  return "";
}

void save_strand_vae(const std::filesystem::path& path, StrandVAE& model) {
  const TensorMap tensors = named_state(*model);
  const StrandVAEOptions& o = model->options();
  write_safetensors(path, tensors,
                    {{"haar.kind", "strand_vae"}, {"encoder", o.encoder}, {"decoder", o.decoder},
                     {"latent", std::to_string(o.latent)}, {"points", std::to_string(o.points)},
                     {"encoder_width", std::to_string(o.encoder_width)}, {"decoder_width", std::to_string(o.decoder_width)},
                     {"decoder_layers", std::to_string(o.decoder_layers)}, {"input_scale", std::to_string(o.input_scale)}});
}

StrandVAE load_strand_vae(const std::filesystem::path& path) {
  Metadata meta;
  const TensorMap tensors = read_safetensors(path, &meta);
  if (meta["haar.kind"] != "strand_vae") throw IoError(path.string() + ": not a haar strand VAE file (no haar.kind = strand_vae)");
  StrandVAEOptions o;
  try {
    o.encoder = meta.at("encoder");
    o.decoder = meta.at("decoder");
    o.latent = std::stoi(meta.at("latent"));
    o.points = std::stoi(meta.at("points"));
    o.encoder_width = std::stoi(meta.at("encoder_width"));
    o.decoder_width = std::stoi(meta.at("decoder_width"));
    o.decoder_layers = std::stoi(meta.at("decoder_layers"));
    o.input_scale = std::stod(meta.at("input_scale"));
  } catch (const std::exception& e) {
    throw IoError(path.string() + ": incomplete strand VAE metadata (" + e.what() + ")");
  }
  StrandVAE model(o);
  restore_state(*model, tensors, "", path);
  model->eval();
  return model;
}

}  // namespace haar
