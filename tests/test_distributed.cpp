// Data parallelism's parts (issue 36): the launch environment, the rendezvous and its refusals, the
// collectives and the bucketed gradient average, with two ranks as two threads on loopback. The trainers
// across processes are tested by tests/check_data_parallel.sh.
#include <catch2/catch.hpp>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <functional>
#include <future>
#include <map>
#include <string>
#include <thread>

#include "haar/core/error.h"
#include "haar/train/gradient_buckets.h"
#include "haar/train/local_launch.h"
#include "haar/train/process_group.h"
#include "torch_test_util.h"

namespace {

using Env = std::map<std::string, std::string>;

std::optional<haar::LaunchEnvironment> parse(const Env& env) {
  return haar::launch_environment([&](const char* name) -> const char* {
    const auto it = env.find(name);
    return it == env.end() ? nullptr : it->second.c_str();
  });
}

haar::LaunchEnvironment loopback(int rank, int world, int port) {
  haar::LaunchEnvironment e;
  e.rank = e.local_rank = rank;
  e.world_size = e.local_world_size = world;
  e.master_addr = "127.0.0.1";
  e.master_port = port;
  e.launcher = "torchrun";
  return e;
}

constexpr std::chrono::milliseconds kTimeout{20000};

// Runs `body(group)` as ranks 0 and 1 of a loopback group, rank 1 on a thread; returns rank 1's result.
template <typename R>
std::pair<R, R> two_ranks(const std::function<R(haar::ProcessGroup&)>& body, const std::string& fingerprint1 = "config") {
  const int port = haar::free_tcp_port("127.0.0.1");
  std::future<R> other = std::async(std::launch::async, [&] {
    haar::ProcessGroup g(loopback(1, 2, port), torch::kCPU, kTimeout, fingerprint1);
    return body(g);
  });
  haar::ProcessGroup g(loopback(0, 2, port), torch::kCPU, kTimeout, "config");
  R mine = body(g);
  return {mine, other.get()};
}

}  // namespace

TEST_CASE("launch environment: torchrun's variables, SLURM's, and one-line refusals", "[distributed]") {
  CHECK_FALSE(parse({}).has_value());
  CHECK(parse({{"RANK", "0"}, {"WORLD_SIZE", "1"}, {"MASTER_ADDR", "a"}, {"MASTER_PORT", "1"}})->world_size == 1);  // a group of one
  const auto t = parse({{"RANK", "3"}, {"WORLD_SIZE", "8"}, {"LOCAL_RANK", "1"}, {"LOCAL_WORLD_SIZE", "2"},
                        {"MASTER_ADDR", "node0"}, {"MASTER_PORT", "29501"}, {"TORCHELASTIC_USE_AGENT_STORE", "True"},
                        {"TORCHELASTIC_RESTART_COUNT", "2"}});
  REQUIRE(t.has_value());
  CHECK(t->rank == 3);
  CHECK(t->world_size == 8);
  CHECK(t->local_rank == 1);
  CHECK(t->local_world_size == 2);
  CHECK(t->master_addr == "node0");
  CHECK(t->master_port == 29501);
  CHECK(t->agent_store);
  CHECK(t->restart == "2");
  const auto s = parse({{"SLURM_PROCID", "5"}, {"SLURM_NTASKS", "8"}, {"SLURM_LOCALID", "1"}, {"SLURM_NTASKS_PER_NODE", "4(x2)"},
                        {"MASTER_ADDR", "n1"}, {"MASTER_PORT", "1234"}});
  REQUIRE(s.has_value());
  CHECK(s->launcher == "SLURM");
  CHECK(s->rank == 5);
  CHECK(s->local_rank == 1);
  CHECK(s->local_world_size == 4);
  CHECK_FALSE(s->agent_store);
  // torchrun's variables win over SLURM's (torchrun inside an allocation).
  CHECK(parse({{"RANK", "1"}, {"WORLD_SIZE", "2"}, {"SLURM_PROCID", "0"}, {"SLURM_NTASKS", "1"}, {"MASTER_ADDR", "a"}, {"MASTER_PORT", "1"}})->rank == 1);
  CHECK_FALSE(parse({{"SLURM_PROCID", "0"}, {"SLURM_NTASKS", "1"}}).has_value());  // one task (sbatch without srun): one process
  using Catch::Contains;
  CHECK_THROWS_WITH(parse({{"RANK", "1"}}), Contains("RANK is set but WORLD_SIZE is not"));
  CHECK_THROWS_WITH(parse({{"RANK", "2"}, {"WORLD_SIZE", "2"}}), Contains("RANK=2 must be below the world size 2"));
  CHECK_THROWS_WITH(parse({{"RANK", "x"}, {"WORLD_SIZE", "2"}}), Contains("RANK=x: expected a whole number"));
  CHECK_THROWS_WITH(parse({{"RANK", "0"}, {"WORLD_SIZE", "2"}, {"MASTER_PORT", "1"}}), Contains("MASTER_ADDR is not set"));
  CHECK_THROWS_WITH(parse({{"SLURM_PROCID", "0"}, {"SLURM_NTASKS", "2"}}), Contains("scontrol show hostnames"));
  CHECK_THROWS_AS(parse({{"RANK", "0"}, {"WORLD_SIZE", "2"}, {"MASTER_ADDR", "a"}, {"MASTER_PORT", "70000"}}), haar::ConfigError);
}

