#include "learn/observation_model.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "common/atomic_file.h"
#include "common/csv.h"
#include "common/format.h"

namespace onral::learn {

const ObservationModelEntry* ObservationModel::Find(const std::string& attribute,
                                                    const std::string& behavior) const {
  for (const auto& entry : entries) {
    if (entry.attribute == attribute && entry.behavior == behavior) return &entry;
  }
  return nullptr;
}

namespace {
std::vector<std::string> Unique(const std::vector<ObservationModelEntry>& entries,
                                std::string ObservationModelEntry::*field) {
  std::vector<std::string> out;
  for (const auto& entry : entries) {
    if (std::find(out.begin(), out.end(), entry.*field) == out.end()) out.push_back(entry.*field);
  }
  return out;
}
}  // namespace

std::vector<std::string> ObservationModel::Behaviors() const {
  return Unique(entries, &ObservationModelEntry::behavior);
}
std::vector<std::string> ObservationModel::Attributes() const {
  return Unique(entries, &ObservationModelEntry::attribute);
}

bool IsLearnFolder(const std::filesystem::path& dir) {
  namespace fs = std::filesystem;
  const fs::path folder = dir.empty() ? fs::path(".") : dir;
  std::error_code error;
  return (fs::is_directory(folder / "features", error) &&
          fs::exists(folder / "labels.csv", error)) ||
         fs::is_directory(folder / "cv", error);
}

void CheckLearnComplete(const std::filesystem::path& dir, const std::string& output) {
  namespace fs = std::filesystem;
  if (!IsLearnFolder(dir)) return;
  const fs::path marker = (dir.empty() ? fs::path(".") : dir) / kLearnCompleteFile;
  std::error_code error;
  if (!fs::is_regular_file(marker, error)) {
    throw InputError(
        marker.string() +
        ": missing: the last onral-learn run in this folder did not finish (rerun it)");
  }
  if (output.empty()) return;
  auto reader = CsvReader::FromFile(marker, '\t');
  while (reader.Next()) {
    if (Trim(reader.field(0)) == output) return;
  }
  throw InputError(marker.string() + ": the last onral-learn run did not write " + output +
                   " (run without --no-models)");
}

ObservationModel ReadObservationModel(const std::filesystem::path& path) {
  static const char* kHeader[] = {"attribute", "behavior", "tp",    "fp",
                                  "fn",        "tn",       "kappa", "n_labeled"};
  CheckLearnComplete(path.parent_path());
  std::string text = ReadFile(path);
  if (text.rfind("\xEF\xBB\xBF", 0) == 0) text.erase(0, 3);  // a spreadsheet's byte-order mark
  auto reader = CsvReader::FromString(std::move(text), path.string());
  if (!reader.Next()) throw InputError(path.string() + ": empty file (expected a header row)");
  bool header_ok = reader.size() == 8;
  for (std::size_t i = 0; header_ok && i < 8; ++i) header_ok = Trim(reader.field(i)) == kHeader[i];
  if (!header_ok) reader.Fail("expected header 'attribute,behavior,tp,fp,fn,tn,kappa,n_labeled'");
  ObservationModel model;
  while (reader.Next()) {
    if (reader.size() != 8) reader.Fail("expected 8 columns, got " + std::to_string(reader.size()));
    ObservationModelEntry entry;
    entry.attribute = std::string(Trim(reader.field(0)));
    entry.behavior = std::string(Trim(reader.field(1)));
    if (entry.attribute.empty() || entry.behavior.empty())
      reader.Fail("empty attribute or behavior");
    double* counts[] = {&entry.tp, &entry.fp, &entry.fn, &entry.tn};
    for (int k = 0; k < 4; ++k) {
      *counts[k] = reader.Number(2 + k, kHeader[2 + k]);
      if (!(*counts[k] > 0) || !std::isfinite(*counts[k])) {
        reader.Fail(std::string("field ") + kHeader[2 + k] +
                    ": smoothed counts must be finite and > 0 (add-one smoothing)");
      }
    }
    entry.kappa = reader.Number(6, "kappa");
    if (!std::isfinite(entry.kappa)) reader.Fail("field kappa (column 7): value is not finite");
    const double n_labeled = reader.Number(7, "n_labeled");
    if (!(n_labeled >= 0 && n_labeled <= std::numeric_limits<int>::max()) ||
        n_labeled != std::floor(n_labeled)) {
      reader.Fail("field n_labeled: expected a count 0.." +
                  std::to_string(std::numeric_limits<int>::max()));
    }
    entry.n_labeled = static_cast<int>(n_labeled);
    if (model.Find(entry.attribute, entry.behavior) != nullptr) {
      reader.Fail("duplicate entry for " + entry.attribute + "," + entry.behavior);
    }
    model.entries.push_back(std::move(entry));
  }
  return model;
}

void WriteObservationModel(const std::filesystem::path& path, const ObservationModel& model) {
  AtomicFileWriter writer(path);
  auto& out = writer.stream();
  out << "attribute,behavior,tp,fp,fn,tn,kappa,n_labeled\n";
  for (const auto& e : model.entries) {
    out << e.attribute << ',' << e.behavior << ',' << FormatDouble(e.tp) << ','
        << FormatDouble(e.fp) << ',' << FormatDouble(e.fn) << ',' << FormatDouble(e.tn) << ','
        << FormatDouble(e.kappa) << ',' << e.n_labeled << '\n';
  }
  writer.Commit();
}

}  // namespace onral::learn
