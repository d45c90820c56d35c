#pragma once

#include <vector>

#include "plan/pomdp.h"

namespace onral::plan {

/// P(z | b, a) = sum_s b(s) sum_s' T(s, a, s') O(z | a, s').
double ObservationProbability(const Pomdp& pomdp, const std::vector<double>& belief, int action,
                              int observation);

/// b' = tau(b, a, z). @throws std::invalid_argument naming the action and observation when
/// z has probability 0 under (b, a), or when the belief has the wrong size.
std::vector<double> UpdateBelief(const Pomdp& pomdp, const std::vector<double>& belief, int action,
                                 int observation);

}  // namespace onral::plan
