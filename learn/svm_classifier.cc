#include "learn/svm_classifier.h"

#include <libsvm/svm.h>

#include <Eigen/Dense>
#include <algorithm>
#include <charconv>
#include <climits>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <mutex>
#include <set>
#include <sstream>
#include <stdexcept>

#include "common/atomic_file.h"
#include "common/check.h"
#include "common/csv.h"
#include "common/format.h"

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

// A binary C-SVC model file as svm_save_model() writes it, read and checked here in full.
// libsvm's own reader is never called: it trusts the file's counts (a huge total_sv is
// allocated, a short file is read past its end) and prints its complaints to stderr.
struct ModelFile {
  std::map<std::string, std::size_t> seen;  // header key -> line index
  std::string kernel;                       // linear or rbf
  double gamma = 0;
  long long nr_class = -1, total_sv = -1;
  std::vector<int> labels, nr_sv;  // checked to fit libsvm's int
  std::vector<double> rho;
  std::vector<double> coefficients;  // one per support vector (none when nr_class is 1)
  std::vector<svm_node> nodes;       // each vector's index:value pairs, -1 terminated
  std::vector<std::size_t> starts;   // the first node of each vector
};
}  // namespace

struct SvmClassifier::Impl {
  std::vector<double> mean;
  std::vector<double> inverse_std;
  std::vector<svm_node> support_nodes;  // what a trained model's SV pointers point into
  svm_model* model = nullptr;
  int sign = 1;  // +1 if libsvm's first label is 1 (true), -1 otherwise
  // Linear two-class models: the support vectors dense, kLanes at a time, feature-major
  // within a block ([block][feature][lane], zero-padded), their coefficients and rho.
  static constexpr std::size_t kLanes = 8;
  bool dense = false;
  std::vector<double> sv_blocks, coefficients;
  double rho = 0;

  // A model read from a file: libsvm's struct over the file's arrays, owned here (never
  // libsvm's to free).
  struct LoadedModel {
    svm_model model{};
    ModelFile file;
    double* coefficient_rows[1] = {nullptr};
    std::vector<svm_node*> vectors;
  };
  std::unique_ptr<LoadedModel> loaded;

  ~Impl() {
    if (model != nullptr && loaded == nullptr) svm_free_and_destroy_model(&model);
  }

  // Points `model` at the support vectors and header values of `file`, which it takes over.
  void Adopt(ModelFile file);

  void PrepareDense() {
    dense = model->param.kernel_type == LINEAR && svm_get_nr_class(model) == 2 && model->l > 0;
    if (!dense) return;
    const std::size_t l = static_cast<std::size_t>(model->l), d = mean.size();
    const std::size_t blocks = (l + kLanes - 1) / kLanes;
    sv_blocks.assign(blocks * d * kLanes, 0.0);
    coefficients.assign(blocks * kLanes, 0.0);
    for (std::size_t k = 0; k < l; ++k) {
      double* block = sv_blocks.data() + (k / kLanes) * d * kLanes;
      for (const svm_node* node = model->SV[k]; node->index != -1; ++node) {
        ONRAL_CHECK(node->index >= 1 && static_cast<std::size_t>(node->index) <= d);
        block[(node->index - 1) * kLanes + k % kLanes] = node->value;
      }
      coefficients[k] = model->sv_coef[0][k];
    }
    rho = model->rho[0];
  }

