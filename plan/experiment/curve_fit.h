#pragma once

#include <vector>

namespace onral::plan {

/// Options of FitSaturatingCurve().
struct CurveFitOptions {
  int max_iterations = 200;  // of the Levenberg-Marquardt solve, per start
  /// tau is searched in [min_tau, max_tau] (same unit as the x values): a curve that never
  /// bends is reported with tau at a bound rather than diverging.
  double min_tau = 1e-3, max_tau = 1e3;
  /// Bounds of the asymptote (and of the initial value): accuracies are in [0, 1], and a curve
  /// that still rises linearly would otherwise fit a far-away asymptote with tau at max_tau.
  double min_value = -1e300, max_value = 1e300;
};

/// acc(h) = asymptote - (asymptote - initial) * exp(-h / tau), fitted by least squares.
struct SaturatingFit {
  double asymptote = 0, initial = 0, tau = 0;
  /// The smallest h >= 0 with acc(h) >= 0.95 * asymptote (0 when acc(0) already is; for a
  /// decreasing fit, 0).
  double x_to_95 = 0;
  double rms = 0;  // root mean square residual of the fit
  int num_points = 0;
  bool converged = false;  // the solver reported convergence
};

/// Fits the saturating model to (x, y) points (x: cumulative training hours, y: accuracy).
/// Several starts of tau (spread over the x range); the one of least cost is kept.
/// @throws std::invalid_argument for fewer than 3 points, sizes that differ, non-finite values.
SaturatingFit FitSaturatingCurve(const std::vector<double>& x, const std::vector<double>& y,
                                 const CurveFitOptions& options = {});

/// The model's value at x.
double SaturatingValue(const SaturatingFit& fit, double x);

}  // namespace onral::plan
