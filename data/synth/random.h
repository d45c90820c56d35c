#pragma once

#include <cstdint>
#include <initializer_list>
#include <random>
#include <string_view>

namespace onral::synth {

/// A seed derived from the master seed and a path of names (object, behavior, trial, ...):
/// every object and trial gets its own stream, so generating in any order, in parallel or
/// only in part gives the same bytes. FNV-1a over the parts, mixed by SplitMix64.
std::uint64_t DeriveSeed(std::uint64_t master_seed, std::initializer_list<std::string_view> parts);

/// Seeded random numbers with our own transforms of the 64-bit engine output, so the values
/// do not depend on the standard library's distribution implementations.
class Random {
 public:
  explicit Random(std::uint64_t seed) : engine_(seed) {}
  /// Uniform in [0, 1).
  double Uniform();
  double Uniform(double low, double high) { return low + (high - low) * Uniform(); }
  /// Normal(mean, sigma) by Box-Muller.
  double Normal(double mean = 0.0, double sigma = 1.0);
  /// Uniform integer in [0, n).
  int Index(int n);
  bool Bernoulli(double p) { return Uniform() < p; }

 private:
  std::mt19937_64 engine_;
  bool has_spare_ = false;
  double spare_ = 0.0;
};

}  // namespace onral::synth
