#include "extract/feature_table.h"

#include <cmath>
#include <set>
#include <stdexcept>
#include <tuple>

#include "common/atomic_file.h"
#include "common/csv.h"

namespace onral::extract {

void FeatureTable::AddRow(const std::string& object_name, int trial_number,
                          std::span<const double> features) {
  if (object.empty() && values.empty()) num_features = features.size();
  if (features.size() != num_features) {
    throw std::invalid_argument("feature row of " + object_name + " trial " +
                                std::to_string(trial_number) + " has " +
                                std::to_string(features.size()) + " values, expected " +
                                std::to_string(num_features));
  }
  object.push_back(object_name);
  trial.push_back(trial_number);
  values.insert(values.end(), features.begin(), features.end());
}

FeatureTable ReadFeatureTable(const std::filesystem::path& path) {
  auto reader = CsvReader::FromFile(path);
  if (!reader.Next()) throw InputError(path.string() + ": empty file (expected a header row)");
  if (reader.size() < 2 || Trim(reader.field(0)) != "object" || Trim(reader.field(1)) != "trial") {
    reader.Fail("expected header 'object,trial,f0,...'");
  }
  FeatureTable table;
  table.num_features = reader.size() - 2;
  const std::size_t columns = reader.size();
  std::set<std::pair<std::string, int>> seen;
  std::vector<double> row(table.num_features);
  while (reader.Next()) {
    if (reader.size() != columns) {
      reader.Fail("expected " + std::to_string(columns) + " columns, got " +
                  std::to_string(reader.size()));
    }
    std::string object(Trim(reader.field(0)));
    if (object.empty()) reader.Fail("field object (column 1) is empty");
    long trial = reader.Integer(1, "trial");
    for (std::size_t j = 0; j < table.num_features; ++j) {
      row[j] = reader.Number(j + 2, "f" + std::to_string(j));
      if (!std::isfinite(row[j])) {
        reader.Fail("field f" + std::to_string(j) + " (column " + std::to_string(j + 3) +
                    "): value is not finite");
      }
    }
    if (!seen.emplace(object, static_cast<int>(trial)).second) {
      reader.Fail("duplicate row for object " + object + " trial " + std::to_string(trial));
    }
    table.AddRow(object, static_cast<int>(trial), row);
  }
  return table;
}

void WriteFeatureTable(const std::filesystem::path& path, const FeatureTable& table) {
  AtomicFileWriter writer(path);
  auto& out = writer.stream();
  out << "object,trial";
  for (std::size_t j = 0; j < table.num_features; ++j) out << ",f" << j;
  out << '\n';
  for (std::size_t i = 0; i < table.num_rows(); ++i) {
    out << CsvEscape(table.object[i]) << ',' << table.trial[i];
    for (double v : table.row(i)) out << ',' << FormatDouble(v);
    out << '\n';
  }
  writer.Commit();
}

LabelTable ReadLabelTable(const std::filesystem::path& path) {
  auto reader = CsvReader::FromFile(path);
  if (!reader.Next()) throw InputError(path.string() + ": empty file (expected a header row)");
  if (reader.size() != 3 || Trim(reader.field(0)) != "object" ||
      Trim(reader.field(1)) != "attribute" || Trim(reader.field(2)) != "value") {
    reader.Fail("expected header 'object,attribute,value'");
  }
  LabelTable labels;
  while (reader.Next()) {
    if (reader.size() != 3) {
      reader.Fail("expected 3 columns, got " + std::to_string(reader.size()));
    }
    std::string object(Trim(reader.field(0)));
    std::string attribute(Trim(reader.field(1)));
    if (object.empty() || attribute.empty()) reader.Fail("empty object or attribute");
    long value = reader.Integer(2, "value");
    if (value != 0 && value != 1) reader.Fail("field value (column 3): expected 0 or 1");
    labels.Set(object, attribute, value == 1);
  }
  return labels;
}

void WriteLabelTable(const std::filesystem::path& path, const LabelTable& labels) {
  std::set<std::tuple<std::string, std::string, bool>> rows;
  for (const auto& [attribute, objects] : labels.by_attribute) {
    for (const auto& [object, value] : objects) rows.emplace(object, attribute, value);
  }
  AtomicFileWriter writer(path);
  writer.stream() << "object,attribute,value\n";
  for (const auto& [object, attribute, value] : rows) {
    writer.stream() << CsvEscape(object) << ',' << CsvEscape(attribute) << ',' << (value ? 1 : 0)
                    << '\n';
  }
  writer.Commit();
}

}  // namespace onral::extract
