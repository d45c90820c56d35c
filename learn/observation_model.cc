#include "learn/observation_model.h"

#include <algorithm>

#include "common/atomic_file.h"
#include "common/csv.h"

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

ObservationModel ReadObservationModel(const std::filesystem::path& path) {
  static const char* kHeader[] = {"attribute", "behavior", "tp", "fp", "fn", "tn", "kappa",
                                  "n_labeled"};
  auto reader = CsvReader::FromFile(path);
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
    double* counts[] = {&entry.tp, &entry.fp, &entry.fn, &entry.tn};
    for (int k = 0; k < 4; ++k) {
      *counts[k] = reader.Number(2 + k, kHeader[2 + k]);
      if (!(*counts[k] > 0)) {
        reader.Fail(std::string("field ") + kHeader[2 + k] +
                    ": smoothed counts must be > 0 (add-one smoothing)");
      }
    }
    entry.kappa = reader.Number(6, "kappa");
    entry.n_labeled = static_cast<int>(reader.Integer(7, "n_labeled"));
    if (entry.n_labeled < 0) reader.Fail("field n_labeled: must be >= 0");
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
