// Strand encoders: the reference 1-D ResNet-50 (strand-prior-reference.md §1.2, torchvision V1.5 layout:
// bias-free convs, stride on the 3-tap conv, 1x1 projection skip on each layer's first block) with the
// checkpoint's names under `encoder.`, and a small strided conv net for CPU training.
#include "haar/core/error.h"
#include "haar/models/strand_codec.h"
#include "haar/models/strand_pca.h"

namespace haar {

namespace {

namespace nn = torch::nn;

nn::Conv1d conv(int in, int out, int k, int stride) {
  return nn::Conv1d(nn::Conv1dOptions(in, out, k).stride(stride).padding(k / 2).bias(false));
}

struct BottleneckImpl : nn::Module {
  BottleneckImpl(int in, int planes, int stride) {
    conv1 = register_module("conv1", conv(in, planes, 1, 1));
    bn1 = register_module("bn1", nn::BatchNorm1d(planes));
    conv2 = register_module("conv2", conv(planes, planes, 3, stride));
    bn2 = register_module("bn2", nn::BatchNorm1d(planes));
    conv3 = register_module("conv3", conv(planes, 4 * planes, 1, 1));
    bn3 = register_module("bn3", nn::BatchNorm1d(4 * planes));
    if (stride != 1 || in != 4 * planes)
      downsample = register_module("downsample", nn::Sequential(conv(in, 4 * planes, 1, stride), nn::BatchNorm1d(4 * planes)));
  }
  torch::Tensor forward(const torch::Tensor& x) {
    torch::Tensor y = torch::relu(bn1(conv1(x)));
    y = torch::relu(bn2(conv2(y)));
    y = bn3(conv3(y));
    return torch::relu(y + (downsample ? downsample->forward(x) : x));
  }
  nn::Conv1d conv1{nullptr}, conv2{nullptr}, conv3{nullptr};
  nn::BatchNorm1d bn1{nullptr}, bn2{nullptr}, bn3{nullptr};
  nn::Sequential downsample{nullptr};
};
TORCH_MODULE(Bottleneck);

struct ResNet1dImpl : nn::Module {
  explicit ResNet1dImpl(int outputs) {
    conv1 = register_module("conv1", conv(3, 64, 3, 1));
    bn1 = register_module("bn1", nn::BatchNorm1d(64));
    const int blocks[4] = {3, 4, 6, 3};
    int in = 64;
    for (int l = 0; l < 4; ++l) {
      nn::Sequential layer;
      const int planes = 64 << l;
      for (int b = 0; b < blocks[l]; ++b) {
        layer->push_back(Bottleneck(in, planes, b == 0 && l > 0 ? 2 : 1));
        in = 4 * planes;
      }
      layers.push_back(register_module("layer" + std::to_string(l + 1), layer));
    }
    fc = register_module("fc", nn::Linear(in, outputs));
    // Kaiming-normal (fan_out, ReLU) convs and unit BN as torchvision; only matters when training.
    for (auto& m : modules(false)) {
      if (auto* c = m->as<nn::Conv1d>()) nn::init::kaiming_normal_(c->weight, 0.0, torch::kFanOut, torch::kReLU);
    }
  }
  torch::Tensor forward(const torch::Tensor& x) {
    torch::Tensor y = torch::relu(bn1(conv1(x)));
    y = torch::max_pool1d(y, 3, 2, 1);
    for (auto& layer : layers) y = layer->forward(y);
    return fc(y.mean(2));
  }
  nn::Conv1d conv1{nullptr};
  nn::BatchNorm1d bn1{nullptr};
  std::vector<nn::Sequential> layers;
  nn::Linear fc{nullptr};
};
TORCH_MODULE(ResNet1d);

class ResNetEncoder final : public StrandEncoder {
 public:
  explicit ResNetEncoder(const CodecOptions& o) : net_(register_module("encoder", ResNet1d(2 * o.latent))) {}
  torch::Tensor forward(const torch::Tensor& strands) override { return net_->forward(strands.transpose(1, 2)); }

 private:
  ResNet1d net_;
};

// Three stride-2 convs (100 -> 50 -> 25 -> 13 samples) and a linear head over the flattened features: the
// head sees where along the strand each feature is, which the ResNet's average pool throws away.
class ConvEncoder final : public StrandEncoder {
 public:
  explicit ConvEncoder(const CodecOptions& o) {
    const int c1 = std::max(16, o.width / 4), c2 = std::max(32, o.width / 2), c3 = o.width;
    net_ = register_module("net", nn::Sequential(nn::Conv1d(nn::Conv1dOptions(3, c1, 5).stride(2).padding(2)), nn::SiLU(),
                                                 nn::Conv1d(nn::Conv1dOptions(c1, c2, 5).stride(2).padding(2)), nn::SiLU(),
                                                 nn::Conv1d(nn::Conv1dOptions(c2, c3, 3).stride(2).padding(1)), nn::SiLU()));
    int len = o.points;
    for (int s = 0; s < 3; ++s) len = (len + 1) / 2;
    head_ = register_module("head", nn::Linear(c3 * len, 2 * o.latent));
  }
  torch::Tensor forward(const torch::Tensor& strands) override {
    return head_->forward(net_->forward(strands.transpose(1, 2)).flatten(1));
  }

 private:
  nn::Sequential net_{nullptr};
  nn::Linear head_{nullptr};
};

}  // namespace

std::shared_ptr<StrandEncoder> make_strand_encoder(const std::string& kind, const CodecOptions& o) {
  if (kind == "resnet50") return std::make_shared<ResNetEncoder>(o);
  if (kind == "conv") return std::make_shared<ConvEncoder>(o);
  if (kind == "pca") return std::make_shared<PcaEncoder>(o);
  throw ConfigError("strand encoder '" + kind + "' is not one of {resnet50, conv, pca}");
}

}  // namespace haar
