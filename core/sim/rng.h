// Deterministic hashing and random numbers for the simulator (stateless per-cell hashes).
#pragma once

#include <cmath>
#include <cstdint>
#include <initializer_list>

namespace digmap::sim {

// SplitMix64 finaliser: a good 64-bit mixer.
[[nodiscard]] inline std::uint64_t Mix64(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

// Hash of a seed and a list of tags (day, purpose, index...).
[[nodiscard]] inline std::uint64_t HashOf(std::uint64_t seed,
                                          std::initializer_list<std::uint64_t> tags) {
  std::uint64_t h = Mix64(seed ^ 0x5DEECE66Dull);
  for (std::uint64_t t : tags) h = Mix64(h ^ (t + 0x632BE59BD9B4E019ull));
  return h;
}

// Uniform in [0, 1) from the top 24 bits of `h` shifted by `lane` * 16 bits (lanes 0..2).
[[nodiscard]] inline float UnitFromBits(std::uint64_t h, int lane) {
  return static_cast<float>((h >> (lane * 16)) & 0xFFFFFFu) * (1.0f / 16777216.0f);
}

// Approximately standard normal from four 16-bit lanes of `h` (Irwin-Hall, |x| <= 3.46).
[[nodiscard]] inline float NormalFromBits(std::uint64_t h) {
  const float s = static_cast<float>(h & 0xFFFF) + static_cast<float>((h >> 16) & 0xFFFF) +
                  static_cast<float>((h >> 32) & 0xFFFF) + static_cast<float>(h >> 48);
  // Sum of 4 U(0,1): mean 2, variance 1/3.
  return (s * (1.0f / 65536.0f) - 2.0f) * 1.7320508f;
}

// A small sequential generator (SplitMix64 stream) for layout and object decisions.
class Rng {
 public:
  explicit Rng(std::uint64_t seed) : state_(seed) {}
  Rng(std::uint64_t seed, std::initializer_list<std::uint64_t> tags) : state_(HashOf(seed, tags)) {}

  std::uint64_t Next() {
    state_ += 0x9E3779B97F4A7C15ull;
    std::uint64_t z = state_;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  // Uniform in [0, 1).
  double Unit() { return static_cast<double>(Next() >> 11) * (1.0 / 9007199254740992.0); }
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Unit(); }
  // Uniform integer in [lo, hi] (inclusive).
  int Int(int lo, int hi) {
    if (hi <= lo) return lo;
    return lo + static_cast<int>(Next() % static_cast<std::uint64_t>(hi - lo + 1));
  }
  bool Bernoulli(double p) { return Unit() < p; }
  // Standard normal (Box-Muller).
  double Normal() {
    const double u1 = 1.0 - Unit(), u2 = Unit();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
  }
  // Picks an index in [0, n) with weights w[0..n).
  template <typename Container>
  int Weighted(const Container& w) {
    double total = 0.0;
    for (double x : w) total += x;
    double r = Unit() * total;
    int i = 0;
    for (double x : w) {
      if (r < x) return i;
      r -= x;
      ++i;
    }
    return i - 1;
  }

 private:
  std::uint64_t state_;
};

}  // namespace digmap::sim