  // svm_predict_values() of a linear two-class model, the same sums in the same order: each
  // kernel value accumulates features in index order (a feature that is 0 on either side adds
  // +-0, which leaves the sum as libsvm's sparse dot leaves it), then coefficients in SV
  // order. Lanes are separate support vectors, so vectorising changes no rounding.
  double DenseDecision(const double* x) const {
    const std::size_t d = mean.size(), l = static_cast<std::size_t>(model->l);
    double sum = 0;
    for (std::size_t first = 0; first < l; first += kLanes) {
      const double* block = sv_blocks.data() + (first / kLanes) * d * kLanes;
      double kernel[kLanes] = {};
      for (std::size_t j = 0; j < d; ++j) {
        const double xj = x[j];
        for (std::size_t lane = 0; lane < kLanes; ++lane)
          kernel[lane] += xj * block[j * kLanes + lane];
      }
      const std::size_t count = std::min(kLanes, l - first);
      for (std::size_t lane = 0; lane < count; ++lane)
        sum += coefficients[first + lane] * kernel[lane];
    }
    return sum - rho;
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

namespace {

// libsvm's precomputed-kernel rows (0:id, 1:K(x, x1) ... n:K(x, xn), terminator) of the linear
// kernel on the standardised `rows`, each value summed over the features in index order as
// libsvm's sparse dot sums it (a 0 on either side adds +-0, which leaves the sum unchanged).
// Lanes are separate pairs of rows, so vectorising changes no rounding. False (nothing
// written) if a standardised value is not finite: libsvm's sum skips absent values, this one
// would multiply them.
bool LinearGramNodes(std::span<const double> rows, std::size_t d, const std::vector<double>& mean,
                     const std::vector<double>& inverse_std, std::vector<svm_node>* nodes) {
  const std::size_t n = rows.size() / d;
  constexpr std::size_t kLanes = 8;
  const std::size_t padded = (n + kLanes - 1) / kLanes * kLanes;
  std::vector<double> transposed(d * padded, 0.0);  // [feature][row]
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = 0; j < d; ++j) {
      const double value = (rows[i * d + j] - mean[j]) * inverse_std[j];
      if (!std::isfinite(value)) return false;
      transposed[j * padded + i] = value;
    }
  }
  std::vector<double> gram(n * n);
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t first = i / kLanes * kLanes; first < n; first += kLanes) {
      double sum[kLanes] = {};
      for (std::size_t j = 0; j < d; ++j) {
        const double xi = transposed[j * padded + i];
        const double* other = transposed.data() + j * padded + first;
        for (std::size_t lane = 0; lane < kLanes; ++lane) sum[lane] += xi * other[lane];
      }
      for (std::size_t lane = 0; lane < kLanes && first + lane < n; ++lane) {
        if (first + lane < i) continue;
        gram[i * n + first + lane] = gram[(first + lane) * n + i] = sum[lane];
      }
    }
  }
  nodes->clear();
  nodes->reserve(n * (n + 2));
  for (std::size_t i = 0; i < n; ++i) {
    nodes->push_back({0, static_cast<double>(i + 1)});
    for (std::size_t k = 0; k < n; ++k)
      nodes->push_back({static_cast<int>(k + 1), gram[i * n + k]});
    nodes->push_back({-1, 0.0});
  }
  return true;
}

}  // namespace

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
  parameter.gamma = options.gamma > 0
                        ? options.gamma
                        : 1.0 / static_cast<double>(std::max<std::size_t>(num_features, 1));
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
  std::vector<svm_node> gram_nodes;
  std::vector<svm_node*> gram_rows;
  const bool precomputed =
      options.kernel == KernelType::kLinear && options.precompute_linear_kernel &&
      LinearGramNodes(rows, num_features, impl->mean, impl->inverse_std, &gram_nodes);
  if (precomputed) {
    gram_rows.resize(n);
    for (std::size_t i = 0; i < n; ++i) gram_rows[i] = gram_nodes.data() + i * (n + 2);
    problem.x = gram_rows.data();
    parameter.kernel_type = PRECOMPUTED;
  }
  impl->model = svm_train(&problem, &parameter);
  if (precomputed) {
    // The same model as a linear one: its support vectors are the standardised rows.
    impl->model->param.kernel_type = LINEAR;
    for (int k = 0; k < impl->model->l; ++k) impl->model->SV[k] = x[impl->model->sv_indices[k] - 1];
  }
  // svm_train copies weight arrays into the model's param; it must not keep our stack pointers.
  impl->model->param.weight_label = nullptr;
  impl->model->param.weight = nullptr;
  impl->model->param.nr_weight = 0;
  impl->sign = impl->model->label[0] == 1 ? 1 : -1;
  impl->PrepareDense();
  return SvmClassifier(std::move(impl));
}

double SvmClassifier::Decision(std::span<const double> row) const {
  ONRAL_CHECK(row.size() == impl_->mean.size());
  if (impl_->dense) {
    thread_local std::vector<double> x;
    x.resize(row.size());
    bool finite = true;
    for (std::size_t j = 0; j < row.size(); ++j) {
      x[j] = (row[j] - impl_->mean[j]) * impl_->inverse_std[j];
      finite = finite && std::isfinite(x[j]);
    }
    // A non-finite feature times an absent (0) one is NaN, which the sparse sum never forms.
    if (finite) return impl_->sign * impl_->DenseDecision(x.data());
  }
  return LibsvmDecision(row);
}

