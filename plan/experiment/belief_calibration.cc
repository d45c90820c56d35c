#include "plan/experiment/belief_calibration.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <stdexcept>
#include <string>

namespace onral::plan {

std::vector<CalibrationBin> CalibrationBins(const std::vector<double>& beliefs,
                                            const std::vector<bool>& correct, int num_bins) {
  if (beliefs.size() != correct.size())
    throw std::invalid_argument("CalibrationBins: beliefs and correct differ in size");
  if (num_bins < 1) throw std::invalid_argument("CalibrationBins: num_bins must be >= 1");
  std::vector<double> sum(num_bins, 0.0);
  std::vector<int> right(num_bins, 0), count(num_bins, 0);
  for (std::size_t t = 0; t < beliefs.size(); ++t) {
    const double b = beliefs[t];
    if (!(b >= 0 && b <= 1))
      throw std::invalid_argument("CalibrationBins: a belief outside [0, 1]");
    const int bin = std::min(num_bins - 1, static_cast<int>(b * num_bins));
    sum[bin] += b;
    right[bin] += correct[t];
    ++count[bin];
  }
  std::vector<CalibrationBin> bins;
  for (int k = 0; k < num_bins; ++k) {
    if (count[k] == 0) continue;
    bins.push_back({k, sum[k] / count[k], static_cast<double>(right[k]) / count[k], count[k]});
  }
  return bins;
}

double ExpectedCalibrationError(const std::vector<CalibrationBin>& bins) {
  double total = 0, error = 0;
  for (const auto& b : bins) {
    total += b.count;
    error += b.count * std::abs(b.mean_belief - b.accuracy);
  }
  return total > 0 ? error / total : 0;
}

namespace {

// Draws the rates hits[b] / trials[b] toward their pooled rate (see ShrinkObservationModel()).
std::vector<double> ShrunkRates(const std::vector<double>& hits,
                                const std::vector<double>& trials) {
  double k = 0, n = 0;
  for (std::size_t b = 0; b < hits.size(); ++b) k += hits[b], n += trials[b];
  std::vector<double> rates(hits.size());
  if (n <= 0) return rates;
  const double p = k / n;
  double spread = 0;  // sum of n_b (r_b - p)^2
  for (std::size_t b = 0; b < hits.size(); ++b) {
    if (trials[b] > 0) spread += trials[b] * std::pow(hits[b] / trials[b] - p, 2);
  }
  // E[spread] = (B - 1) p (1 - p) + n tau^2 for rates drawn with variance tau^2.
  const double tau2 = (spread - (static_cast<double>(hits.size()) - 1) * p * (1 - p)) / n;
  const double strength = tau2 > 1e-12 ? std::max(0.0, p * (1 - p) / tau2 - 1)
                                       : std::numeric_limits<double>::infinity();
  for (std::size_t b = 0; b < hits.size(); ++b) {
    rates[b] = std::isinf(strength) ? p : (hits[b] + strength * p) / (trials[b] + strength);
  }
  return rates;
}

}  // namespace

learn::ObservationModel ShrinkObservationModel(const learn::ObservationModel& theta) {
  learn::ObservationModel shrunk = theta;
  std::map<std::string, std::vector<std::size_t>> by_attribute;
  for (std::size_t e = 0; e < theta.entries.size(); ++e)
    by_attribute[theta.entries[e].attribute].push_back(e);
  for (const auto& [attribute, members] : by_attribute) {
    std::vector<double> tp, positives, tn, negatives;
    for (std::size_t e : members) {
      const auto& entry = theta.entries[e];
      tp.push_back(entry.tp), positives.push_back(entry.tp + entry.fn);
      tn.push_back(entry.tn), negatives.push_back(entry.tn + entry.fp);
    }
    const auto tpr = ShrunkRates(tp, positives), tnr = ShrunkRates(tn, negatives);
    for (std::size_t m = 0; m < members.size(); ++m) {
      auto& entry = shrunk.entries[members[m]];
      entry.tp = tpr[m] * positives[m], entry.fn = positives[m] - entry.tp;
      entry.tn = tnr[m] * negatives[m], entry.fp = negatives[m] - entry.tn;
    }
  }
  return shrunk;
}

learn::ObservationModel TemperObservationModel(const learn::ObservationModel& theta,
                                               double reliability) {
  if (!(reliability >= 0 && reliability <= 1)) {
    throw std::invalid_argument("TemperObservationModel: reliability must be in [0, 1]");
  }
  learn::ObservationModel tempered = theta;
  for (auto& e : tempered.entries) {
    const double positives = e.tp + e.fn, negatives = e.tn + e.fp;
    e.tp = (reliability * e.tp / positives + (1 - reliability) / 2) * positives;
    e.fn = positives - e.tp;
    e.tn = (reliability * e.tn / negatives + (1 - reliability) / 2) * negatives;
    e.fp = negatives - e.tn;
  }
  return tempered;
}

std::vector<double> TemperedPosterior(const LabeledEvidence& evidence, double reliability) {
  const int Y = static_cast<int>(evidence.prior.size());
  std::vector<double> log_post(Y);
  for (int y = 0; y < Y; ++y) {
    double l = std::log(std::max(evidence.prior[y], 1e-300));
    for (const auto& observation : evidence.likelihoods) {
      for (std::size_t i = 0; i < observation.size(); ++i) {
        l += std::log(reliability * observation[i][(y >> i) & 1] + (1 - reliability) / 2);
      }
    }
    log_post[y] = l;
  }
  const double top = *std::max_element(log_post.begin(), log_post.end());
  double total = 0;
  for (double& l : log_post) total += (l = std::exp(l - top));
  for (double& l : log_post) l /= total;
  return log_post;
}

double FitReliability(const std::vector<LabeledEvidence>& evidence) {
  if (evidence.empty()) return 1;
  double best = 1, best_loss = std::numeric_limits<double>::infinity();
  for (int k = 1; k <= 50; ++k) {
    const double w = k / 50.0;
    double loss = 0;
    for (const auto& e : evidence) {
      const double p = TemperedPosterior(e, w)[e.answer];
      loss -= std::log(std::max(e.correct ? p : 1 - p, 1e-300));
    }
    if (loss < best_loss - 1e-12) best_loss = loss, best = w;
  }
  return best;
}

}  // namespace onral::plan
