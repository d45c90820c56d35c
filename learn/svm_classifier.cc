#include "learn/svm_classifier.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <mutex>
#include <sstream>
#include <stdexcept>

#include <Eigen/Dense>
#include <libsvm/svm.h>

#include "common/atomic_file.h"
#include "common/check.h"
#include "common/csv.h"

namespace onral::learn {

KernelType KernelTypeFromString(const std::string& name) {
  if (name == "linear") return KernelType::kLinear;
  if (name == "rbf") return KernelType::kRbf;
  throw std::invalid_argument("unknown kernel '" + name + "' (expected linear or rbf)");
}

std::string ToString(KernelType kernel) { return kernel == KernelType::kLinear ? "linear" : "rbf"; }

void SvmOptions::Validate() const {
  auto fail = [](const std::string& field, double value, const char* constraint) {
    std::ostringstream message;
    message << "SvmOptions::" << field << " = " << value << ". Violated constraint: " << constraint;
    throw std::invalid_argument(message.str());
  };
  if (!(c > 0)) fail("c", c, "> 0");
  if (!(gamma >= 0)) fail("gamma", gamma, ">= 0 (0 = 1 / num_features)");
  if (!(tolerance > 0)) fail("tolerance", tolerance, "> 0");
}

namespace {
void Silent(const char*) {}
void SilenceLibsvm() {
  static std::once_flag once;
  std::call_once(once, [] { svm_set_print_string_function(&Silent); });
}
}  // namespace

struct SvmClassifier::Impl {
  std::vector<double> mean;
  std::vector<double> inverse_std;
  std::vector<svm_node> support_nodes;  // what a trained model's SV pointers point into
  svm_model* model = nullptr;
  int sign = 1;  // +1 if libsvm's first label is 1 (true), -1 otherwise

  ~Impl() {
    if (model != nullptr) svm_free_and_destroy_model(&model);
  }