TEST_CASE("tensor_checksum changes with one flipped bit and with tensors trading places", "[distributed]") {
  const torch::Tensor a = torch::randn({1000}), b = torch::randn({7, 3});
  const std::int64_t base = haar::tensor_checksum({a, b});
  CHECK(base == haar::tensor_checksum({a.clone(), b.clone()}));
  torch::Tensor flipped = a.clone();
  flipped.view(torch::kInt).index_put_({123}, flipped.view(torch::kInt)[123].bitwise_xor(1));  // the lowest mantissa bit of one value
  CHECK(haar::tensor_checksum({flipped, b}) != base);
  CHECK(haar::tensor_checksum({b, a}) != base);
  CHECK(haar::tensor_checksum({torch::tensor({true, false}), torch::tensor({1, 2}, torch::kLong)}) != 0);
}

TEST_CASE("two ranks: broadcast, all-reduce and a bucketed gradient average equal to one process", "[distributed]") {
  // Each rank's model starts differently (the seeds race between the threads, which does not matter: the
  // broadcast makes them rank 0's); after backward on each
  // rank's half of a batch the gradients are the mean, which is the whole batch's gradient.
  const auto body = [](haar::ProcessGroup& g) {
    torch::manual_seed(100 + g.rank());
    torch::nn::Sequential net(torch::nn::Linear(6, 5), torch::nn::Tanh(), torch::nn::Linear(5, 3));
    torch::nn::Linear unused(2, 2);  // a parameter no rank uses keeps an undefined gradient
    std::vector<torch::Tensor> params = net->parameters();
    for (const auto& p : unused->parameters()) params.push_back(p);
    for (torch::Tensor p : params) {
      torch::Tensor d = p.detach();
      g.broadcast(d, "test broadcast");
    }
    // The same batch on both ranks without the (process-wide, shared by the threads) generator.
    const torch::Tensor x = torch::sin(torch::arange(48, torch::kFloat).view({8, 6}) * 0.37);
    const torch::Tensor y = torch::cos(torch::arange(24, torch::kFloat).view({8, 3}) * 0.91);
    // Expected: one process, whole batch, two micro-batches of 4 accumulated with weight 1/2.
    std::vector<torch::Tensor> expected;
    {
      for (auto& p : params) p.mutable_grad() = torch::Tensor();
      for (int m = 0; m < 2; ++m) (0.5 * (net->forward(x.slice(0, 4 * m, 4 * m + 4)) - y.slice(0, 4 * m, 4 * m + 4)).pow(2).mean()).backward();
      for (auto& p : net->parameters()) expected.push_back(p.grad().clone());
    }
    for (auto& p : params) p.mutable_grad() = torch::Tensor();
    haar::GradientBuckets buckets(params, g, 64);  // 64 bytes: several buckets
    CHECK(buckets.size() >= 3);
    // This rank's rows of each micro-batch: 2 of 4.
    for (int m = 0; m < 2; ++m) {
      buckets.arm(m == 1);
      const std::int64_t s = 4 * m + 2 * g.rank();
      (0.5 * (net->forward(x.slice(0, s, s + 2)) - y.slice(0, s, s + 2)).pow(2).mean()).backward();
    }
    buckets.finish();
    double worst = 0;
    const auto got = net->parameters();
    for (std::size_t i = 0; i < got.size(); ++i) worst = std::max(worst, (got[i].grad() - expected[i]).abs().max().item<double>());
    CHECK(worst < 1e-6);
    CHECK_FALSE(unused->weight.grad().defined());
    torch::Tensor top = torch::tensor({static_cast<double>(g.rank()), 5.0 - g.rank()}, torch::kDouble);
    g.all_reduce(top, haar::Reduction::Max, "test max");
    CHECK(top[0].item<double>() == 1.0);
    CHECK(top[1].item<double>() == 5.0);
    return haar::tensor_checksum(got) + haar::tensor_checksum({got[0].grad(), got[1].grad(), got[2].grad(), got[3].grad()});
  };
  const auto [rank0, rank1] = two_ranks<std::int64_t>(body);
  CHECK(rank0 == rank1);  // parameters and averaged gradients bit-identical on both ranks
}