double SvmClassifier::LibsvmDecision(std::span<const double> row) const {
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
    scale << FormatDouble(impl_->mean[j]) << ' ' << FormatDouble(1.0 / impl_->inverse_std[j])
          << '\n';
  }
  WriteFileAtomically(model_path.string() + ".scale", scale.str());
}

namespace {

// Whitespace-separated tokens of one line.
std::vector<std::string_view> Tokens(std::string_view line) {
  std::vector<std::string_view> tokens;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
    const std::size_t start = i;
    while (i < line.size() && line[i] != ' ' && line[i] != '\t') ++i;
    if (i > start) tokens.push_back(line.substr(start, i - start));
  }
  return tokens;
}

bool ParseInt(std::string_view text, long long* value) {
  const auto result = std::from_chars(text.data(), text.data() + text.size(), *value);
  return !text.empty() && result.ec == std::errc() && result.ptr == text.data() + text.size();
}

bool ParseFinite(std::string_view text, double* value) {
  return ParseDouble(text, value) && std::isfinite(*value);
}

// The lines of a text file (without "\n" or a trailing "\r"), refusing folders, NUL bytes and
// a byte-order mark (svm_save_model never writes them; another tool wrote such a file).
std::vector<std::string> ReadLines(const std::string& path) {
  const std::string text = ReadFile(path);
  if (text.rfind("\xEF\xBB\xBF", 0) == 0)
    throw InputError(path + ":1: starts with a byte-order mark (expected plain ASCII)");
  std::vector<std::string> lines;
  std::size_t begin = 0;
  while (begin < text.size()) {
    std::size_t end = text.find('\n', begin);
    if (end == std::string::npos) end = text.size();
    std::string line = text.substr(begin, end - begin);
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.find('\0') != std::string::npos) {
      throw InputError(path + ":" + std::to_string(lines.size() + 1) +
                       ": NUL byte (not a text file)");
    }
    lines.push_back(std::move(line));
    begin = end + 1;
  }
  return lines;
}

// "<path>:<line>: <message>" for the line at `index`.
[[noreturn]] void FailAt(const std::string& path, std::size_t index, const std::string& message) {
  throw InputError(path + ":" + std::to_string(index + 1) + ": " + message);
}

// label and nr_sv (one value per class) or rho, probA and probB (one per pair of classes).
void ReadPerClassValues(const std::string& path, std::size_t i, const std::string& key,
                        const std::vector<std::string_view>& tokens, ModelFile* file) {
  const long long nr_class = file->nr_class;
  if (nr_class < 0) FailAt(path, i, "'" + key + "' before nr_class");
  const bool per_class = key == "label" || key == "nr_sv";
  const std::size_t values = tokens.size() - 1;
  const std::size_t expected = per_class ? nr_class : nr_class * (nr_class - 1) / 2;
  if (values != expected) {
    FailAt(path, i,
           "'" + key + "' expects " + std::to_string(expected) + " value" +
               (expected == 1 ? "" : "s") + " (nr_class " + std::to_string(nr_class) + "), got " +
               std::to_string(values));
  }
  for (std::size_t k = 1; k < tokens.size(); ++k) {
    if (per_class) {
      long long v = 0;
      if (!ParseInt(tokens[k], &v) || v < 0 || (key == "label" && v > 1) || v > INT_MAX) {
        FailAt(path, i,
               key + " value " + std::to_string(k) + ": expected " +
                   (key == "label" ? "0 or 1" : "a count") + ", got '" + ShownToken(tokens[k]) +
                   "'");
      }
      (key == "label" ? file->labels : file->nr_sv).push_back(static_cast<int>(v));
    } else {
      double v = 0;
      if (!ParseFinite(tokens[k], &v))
        FailAt(path, i,
               key + " value " + std::to_string(k) + ": expected a finite number, got '" +
                   ShownToken(tokens[k]) + "'");
      if (key == "rho") file->rho.push_back(v);
    }
  }
}

