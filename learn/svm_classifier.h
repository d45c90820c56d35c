#pragma once

#include <cstddef>
#include <filesystem>
#include <memory>
#include <span>
#include <string>
#include <vector>

namespace onral::learn {

enum class KernelType { kLinear, kRbf };
/// "linear" / "rbf" <-> enum. @throws std::invalid_argument naming the accepted values.
KernelType KernelTypeFromString(const std::string& name);
std::string ToString(KernelType kernel);

/// Options of a C-SVC classifier (libsvm). Defaults chosen by measurement on CY101
/// (docs/learn.md): a linear kernel on standardised features with C = 0.1 gave the best
/// context kappa on 9 of the 10 attributes compared with RBF (C 1..100, several gamma).
struct SvmOptions {
  KernelType kernel = KernelType::kLinear;
  double c = 0.1;
  double gamma = 0.0;           // RBF width; 0 = 1 / num_features
  bool balance_classes = true;  // class weights n / (2 n_class): imbalance does not bias it
  double tolerance = 1e-3;      // libsvm's stopping tolerance (eps)
  /// Linear kernel: train on a Gram matrix computed beforehand, each value summed as libsvm's
  /// own dot product sums it, so the model is the same bit for bit; off: libsvm computes the
  /// kernel itself.
  bool precompute_linear_kernel = true;

  /// @throws std::invalid_argument naming the field, e.g. "SvmOptions::c = -1. Violated constraint:
  /// > 0".
  void Validate() const;
};

/// A trained binary classifier with the feature standardisation it was trained with. Owns
/// its libsvm model and the support vectors it points into (one RAII type, STYLE.md).
class SvmClassifier {
 public:
  /// Trains on `rows` (row-major, labels.size() x num_features). Features are standardised
  /// with the mean and standard deviation of these rows only. A training set with one class
  /// gives a classifier that always predicts that class.
  static SvmClassifier Train(std::span<const double> rows, std::size_t num_features,
                             const std::vector<bool>& labels, const SvmOptions& options);
  /// Reads a libsvm model file and its scaling file (`<model>.scale`: one "mean std" a line).
  /// @throws onral::InputError naming the file.
  static SvmClassifier Load(const std::filesystem::path& model_path);

  SvmClassifier(SvmClassifier&&) noexcept;
  SvmClassifier& operator=(SvmClassifier&&) noexcept;
  ~SvmClassifier();

  bool Predict(std::span<const double> row) const { return Decision(row) > 0; }
  /// Signed decision value: > 0 means the attribute holds.
  double Decision(std::span<const double> row) const;
  /// The same value through libsvm's own svm_predict_values(), which Decision() reproduces
  /// bit for bit (tests check it).
  double LibsvmDecision(std::span<const double> row) const;
  std::size_t num_features() const;
  /// Writes `model_path` (libsvm format) and `model_path + ".scale"`, each atomically.
  void Save(const std::filesystem::path& model_path) const;

 private:
  struct Impl;
  explicit SvmClassifier(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

/// C-SVCs that share one standardisation and one kernel matrix (libsvm's precomputed
/// kernel): the cross-validation fast path. The rows given at construction (every trial of
/// the training folds, labeled or not for a given attribute; never a test-fold trial) fix the
/// standardisation and the Gram matrix once; each attribute then trains on its labeled subset
/// and scores the query rows at the cost of kernel look-ups only.
class SharedKernel {
 public:
  /// @throws std::invalid_argument for bad options.
  SharedKernel(std::span<const double> rows, std::size_t num_features, const SvmOptions& options);
  ~SharedKernel();
  SharedKernel(const SharedKernel&) = delete;
  SharedKernel& operator=(const SharedKernel&) = delete;

  std::size_t size() const;
  /// Sets the rows to score (row-major, num_features wide), standardised with this kernel's
  /// statistics.
  void SetQueries(std::span<const double> rows);
  /// Trains on the rows `train` (indices into the construction rows) with `labels` and
  /// returns one decision value per query row (> 0: the attribute holds). One class in
  /// `labels` gives +1 or -1 for every query.
  std::vector<double> TrainAndDecide(const std::vector<std::size_t>& train,
                                     const std::vector<bool>& labels) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace onral::learn