TEST_CASE("rendezvous refuses a different config, a missing rank and a port in use", "[distributed]") {
  using Catch::Contains;
  // Different configs: both ranks refuse, naming the other.
  const auto refused = [](haar::ProcessGroup&) { return 0; };
  CHECK_THROWS_WITH(two_ranks<int>(refused, "another config"), Contains("runs another config or world size"));
  // WORLD_SIZE=2 with one rank started.
  const int port = haar::free_tcp_port("127.0.0.1");
  CHECK_THROWS_WITH(haar::ProcessGroup(loopback(0, 2, port), torch::kCPU, std::chrono::milliseconds(1500), "c"),
                    Contains("only 1 of WORLD_SIZE=2 ranks joined"));
  // A port something else listens on.
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_ANY);
  REQUIRE(::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0);
  REQUIRE(::listen(fd, 1) == 0);
  socklen_t len = sizeof a;
  REQUIRE(::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len) == 0);
  CHECK_THROWS_WITH(haar::ProcessGroup(loopback(0, 2, ntohs(a.sin_port)), torch::kCPU, std::chrono::milliseconds(1500), "c"),
                    Contains("is in use on this machine"));
  ::close(fd);
}

TEST_CASE("CUDA: a group of one on the GPU uses NCCL, and its bucketed average is the gradient", "[cuda][distributed]") {
  if (!haar::testing::cuda_visible()) return;
  const torch::Device gpu(torch::kCUDA, 0);
  haar::ProcessGroup g(loopback(0, 1, haar::free_tcp_port("127.0.0.1")), gpu, kTimeout, "config");
  CHECK(std::string(g.backend_name()) == "nccl");
  torch::Tensor t = torch::arange(5, torch::TensorOptions().dtype(torch::kFloat).device(gpu));
  g.all_reduce(t, haar::Reduction::Sum, "test sum");
  g.broadcast(t, "test broadcast");
  CHECK(torch::equal(t.cpu(), torch::arange(5, torch::kFloat)));
  torch::nn::Linear net(4, 3);
  net->to(gpu);
  haar::GradientBuckets buckets(net->parameters(), g, 16);
  buckets.arm(true);
  const torch::Tensor x = torch::ones({2, 4}, gpu);
  net->forward(x).pow(2).sum().backward();
  const torch::Tensor expected = net->weight.grad().clone();  // autograd's own, before the average writes back
  buckets.finish();
  CHECK(torch::allclose(net->weight.grad(), expected));
}
