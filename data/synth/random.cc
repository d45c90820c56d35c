#include "data/synth/random.h"

#include <cmath>
#include <numbers>

namespace onral::synth {
namespace {

std::uint64_t SplitMix64(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

}  // namespace

std::uint64_t DeriveSeed(std::uint64_t master_seed, std::initializer_list<std::string_view> parts) {
  std::uint64_t hash = SplitMix64(master_seed);
  for (std::string_view part : parts) {
    std::uint64_t fnv = 0xcbf29ce484222325ULL;
    for (unsigned char c : part) fnv = (fnv ^ c) * 0x100000001b3ULL;
    // The separator keeps ("ab","c") and ("a","bc") apart.
    hash = SplitMix64(hash ^ SplitMix64(fnv ^ part.size()));
  }
  return hash;
}

double Random::Uniform() {
  // 53 random bits -> [0, 1).
  return static_cast<double>(engine_() >> 11) * 0x1.0p-53;
}

double Random::Normal(double mean, double sigma) {
  if (has_spare_) {
    has_spare_ = false;
    return mean + sigma * spare_;
  }
  double u1 = Uniform();
  while (u1 <= 0.0) u1 = Uniform();
  const double u2 = Uniform();
  const double radius = std::sqrt(-2.0 * std::log(u1));
  const double angle = 2.0 * std::numbers::pi * u2;
  spare_ = radius * std::sin(angle);
  has_spare_ = true;
  return mean + sigma * radius * std::cos(angle);
}

int Random::Index(int n) {
  const int i = static_cast<int>(Uniform() * n);
  return i < n ? i : n - 1;
}

}  // namespace onral::synth
