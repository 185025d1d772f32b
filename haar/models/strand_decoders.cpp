// Strand decoders. The reference is Neural Haircut's (strand-prior-reference.md §1.4): per strand, a ReLU modulator fed the
// latent at every layer scales the activations of a SIREN evaluated at 99 coordinates t ∈ [−1, 1]:
//   m_1 = ReLU(A_1 z + a_1),  m_i = ReLU(A_i [m_{i−1}; z] + a_i)
//   h_1 = sin(ω₀ (W_1 t + b_1)) ⊙ m_1,  h_i = sin(ω (W_i h_{i−1} + b_i)) ⊙ m_i,  d = W_9 h_8 + b_9.
// Names: wrapper.grid, wrapper.net.layers.N.{weight,bias}, wrapper.net.last_layer.*, wrapper.modulator.layers.N.0.*
#include <cmath>

#include "haar/core/error.h"
#include "haar/models/strand_codec.h"
#include "haar/models/strand_pca.h"

namespace haar {
namespace {

struct SineNetImpl : torch::nn::Module {
  SineNetImpl(const CodecOptions& o) {
    layers = register_module("layers", torch::nn::ModuleList());
    for (int i = 0; i < o.layers; ++i) layers->push_back(torch::nn::Linear(i == 0 ? 1 : o.width, o.width));
    last_layer = register_module("last_layer", torch::nn::Linear(o.width, 3));
  }
  torch::nn::ModuleList layers{nullptr};
  torch::nn::Linear last_layer{nullptr};
};
TORCH_MODULE(SineNet);

struct ModulatorImpl : torch::nn::Module {
  ModulatorImpl(const CodecOptions& o) {
    layers = register_module("layers", torch::nn::ModuleList());
    for (int i = 0; i < o.layers; ++i)
      layers->push_back(torch::nn::Sequential(torch::nn::Linear(i == 0 ? o.latent : o.width + o.latent, o.width),
                                              torch::nn::ReLU()));
  }
  torch::nn::ModuleList layers{nullptr};
};
TORCH_MODULE(Modulator);

struct SirenWrapperImpl : torch::nn::Module {
  SirenWrapperImpl(const CodecOptions& o) {
    net = register_module("net", SineNet(o));
    modulator = register_module("modulator", Modulator(o));
    grid = register_buffer("grid", torch::linspace(-1.0, 1.0, o.points - 1).unsqueeze(1));
  }
  SineNet net{nullptr};
  Modulator modulator{nullptr};
  torch::Tensor grid;
};
TORCH_MODULE(SirenWrapper);

constexpr double kW0 = 1.0, kW0Initial = 30.0;

class SirenDecoder final : public StrandDecoder {
 public:
  explicit SirenDecoder(const CodecOptions& o) : wrapper_(register_module("wrapper", SirenWrapper(o))) {
    // SIREN init (Sitzmann et al.): first layer U(±1/fan_in), others U(±sqrt(6/fan_in)/ω), biases alike.
    torch::NoGradGuard no_grad;
    auto& layers = *wrapper_->net->layers;
    for (std::size_t i = 0; i < layers.size(); ++i) {
      auto* lin = layers[i]->as<torch::nn::Linear>();
      const double fan_in = static_cast<double>(lin->weight.size(1));
      const double bound = i == 0 ? 1.0 / fan_in : std::sqrt(6.0 / fan_in) / kW0;
      lin->weight.uniform_(-bound, bound);
      lin->bias.uniform_(-bound, bound);
    }
    const double bound = std::sqrt(6.0 / static_cast<double>(o.width)) / kW0;
    wrapper_->net->last_layer->weight.uniform_(-bound, bound);
    wrapper_->net->last_layer->bias.uniform_(-bound, bound);
  }

  torch::Tensor forward(const torch::Tensor& z) override {
    auto& sine = *wrapper_->net->layers;
    auto& mod = *wrapper_->modulator->layers;
    torch::Tensor h = wrapper_->grid.to(z.dtype()).unsqueeze(0);  // [1, S, 1], broadcast over the batch
    torch::Tensor m;
    for (std::size_t i = 0; i < sine.size(); ++i) {
      m = mod[i]->as<torch::nn::Sequential>()->forward(i == 0 ? z : torch::cat({m, z}, 1));
      const double w = i == 0 ? kW0Initial : kW0;
      h = torch::sin(w * sine[i]->as<torch::nn::Linear>()->forward(h)) * m.unsqueeze(1);
    }
    return wrapper_->net->last_layer->forward(h);
  }

 private:
  SirenWrapper wrapper_;
};

// One MLP pass from the latent to every segment: the cost of a strand is a few dense layers instead of
// the SIREN's 99 evaluations of 8 layers, which is what makes decoding 100k strands take a fraction of a
// second. Zero-initialising the output layer starts training from a zero-length strand rather than noise.
class MlpDecoder final : public StrandDecoder {
 public:
  explicit MlpDecoder(const CodecOptions& o) : segments_(o.points - 1) {
    torch::nn::Sequential seq;
    int in = o.latent;
    for (int i = 0; i < o.layers; ++i) {
      seq->push_back(torch::nn::Linear(in, o.width));
      seq->push_back(torch::nn::SiLU());
      in = o.width;
    }
    auto out = torch::nn::Linear(in, 3 * segments_);
    torch::NoGradGuard no_grad;
    out->weight.zero_();
    out->bias.zero_();
    seq->push_back(out);
    mlp_ = register_module("mlp", seq);
  }

  torch::Tensor forward(const torch::Tensor& z) override {
    return mlp_->forward(z).view({z.size(0), segments_, 3});
  }

 private:
  int64_t segments_;
  torch::nn::Sequential mlp_{nullptr};
};

}  // namespace

std::shared_ptr<StrandDecoder> make_strand_decoder(const std::string& kind, const CodecOptions& o) {
  if (kind == "siren") return std::make_shared<SirenDecoder>(o);
  if (kind == "mlp") return std::make_shared<MlpDecoder>(o);
  if (kind == "pca") return std::make_shared<PcaDecoder>(o);
  throw ConfigError("strand decoder '" + kind + "' is not one of {siren, mlp, pca}");
}

}  // namespace haar