// The value of a one-value header key, or the per-class values of the others, into `file`.
void ReadHeaderValues(const std::string& path, std::size_t i, const std::string& key,
                      const std::vector<std::string_view>& tokens, ModelFile* file) {
  auto one_value = [&] {
    const std::size_t values = tokens.size() - 1;
    if (values != 1)
      FailAt(path, i, "'" + key + "' expects 1 value, got " + std::to_string(values));
    return tokens[1];
  };
  if (key == "svm_type") {
    if (one_value() != "c_svc")
      FailAt(path, i, "svm_type '" + ShownToken(tokens[1]) + "', expected c_svc");
  } else if (key == "kernel_type") {
    file->kernel = std::string(one_value());
    if (file->kernel != "linear" && file->kernel != "rbf")
      FailAt(path, i, "kernel_type '" + ShownToken(file->kernel) + "', expected linear or rbf");
  } else if (key == "gamma") {
    if (!ParseFinite(one_value(), &file->gamma) || !(file->gamma > 0))
      FailAt(path, i, "gamma: expected a finite number > 0, got '" + ShownToken(tokens[1]) + "'");
  } else if (key == "nr_class") {
    if (!ParseInt(one_value(), &file->nr_class) || file->nr_class < 1 || file->nr_class > 2) {
      FailAt(
          path, i,
          "nr_class: expected 1 or 2 (a binary classifier), got '" + ShownToken(tokens[1]) + "'");
    }
  } else if (key == "total_sv") {
    if (!ParseInt(one_value(), &file->total_sv) || file->total_sv < 0 || file->total_sv > INT_MAX) {
      FailAt(path, i,
             "total_sv: expected a count 0.." + std::to_string(INT_MAX) + ", got '" +
                 ShownToken(tokens[1]) + "'");
    }
  } else {
    ReadPerClassValues(path, i, key, tokens, file);
  }
}

// The header lines up to 'SV', each a known key given once; returns the index of the 'SV' line.
std::size_t ReadModelHeader(const std::string& path, const std::vector<std::string>& lines,
                            ModelFile* file) {
  static const std::set<std::string> kKeys = {"svm_type", "kernel_type", "gamma", "nr_class",
                                              "total_sv", "rho",         "label", "nr_sv",
                                              "probA",    "probB"};
  for (std::size_t i = 0; i < lines.size(); ++i) {
    const auto tokens = Tokens(lines[i]);
    if (tokens.empty()) continue;
    const std::string key(tokens[0]);
    if (key == "SV") {
      if (tokens.size() != 1) FailAt(path, i, "expected 'SV' alone on its line");
      return i;
    }
    if (!kKeys.count(key))
      FailAt(path, i,
             "unexpected header key '" + ShownToken(key) + "' (expected a binary C-SVC model)");
    if (const auto it = file->seen.find(key); it != file->seen.end()) {
      FailAt(path, i,
             "'" + key + "' repeated (first at line " + std::to_string(it->second + 1) + ")");
    }
    file->seen[key] = i;
    ReadHeaderValues(path, i, key, tokens, file);
  }
  FailAt(path, lines.empty() ? 0 : lines.size() - 1,
         "no 'SV' line (truncated or not a libsvm model)");
}

// The header as a whole: every key prediction needs, gamma exactly for rbf, probA with probB,
// two distinct labels, nr_sv summing to total_sv, and no support vector for a single class.
void CheckModelHeader(const std::string& path, std::size_t sv_line, const ModelFile& file) {
  const auto& seen = file.seen;
  for (const char* key :
       {"svm_type", "kernel_type", "nr_class", "total_sv", "rho", "label", "nr_sv"}) {
    if (!seen.count(key)) FailAt(path, sv_line, std::string("header has no '") + key + "' line");
  }
  if (file.kernel == "rbf" && !seen.count("gamma"))
    FailAt(path, seen.at("kernel_type"), "an rbf kernel needs a gamma line");
  if (file.kernel != "rbf" && seen.count("gamma"))
    FailAt(path, seen.at("gamma"), "gamma given for a linear kernel");
  if (seen.count("probA") != seen.count("probB"))
    FailAt(path, seen.count("probA") ? seen.at("probA") : seen.at("probB"),
           "probA and probB come together");
  if (file.nr_class == 2 && file.labels[0] == file.labels[1])
    FailAt(path, seen.at("label"), "the two labels are equal");
  long long sum = 0;
  for (long long n : file.nr_sv) sum += n;
  if (sum != file.total_sv) {
    FailAt(path, seen.at("nr_sv"),
           "nr_sv sums to " + std::to_string(sum) + ", total_sv (line " +
               std::to_string(seen.at("total_sv") + 1) + ") is " + std::to_string(file.total_sv));
  }
  // svm_train keeps no support vector when training saw one class; libsvm's reader would
  // store their coefficients in an array of none.
  if (file.nr_class == 1 && file.total_sv > 0) {
    FailAt(path, seen.at("total_sv"),
           "total_sv is " + std::to_string(file.total_sv) +
               " with nr_class 1 (a one-class model has no support vectors)");
  }
}

