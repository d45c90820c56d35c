#include "learn/confusion.h"

namespace onral::learn {

double Confusion::Kappa() const {
  const double n = Total();
  if (n <= 0) return 0.0;
  const double observed = (tp + tn) / n;
  const double expected = ((tp + fp) * (tp + fn) + (fn + tn) * (fp + tn)) / (n * n);
  if (expected >= 1.0) return 0.0;
  return (observed - expected) / (1.0 - expected);
}

}  // namespace onral::learn