  // Standardised sparse row into `nodes` (index 1-based, -1 terminated).
  void ToNodes(std::span<const double> row, std::vector<svm_node>* nodes) const {
    nodes->clear();
    for (std::size_t j = 0; j < row.size(); ++j) {
      const double value = (row[j] - mean[j]) * inverse_std[j];
      if (value != 0.0) nodes->push_back({static_cast<int>(j + 1), value});
    }
    nodes->push_back({-1, 0.0});
  }
};

SvmClassifier::SvmClassifier(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
SvmClassifier::SvmClassifier(SvmClassifier&&) noexcept = default;
SvmClassifier& SvmClassifier::operator=(SvmClassifier&&) noexcept = default;
SvmClassifier::~SvmClassifier() = default;

std::size_t SvmClassifier::num_features() const { return impl_->mean.size(); }

SvmClassifier SvmClassifier::Train(std::span<const double> rows, std::size_t num_features,
                                   const std::vector<bool>& labels, const SvmOptions& options) {
  options.Validate();
  SilenceLibsvm();
  const std::size_t n = labels.size();
  ONRAL_CHECK(rows.size() == n * num_features);
  ONRAL_CHECK(n > 0);
  auto impl = std::make_unique<Impl>();
  impl->mean.assign(num_features, 0.0);
  impl->inverse_std.assign(num_features, 1.0);
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = 0; j < num_features; ++j) impl->mean[j] += rows[i * num_features + j];
  for (double& m : impl->mean) m /= static_cast<double>(n);
  std::vector<double> variance(num_features, 0.0);
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = 0; j < num_features; ++j) {
      const double d = rows[i * num_features + j] - impl->mean[j];
      variance[j] += d * d;
    }
  }
  for (std::size_t j = 0; j < num_features; ++j) {
    const double sd = std::sqrt(variance[j] / static_cast<double>(n));
    impl->inverse_std[j] = sd > 1e-12 ? 1.0 / sd : 1.0;  // constant feature: stays 0
  }

  // Standardised problem; nodes kept alive in impl (the model's SVs point into them).
  std::vector<std::size_t> offsets(n);
  std::vector<svm_node> buffer;
  std::vector<svm_node>& nodes = impl->support_nodes;
  nodes.reserve(n * (num_features + 1));
  for (std::size_t i = 0; i < n; ++i) {
    offsets[i] = nodes.size();
    impl->ToNodes(rows.subspan(i * num_features, num_features), &buffer);
    nodes.insert(nodes.end(), buffer.begin(), buffer.end());
  }
  std::vector<svm_node*> x(n);
  std::vector<double> y(n);
  std::size_t positives = 0;
  for (std::size_t i = 0; i < n; ++i) {
    x[i] = nodes.data() + offsets[i];
    y[i] = labels[i] ? 1.0 : 0.0;
    positives += labels[i] ? 1 : 0;
  }
  svm_problem problem{static_cast<int>(n), y.data(), x.data()};
  svm_parameter parameter{};
  parameter.svm_type = C_SVC;
  parameter.kernel_type = options.kernel == KernelType::kLinear ? LINEAR : RBF;
  parameter.gamma = options.gamma > 0 ? options.gamma : 1.0 / static_cast<double>(std::max<std::size_t>(num_features, 1));
  parameter.cache_size = 64;
  parameter.eps = options.tolerance;
  parameter.C = options.c;
  parameter.shrinking = 1;
  parameter.probability = 0;
  int weight_label[2] = {1, 0};
  double weight[2] = {1.0, 1.0};
  if (options.balance_classes && positives > 0 && positives < n) {
    weight[0] = static_cast<double>(n) / (2.0 * static_cast<double>(positives));
    weight[1] = static_cast<double>(n) / (2.0 * static_cast<double>(n - positives));
    parameter.nr_weight = 2;
    parameter.weight_label = weight_label;
    parameter.weight = weight;
  }
  if (const char* error = svm_check_parameter(&problem, &parameter)) {
    throw std::invalid_argument(std::string("libsvm rejected the parameters: ") + error);
  }
  impl->model = svm_train(&problem, &parameter);
  // svm_train copies weight arrays into the model's param; it must not keep our stack pointers.
  impl->model->param.weight_label = nullptr;
  impl->model->param.weight = nullptr;
  impl->model->param.nr_weight = 0;
  impl->sign = impl->model->label[0] == 1 ? 1 : -1;
  return SvmClassifier(std::move(impl));
}

double SvmClassifier::Decision(std::span<const double> row) const {
  ONRAL_CHECK(row.size() == impl_->mean.size());
  thread_local std::vector<svm_node> nodes;
  impl_->ToNodes(row, &nodes);
  if (svm_get_nr_class(impl_->model) < 2) {
    // One class seen in training: libsvm predicts it; report a unit margin of that sign.
    return svm_predict(impl_->model, nodes.data()) > 0.5 ? 1.0 : -1.0;
  }
  double value = 0;
  svm_predict_values(impl_->model, nodes.data(), &value);
  return impl_->sign * value;
}

void SvmClassifier::Save(const std::filesystem::path& model_path) const {
  // libsvm writes by file name: write it to a temporary name, then rename into place.
  std::filesystem::create_directories(model_path.parent_path());
  const auto temporary = model_path.string() + ".tmp";
  if (svm_save_model(temporary.c_str(), impl_->model) != 0) {
    std::filesystem::remove(temporary);
    throw std::runtime_error(model_path.string() + ": cannot write libsvm model");
  }
  std::filesystem::rename(temporary, model_path);
  std::ostringstream scale;
  scale << "# feature standardisation of " << model_path.filename().string()
        << ": x' = (x - mean) / std, one 'mean std' per feature\n";
  for (std::size_t j = 0; j < impl_->mean.size(); ++j) {
    scale << FormatDouble(impl_->mean[j]) << ' ' << FormatDouble(1.0 / impl_->inverse_std[j]) << '\n';
  }
  WriteFileAtomically(model_path.string() + ".scale", scale.str());
}