// One support-vector line: nr_class - 1 coefficients, then index:value pairs with finite
// values and increasing indices within 1..num_features.
void ReadSupportVector(const std::string& path, std::size_t k,
                       const std::vector<std::string_view>& tokens, std::size_t num_features,
                       ModelFile* file) {
  const std::size_t coefficients = static_cast<std::size_t>(file->nr_class - 1);
  if (tokens.size() < coefficients)
    FailAt(path, k,
           "expected " + std::to_string(coefficients) +
               " coefficient(s) before the index:value pairs");
  for (std::size_t c = 0; c < coefficients; ++c) {
    double v = 0;
    if (!ParseFinite(tokens[c], &v))
      FailAt(path, k, "coefficient: expected a finite number, got '" + ShownToken(tokens[c]) + "'");
    file->coefficients.push_back(v);
  }
  file->starts.push_back(file->nodes.size());
  long long last = 0;
  for (std::size_t t = coefficients; t < tokens.size(); ++t) {
    const std::string_view token = tokens[t];
    const std::size_t colon = token.find(':');
    long long index = 0;
    double value = 0;
    if (colon == std::string_view::npos || !ParseInt(token.substr(0, colon), &index) ||
        !ParseFinite(token.substr(colon + 1), &value)) {
      FailAt(path, k, "expected index:value with a finite value, got '" + ShownToken(token) + "'");
    }
    if (index < 1 || index > static_cast<long long>(num_features)) {
      FailAt(path, k,
             "index " + std::to_string(index) + " outside 1.." + std::to_string(num_features) +
                 " (the features of the .scale file)");
    }
    if (index <= last)
      FailAt(path, k,
             "index " + std::to_string(index) + " after " + std::to_string(last) +
                 ": indices must increase");
    last = index;
    file->nodes.push_back({static_cast<int>(index), value});
  }
  file->nodes.push_back({-1, 0.0});
}

// The lines after 'SV': total_sv support vectors, one a line, blank lines only at the end.
void ReadSupportVectors(const std::string& path, const std::vector<std::string>& lines,
                        std::size_t sv_line, std::size_t num_features, ModelFile* file) {
  std::size_t end = lines.size();
  while (end > sv_line + 1 && Tokens(lines[end - 1]).empty()) --end;
  const std::size_t present = end - (sv_line + 1);
  if (static_cast<long long>(present) != file->total_sv) {
    FailAt(path, file->seen.at("total_sv"),
           "total_sv is " + std::to_string(file->total_sv) + " but the file holds " +
               std::to_string(present) + " support-vector line" + (present == 1 ? "" : "s") +
               " (after line " + std::to_string(sv_line + 1) + ")");
  }
  for (std::size_t k = sv_line + 1; k < end; ++k)
    ReadSupportVector(path, k, Tokens(lines[k]), num_features, file);
}

// A model file read in full; its indices must lie within `num_features`.
ModelFile ReadModelFile(const std::string& path, std::size_t num_features) {
  const std::vector<std::string> lines = ReadLines(path);
  ModelFile file;
  const std::size_t sv_line = ReadModelHeader(path, lines, &file);
  CheckModelHeader(path, sv_line, file);
  ReadSupportVectors(path, lines, sv_line, num_features, &file);
  return file;
}

// The `.scale` file beside a model: one 'mean std' a line ('#' starts a comment).
void ReadScaleFile(const std::string& scale_path, std::vector<double>* mean,
                   std::vector<double>* inverse_std) {
  const std::vector<std::string> lines = ReadLines(scale_path);
  for (std::size_t i = 0; i < lines.size(); ++i) {
    const auto tokens = Tokens(lines[i]);
    if (tokens.empty() || tokens[0].front() == '#') continue;
    const std::string where = scale_path + ":" + std::to_string(i + 1) + ": ";
    if (tokens.size() != 2)
      throw InputError(where + "expected 'mean std', got " + std::to_string(tokens.size()) +
                       " fields");
    double m = 0, sd = 0;
    if (!ParseFinite(tokens[0], &m))
      throw InputError(where + "mean: expected a finite number, got '" + ShownToken(tokens[0]) +
                       "'");
    if (!ParseFinite(tokens[1], &sd) || !(sd > 0) || !std::isfinite(1.0 / sd)) {
      throw InputError(where + "std: expected a finite number > 0, got '" + ShownToken(tokens[1]) +
                       "'");
    }
    mean->push_back(m);
    inverse_std->push_back(1.0 / sd);
  }
  if (mean->empty())
    throw InputError(scale_path + ": empty file (expected one 'mean std' per feature)");
}

}  // namespace

