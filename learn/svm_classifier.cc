#include "learn/svm_classifier.h"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <mutex>
#include <sstream>
#include <stdexcept>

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

}  // namespace onral::learn
