#include "plan/itrs_reward.h"

#include <cmath>
#include <stdexcept>

namespace onral::plan {

double EntropyBits(const std::vector<double>& distribution) {
  double h = 0;
  for (double p : distribution) {
    if (p > 0) h -= p * std::log2(p);
  }
  return h;
}

double InformationExtent(const std::vector<int>& labeled_counts, double delta) {
  if (!(delta > 0)) throw std::invalid_argument("ItrsOptions::delta must be > 0");
  if (labeled_counts.empty()) return 0;
  double sum = 0;
  for (int n : labeled_counts) {
    if (n < 0) throw std::invalid_argument("IE: labeled counts must be >= 0");
    sum += n / delta;
  }
  return sum / labeled_counts.size();
}

double ItrsShaping(const ItrsOptions& options, double entropy_bits, double information_extent) {
  return options.alpha * entropy_bits - options.beta * information_extent;
}

}  // namespace onral::plan