void SvmClassifier::Impl::Adopt(ModelFile file) {
  loaded = std::make_unique<LoadedModel>();
  LoadedModel& own = *loaded;
  own.file = std::move(file);
  ModelFile& f = own.file;
  own.coefficient_rows[0] = f.coefficients.data();
  for (std::size_t start : f.starts) own.vectors.push_back(f.nodes.data() + start);
  svm_model& m = own.model;
  m.param.svm_type = C_SVC;
  m.param.kernel_type = f.kernel == "rbf" ? RBF : LINEAR;
  m.param.gamma = f.gamma;
  m.nr_class = static_cast<int>(f.nr_class);
  m.l = static_cast<int>(f.total_sv);
  m.SV = own.vectors.data();
  m.sv_coef = own.coefficient_rows;
  m.rho = f.rho.data();
  m.label = f.labels.data();
  m.nSV = f.nr_sv.data();
  m.free_sv = 0;
  model = &m;
}

SvmClassifier SvmClassifier::Load(const std::filesystem::path& model_path) {
  auto impl = std::make_unique<Impl>();
  ReadScaleFile(model_path.string() + ".scale", &impl->mean, &impl->inverse_std);
  impl->Adopt(ReadModelFile(model_path.string(), impl->mean.size()));
  impl->sign = impl->model->label[0] == 1 ? 1 : -1;
  impl->PrepareDense();
  return SvmClassifier(std::move(impl));
}

namespace {
using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// Kernel values between the rows of a and b (both standardised).
RowMatrix KernelMatrix(const RowMatrix& a, const RowMatrix& b, const SvmOptions& options,
                       double gamma) {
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
void AppendKernelNodes(const RowMatrix& k, Eigen::Index row, double id,
                       std::vector<svm_node>* nodes) {
  nodes->push_back({0, id});
  for (Eigen::Index j = 0; j < k.cols(); ++j)
    nodes->push_back({static_cast<int>(j + 1), k(row, j)});
  nodes->push_back({-1, 0.0});
}
}  // namespace

struct SharedKernel::Impl {
  SvmOptions options;
  double gamma = 0;
  std::size_t num_features = 0;
  RowMatrix standardised;  // training rows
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
  impl_->inverse_std =
      (centred.colwise().squaredNorm().transpose() / static_cast<double>(n)).cwiseSqrt();
  for (Eigen::Index j = 0; j < impl_->inverse_std.size(); ++j) {
    const double sd = impl_->inverse_std(j);
    impl_->inverse_std(j) = sd > 1e-12 ? 1.0 / sd : 1.0;
  }
  impl_->standardised = centred.array().rowwise() * impl_->inverse_std.transpose().array();
  const RowMatrix gram =
      KernelMatrix(impl_->standardised, impl_->standardised, options, impl_->gamma);
  impl_->train_nodes.reserve(static_cast<std::size_t>(n * (n + 2)));
  for (Eigen::Index i = 0; i < n; ++i)
    AppendKernelNodes(gram, i, static_cast<double>(i + 1), &impl_->train_nodes);
}

SharedKernel::~SharedKernel() = default;

std::size_t SharedKernel::size() const {
  return static_cast<std::size_t>(impl_->standardised.rows());
}

void SharedKernel::SetQueries(std::span<const double> rows) {
  ONRAL_CHECK(rows.size() % impl_->num_features == 0);
  impl_->query_nodes.clear();
  impl_->num_queries = rows.size() / impl_->num_features;
  if (impl_->num_queries == 0) return;
  const RowMatrix k =
      KernelMatrix(impl_->Standardise(rows), impl_->standardised, impl_->options, impl_->gamma);
  impl_->query_nodes.reserve(impl_->num_queries * (size() + 2));
  for (Eigen::Index i = 0; i < k.rows(); ++i) AppendKernelNodes(k, i, 0.0, &impl_->query_nodes);
}

std::vector<double> SharedKernel::TrainAndDecide(const std::vector<std::size_t>& train,
                                                 const std::vector<bool>& labels) const {
  ONRAL_CHECK(train.size() == labels.size() && !train.empty());
  const std::size_t positives =
      static_cast<std::size_t>(std::count(labels.begin(), labels.end(), true));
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