SvmClassifier SvmClassifier::Load(const std::filesystem::path& model_path) {
  SilenceLibsvm();
  auto impl = std::make_unique<Impl>();
  const std::string scale_path = model_path.string() + ".scale";
  auto reader = CsvReader::FromFile(scale_path, ' ');
  while (reader.Next()) {
    if (reader.field(0).rfind("#", 0) == 0) continue;
    if (reader.size() != 2) reader.Fail("expected 'mean std', got " + std::to_string(reader.size()) + " fields");
    const double mean = reader.Number(0, "mean");
    const double sd = reader.Number(1, "std");
    if (!(sd > 0)) reader.Fail("field std: must be > 0");
    impl->mean.push_back(mean);
    impl->inverse_std.push_back(1.0 / sd);
  }
  if (impl->mean.empty()) throw InputError(scale_path + ": empty file (expected one 'mean std' per feature)");
  if (!std::filesystem::exists(model_path)) throw InputError(model_path.string() + ": cannot open for reading");
  impl->model = svm_load_model(model_path.c_str());
  if (impl->model == nullptr) throw InputError(model_path.string() + ": not a libsvm model file");
  if (svm_get_svm_type(impl->model) != C_SVC) throw InputError(model_path.string() + ": not a C-SVC model");
  impl->sign = impl->model->label[0] == 1 ? 1 : -1;
  return SvmClassifier(std::move(impl));
}

namespace {
using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// Kernel values between the rows of a and b (both standardised).
RowMatrix KernelMatrix(const RowMatrix& a, const RowMatrix& b, const SvmOptions& options, double gamma) {
  RowMatrix k = a * b.transpose();
  if (options.kernel == KernelType::kRbf) {
    const Eigen::VectorXd na = a.rowwise().squaredNorm();
    const Eigen::VectorXd nb = b.rowwise().squaredNorm();
    for (Eigen::Index i = 0; i < k.rows(); ++i)
      for (Eigen::Index j = 0; j < k.cols(); ++j)
        k(i, j) = std::exp(-gamma * std::max(0.0, na(i) + nb(j) - 2.0 * k(i, j)));
  }
  return k;
}

// One libsvm precomputed-kernel row: 0:id, 1:K(x, x1) ... n:K(x, xn), terminator.
void AppendKernelNodes(const RowMatrix& k, Eigen::Index row, double id, std::vector<svm_node>* nodes) {
  nodes->push_back({0, id});
  for (Eigen::Index j = 0; j < k.cols(); ++j) nodes->push_back({static_cast<int>(j + 1), k(row, j)});
  nodes->push_back({-1, 0.0});
}
}  // namespace

struct SharedKernel::Impl {
  SvmOptions options;
  double gamma = 0;
  std::size_t num_features = 0;
  RowMatrix standardised;             // training rows
  Eigen::VectorXd mean, inverse_std;
  std::vector<svm_node> train_nodes;  // n rows of n + 2 nodes
  std::vector<svm_node> query_nodes;  // q rows of n + 2 nodes
  std::size_t num_queries = 0;

  RowMatrix Standardise(std::span<const double> rows) const {
    const Eigen::Index n = static_cast<Eigen::Index>(rows.size() / num_features);
    Eigen::Map<const RowMatrix> raw(rows.data(), n, static_cast<Eigen::Index>(num_features));
    return (raw.rowwise() - mean.transpose()).array().rowwise() * inverse_std.transpose().array();
  }
};

