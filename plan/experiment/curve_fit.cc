#include "plan/experiment/curve_fit.h"

#include <ceres/ceres.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace onral::plan {
namespace {

// Parameters: [asymptote, initial, log_tau].
struct SaturatingResidual {
  double x, y;
  template <typename T>
  bool operator()(const T* const p, T* residual) const {
    residual[0] = p[0] - (p[0] - p[1]) * ceres::exp(-T(x) / ceres::exp(p[2])) - T(y);
    return true;
  }
};

}  // namespace

double SaturatingValue(const SaturatingFit& fit, double x) {
  return fit.asymptote - (fit.asymptote - fit.initial) * std::exp(-x / fit.tau);
}

SaturatingFit FitSaturatingCurve(const std::vector<double>& x, const std::vector<double>& y,
                                 const CurveFitOptions& options) {
  if (x.size() != y.size())
    throw std::invalid_argument("FitSaturatingCurve: x and y differ in size");
  if (x.size() < 3) throw std::invalid_argument("FitSaturatingCurve: need at least 3 points");
  if (!(options.min_value < options.max_value))
    throw std::invalid_argument("CurveFitOptions: need min_value < max_value");
  if (!(options.min_tau > 0 && options.max_tau > options.min_tau)) {
    throw std::invalid_argument("CurveFitOptions: need 0 < min_tau < max_tau");
  }
  for (std::size_t i = 0; i < x.size(); ++i) {
    if (!std::isfinite(x[i]) || !std::isfinite(y[i])) {
      throw std::invalid_argument("FitSaturatingCurve: point " + std::to_string(i) +
                                  " is not finite");
    }
  }
  const double span = std::max(*std::max_element(x.begin(), x.end()), 1e-6);
  SaturatingFit best;
  double best_cost = std::numeric_limits<double>::infinity();
  for (double start : {0.1, 0.3, 1.0, 3.0}) {
    double p[3] = {std::clamp(y.back(), options.min_value, options.max_value),
                   std::clamp(y.front(), options.min_value, options.max_value),
                   std::log(std::clamp(start * span, options.min_tau, options.max_tau))};
    ceres::Problem problem;
    for (std::size_t i = 0; i < x.size(); ++i) {
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<SaturatingResidual, 1, 3>(
                                   new SaturatingResidual{x[i], y[i]}),
                               nullptr, p);
    }
    for (int k = 0; k < 2; ++k) {
      problem.SetParameterLowerBound(p, k, options.min_value);
      problem.SetParameterUpperBound(p, k, options.max_value);
    }
    problem.SetParameterLowerBound(p, 2, std::log(options.min_tau));
    problem.SetParameterUpperBound(p, 2, std::log(options.max_tau));
    ceres::Solver::Options solver;
    solver.max_num_iterations = options.max_iterations;
    solver.linear_solver_type = ceres::DENSE_QR;
    solver.logging_type = ceres::SILENT;
    solver.minimizer_progress_to_stdout = false;
    ceres::Solver::Summary summary;
    ceres::Solve(solver, &problem, &summary);
    if (summary.final_cost < best_cost) {
      best_cost = summary.final_cost;
      best.asymptote = p[0];
      best.initial = p[1];
      best.tau = std::exp(p[2]);
      best.converged = summary.termination_type == ceres::CONVERGENCE;
    }
  }
  best.num_points = static_cast<int>(x.size());
  best.rms = std::sqrt(2 * best_cost / x.size());  // Ceres' cost is half the sum of squares
  const double target = 0.95 * best.asymptote;
  if (best.initial >= target || best.asymptote <= best.initial) {
    best.x_to_95 = 0;
  } else {
    best.x_to_95 = best.tau * std::log((best.asymptote - best.initial) / (best.asymptote - target));
  }
  return best;
}

}  // namespace onral::plan
