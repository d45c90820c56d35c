#pragma once

#include <string>

namespace onral::learn {

/// A 2x2 confusion matrix of a binary classifier: truth x prediction counts.
struct Confusion {
  double tp = 0, fp = 0, fn = 0, tn = 0;

  void Add(bool truth, bool prediction) {
    if (truth)
      (prediction ? tp : fn) += 1;
    else
      (prediction ? fp : tn) += 1;
  }
  double Total() const { return tp + fp + fn + tn; }
  double Accuracy() const { return Total() > 0 ? (tp + tn) / Total() : 0.0; }
  /// Cohen's kappa: (p_o - p_e) / (1 - p_e); 0 when undefined (empty, or p_e = 1).
  double Kappa() const;
  /// Every count plus one (add-one smoothing): no derived probability is 0 or 1.
  Confusion Smoothed() const { return {tp + 1, fp + 1, fn + 1, tn + 1}; }
  Confusion& operator+=(const Confusion& other) {
    tp += other.tp, fp += other.fp, fn += other.fn, tn += other.tn;
    return *this;
  }
};

}  // namespace onral::learn
