#include "haar/train/gradient_buckets.h"

namespace haar {

GradientBuckets::GradientBuckets(std::vector<torch::Tensor> parameters, ProcessGroup& group, std::int64_t bucket_bytes)
    : parameters_(std::move(parameters)), slots_(parameters_.size()), group_(group) {
  torch::NoGradGuard no_grad;
  std::vector<std::size_t> order;
  for (std::size_t i = parameters_.size(); i-- > 0;)
    if (parameters_[i].requires_grad()) order.push_back(i);
  std::int64_t bytes = 0, numel = 0;
  const auto close = [&] {
    if (buckets_.empty() || buckets_.back().flat.defined()) return;
    const torch::Tensor& first = parameters_[buckets_.back().members.front()];
    buckets_.back().flat = torch::zeros({numel}, first.options().requires_grad(false));
    bytes = numel = 0;
  };
  for (const std::size_t i : order) {
    const torch::Tensor& p = parameters_[i];
    const bool other_dtype = !buckets_.empty() && !buckets_.back().flat.defined() &&
                             parameters_[buckets_.back().members.front()].scalar_type() != p.scalar_type();
    if (other_dtype || (bytes > 0 && bytes + static_cast<std::int64_t>(p.nbytes()) > bucket_bytes)) close();
    if (buckets_.empty() || buckets_.back().flat.defined()) buckets_.emplace_back();
    slots_[i].bucket = buckets_.size() - 1;
    slots_[i].offset = numel;
    buckets_.back().members.push_back(i);
    bytes += static_cast<std::int64_t>(p.nbytes());
    numel += p.numel();
  }
  close();
  for (const std::size_t i : order)
    slots_[i].hook = parameters_[i].register_hook([this, i](const torch::Tensor& grad) { on_gradient(i, grad); });
}

GradientBuckets::~GradientBuckets() {
  for (std::size_t i = 0; i < parameters_.size(); ++i)
    if (parameters_[i].requires_grad()) parameters_[i].remove_hook(slots_[i].hook);
}

void GradientBuckets::arm(bool armed) {
  std::lock_guard<std::mutex> lock(mutex_);
  armed_ = armed;
  if (!armed) return;
  for (Slot& s : slots_) s.ready = false;
  for (Bucket& b : buckets_) {
    b.pending = b.members.size();
    b.work.reset();
  }
  next_launch_ = 0;
}

void GradientBuckets::copy_in(std::size_t index, const torch::Tensor& grad) {
  const Slot& s = slots_[index];
  const torch::Tensor& p = parameters_[index];
  torch::Tensor view = buckets_[s.bucket].flat.narrow(0, s.offset, p.numel());
  // The hook sees this backward's contribution; earlier micro-batches of the step are already in .grad.
  const torch::Tensor& earlier = p.grad();
  if (grad.defined() && earlier.defined())
    view.copy_((earlier + grad).reshape(-1));
  else if (grad.defined())
    view.copy_(grad.reshape(-1));
  else if (earlier.defined())
    view.copy_(earlier.reshape(-1));
  else
    view.zero_();
}

void GradientBuckets::on_gradient(std::size_t index, const torch::Tensor& grad) {
  torch::NoGradGuard no_grad;
  std::lock_guard<std::mutex> lock(mutex_);
  if (!armed_ || slots_[index].ready) return;
  copy_in(index, grad);
  slots_[index].ready = true;
  --buckets_[slots_[index].bucket].pending;
  launch_ready();
}

void GradientBuckets::launch_ready() {
  while (next_launch_ < buckets_.size() && buckets_[next_launch_].pending == 0) {
    Bucket& b = buckets_[next_launch_++];
    b.work = group_.all_reduce_async(b.flat);
  }
}

void GradientBuckets::finish() {
  torch::NoGradGuard no_grad;
  std::lock_guard<std::mutex> lock(mutex_);
  // Which parameters had a gradient on any rank: those no rank used stay as they are.
  std::vector<float> used_here(parameters_.size(), 0.f);
  for (std::size_t i = 0; i < parameters_.size(); ++i)
    if (slots_[i].ready || parameters_[i].grad().defined()) used_here[i] = 1.f;
  // Parameters this backward did not reach contribute what they hold (earlier micro-batches, or zero).
  for (std::size_t i = 0; i < parameters_.size(); ++i) {
    Slot& s = slots_[i];
    if (!parameters_[i].requires_grad() || s.ready) continue;
    copy_in(i, torch::Tensor());
    s.ready = true;
    --buckets_[s.bucket].pending;
  }
  launch_ready();
  const torch::Device device = buckets_.empty() ? torch::Device(torch::kCPU) : buckets_.front().flat.device();
  torch::Tensor used = torch::tensor(used_here).to(device);
  for (Bucket& b : buckets_) group_.wait(b.work, "the gradient all-reduce");
  group_.all_reduce(used, Reduction::Sum, "the gradient all-reduce");
  used = used.cpu().contiguous();
  const float* used_anywhere = used.data_ptr<float>();
  const double inv = 1.0 / group_.size();
  for (Bucket& b : buckets_) {
    b.flat.mul_(inv);
    for (const std::size_t i : b.members) {
      if (used_anywhere[i] == 0.f) continue;
      torch::Tensor& p = parameters_[i];
      const torch::Tensor mean = b.flat.narrow(0, slots_[i].offset, p.numel()).view(p.sizes());
      if (p.grad().defined())
        p.mutable_grad().copy_(mean);
      else
        p.mutable_grad() = mean.clone();
    }
    b.work.reset();
  }
  armed_ = false;
}

}  // namespace haar
