#pragma once

#include <array>
#include <vector>

#include "learn/observation_model.h"

namespace onral::plan {

/// One bin of a reliability diagram: the trials whose belief in their reported answer fell in
/// [bin / num_bins, (bin + 1) / num_bins) (the last bin closed), their mean belief and the
/// fraction of them answered right.
struct CalibrationBin {
  int bin = 0;
  double mean_belief = 0;
  double accuracy = 0;
  int count = 0;
};

/// Bins `beliefs` (each in [0, 1]; the belief a trial held in the answer it reported) with
/// `correct` (whether that answer was right) into `num_bins` equal-width bins; empty bins are
/// left out. @throws std::invalid_argument on sizes that differ, num_bins < 1 or a belief
/// outside [0, 1].
std::vector<CalibrationBin> CalibrationBins(const std::vector<double>& beliefs,
                                            const std::vector<bool>& correct, int num_bins = 10);

/// Expected calibration error: sum over bins of count / total * |mean_belief - accuracy|;
/// 0 without trials.
double ExpectedCalibrationError(const std::vector<CalibrationBin>& bins);

/// Empirical-Bayes shrinkage of Theta against the winner's curse: per attribute, each
/// behavior's true-positive rate (and likewise its true-negative rate) is drawn toward the
/// rate pooled over the attribute's behaviors, with a Beta prior whose strength is the
/// method-of-moments estimate from the spread of the behaviors' rates beyond their binomial
/// noise (no spread beyond noise: all rates become the pooled one). Each entry keeps its
/// number of positives and negatives, kappa and n_labeled; only tp/fn and tn/fp are shifted.
learn::ObservationModel ShrinkObservationModel(const learn::ObservationModel& theta);

/// Theta as an observation that is informative only with probability `reliability` and a
/// fair coin otherwise: P'(z | y) = reliability * P(z | y) + (1 - reliability) / 2 per
/// attribute. 1 leaves Theta unchanged. @throws std::invalid_argument unless 0 <= r <= 1.
learn::ObservationModel TemperObservationModel(const learn::ObservationModel& theta,
                                               double reliability);

/// A trial the robot was told the outcome of: its prior over y (2^N values, bit i =
/// attribute i), per successful observation and attribute i P(z_i | y_i = 0) and
/// P(z_i | y_i = 1) under the untempered Theta, the answer it reported and whether that was
/// right (all the N = 2 feedback says of a wrong answer).
struct LabeledEvidence {
  std::vector<double> prior;
  std::vector<std::vector<std::array<double, 2>>> likelihoods;  // [observation][attribute]
  int answer = 0;
  bool correct = true;
};

/// The posterior over y of `evidence` when every observation has `reliability` (as in
/// TemperObservationModel()).
std::vector<double> TemperedPosterior(const LabeledEvidence& evidence, double reliability);

/// The reliability in {0.02, 0.04, ..., 1} whose tempered posteriors give the outcomes of
/// `evidence` the smallest log loss: -log P(answer) for a right answer, -log(1 - P(answer))
/// for a wrong one (the first such reliability on ties); 1 without evidence. Repeated
/// looks at one object through one classifier err together, so the evidence of a trial is
/// worth less than independent observations would be; this measures by how much.
double FitReliability(const std::vector<LabeledEvidence>& evidence);

}  // namespace onral::plan
