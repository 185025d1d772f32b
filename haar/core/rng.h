#pragma once
// Reproducible randomness: every random draw uses a generator derived from (seed, purpose, index), so
// item i of a run with seed s is the same whatever else ran before it or in parallel with it.
#include <cstdint>
#include <random>
#include <string_view>

namespace haar {

// SplitMix64 finaliser: a bijective 64-bit mix with good avalanche, used to decorrelate derived seeds.
constexpr std::uint64_t mix64(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

// The top 24 bits of a hash as a float in [0, 1): a stateless draw where a generator stream would
// couple unrelated items (per clump, per zig-zag cycle, per strand look).
constexpr float unit_float(std::uint64_t h) { return static_cast<float>(h >> 40) * (1.f / 16777216.f); }

// FNV-1a over the purpose string, so purposes ("jitter", "synth/curl") name independent streams.
constexpr std::uint64_t hash_purpose(std::string_view s) {
  std::uint64_t h = 0xCBF29CE484222325ull;
  for (char c : s) h = (h ^ static_cast<unsigned char>(c)) * 0x100000001B3ull;
  return h;
}

constexpr std::uint64_t derive_seed(std::uint64_t seed, std::string_view purpose, std::uint64_t index = 0) {
  return mix64(mix64(seed ^ hash_purpose(purpose)) + index);
}

using Rng = std::mt19937_64;

inline Rng make_rng(std::uint64_t seed, std::string_view purpose, std::uint64_t index = 0) {
  return Rng(derive_seed(seed, purpose, index));
}

}  // namespace haar
