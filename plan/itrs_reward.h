#pragma once

#include <vector>

namespace onral::plan {

/// The ITRS shaping of an exploratory reward (paper Eqs. 4-6): alpha * Ent(s, a) - beta * IE.
/// alpha = beta = 0 is Repeated Assembly (no shaping).
struct ItrsOptions {
  double alpha = 0;
  double beta = 0;
  double delta = 1000;  // bound above every labeled count of the run, so IE in [0, 1)
};

/// Entropy in bits of a distribution (zero entries contribute 0), Ent(s, a), Eq. 4.
double EntropyBits(const std::vector<double>& distribution);

/// IE(p, a), Eq. 5: labeled instances over delta; for N > 1 attributes the mean over them.
/// @throws std::invalid_argument if delta <= 0 or a count is negative.
double InformationExtent(const std::vector<int>& labeled_counts, double delta);

/// alpha * entropy_bits - beta * information_extent (Eq. 6 minus the real reward).
double ItrsShaping(const ItrsOptions& options, double entropy_bits, double information_extent);

}  // namespace onral::plan