SharedKernel::SharedKernel(std::span<const double> rows, std::size_t num_features,
                           const SvmOptions& options)
    : impl_(std::make_unique<Impl>()) {
  options.Validate();
  SilenceLibsvm();
  ONRAL_CHECK(num_features > 0 && rows.size() % num_features == 0 && !rows.empty());
  impl_->options = options;
  impl_->num_features = num_features;
  impl_->gamma = options.gamma > 0 ? options.gamma : 1.0 / static_cast<double>(num_features);
  const Eigen::Index n = static_cast<Eigen::Index>(rows.size() / num_features);
  Eigen::Map<const RowMatrix> raw(rows.data(), n, static_cast<Eigen::Index>(num_features));
  impl_->mean = raw.colwise().mean().transpose();
  const RowMatrix centred = raw.rowwise() - impl_->mean.transpose();
  impl_->inverse_std = (centred.colwise().squaredNorm().transpose() / static_cast<double>(n)).cwiseSqrt();
  for (Eigen::Index j = 0; j < impl_->inverse_std.size(); ++j) {
    const double sd = impl_->inverse_std(j);
    impl_->inverse_std(j) = sd > 1e-12 ? 1.0 / sd : 1.0;
  }
  impl_->standardised = centred.array().rowwise() * impl_->inverse_std.transpose().array();
  const RowMatrix gram = KernelMatrix(impl_->standardised, impl_->standardised, options, impl_->gamma);
  impl_->train_nodes.reserve(static_cast<std::size_t>(n * (n + 2)));
  for (Eigen::Index i = 0; i < n; ++i) AppendKernelNodes(gram, i, static_cast<double>(i + 1), &impl_->train_nodes);
}

SharedKernel::~SharedKernel() = default;

std::size_t SharedKernel::size() const { return static_cast<std::size_t>(impl_->standardised.rows()); }

void SharedKernel::SetQueries(std::span<const double> rows) {
  ONRAL_CHECK(rows.size() % impl_->num_features == 0);
  impl_->query_nodes.clear();
  impl_->num_queries = rows.size() / impl_->num_features;
  if (impl_->num_queries == 0) return;
  const RowMatrix k = KernelMatrix(impl_->Standardise(rows), impl_->standardised, impl_->options, impl_->gamma);
  impl_->query_nodes.reserve(impl_->num_queries * (size() + 2));
  for (Eigen::Index i = 0; i < k.rows(); ++i) AppendKernelNodes(k, i, 0.0, &impl_->query_nodes);
}

std::vector<double> SharedKernel::TrainAndDecide(const std::vector<std::size_t>& train,
                                                 const std::vector<bool>& labels) const {
  ONRAL_CHECK(train.size() == labels.size() && !train.empty());
  const std::size_t positives = static_cast<std::size_t>(std::count(labels.begin(), labels.end(), true));
  std::vector<double> decisions(impl_->num_queries);
  if (positives == 0 || positives == labels.size()) {
    std::fill(decisions.begin(), decisions.end(), positives == 0 ? -1.0 : 1.0);
    return decisions;
  }
  const std::size_t stride = size() + 2;
  std::vector<svm_node*> x(train.size());
  std::vector<double> y(train.size());
  for (std::size_t i = 0; i < train.size(); ++i) {
    ONRAL_CHECK(train[i] < size());
    // libsvm only reads the nodes; the cast drops the const of our own buffer.
    x[i] = const_cast<svm_node*>(impl_->train_nodes.data() + train[i] * stride);
    y[i] = labels[i] ? 1.0 : 0.0;
  }
  svm_problem problem{static_cast<int>(train.size()), y.data(), x.data()};
  svm_parameter parameter{};
  parameter.svm_type = C_SVC;
  parameter.kernel_type = PRECOMPUTED;
  parameter.cache_size = 16;
  parameter.eps = impl_->options.tolerance;
  parameter.C = impl_->options.c;
  parameter.shrinking = 1;
  int weight_label[2] = {1, 0};
  double weight[2] = {1.0, 1.0};
  const std::size_t n = labels.size();
  if (impl_->options.balance_classes) {
    weight[0] = static_cast<double>(n) / (2.0 * static_cast<double>(positives));
    weight[1] = static_cast<double>(n) / (2.0 * static_cast<double>(n - positives));
    parameter.nr_weight = 2;
    parameter.weight_label = weight_label;
    parameter.weight = weight;
  }
  svm_model* model = svm_train(&problem, &parameter);
  const double sign = model->label[0] == 1 ? 1.0 : -1.0;
  for (std::size_t q = 0; q < impl_->num_queries; ++q) {
    double value = 0;
    svm_predict_values(model, impl_->query_nodes.data() + q * stride, &value);
    decisions[q] = sign * value;
  }
  svm_free_and_destroy_model(&model);
  return decisions;
}

}  // namespace onral::learn
