#include "extract/feature_table.h"

#include <charconv>
#include <climits>
#include <cmath>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>
#include <tuple>

#include "common/atomic_file.h"
#include "common/csv.h"
#include "common/format.h"

namespace onral::extract {

void FeatureTable::AddRow(const std::string& object_name, int trial_number,
                          std::span<const double> features) {
  if (object.empty() && values.empty()) num_features = features.size();
  if (features.size() != num_features) {
    throw std::invalid_argument(
        "feature row of " + object_name + " trial " + std::to_string(trial_number) + " has " +
        std::to_string(features.size()) + " values, expected " + std::to_string(num_features));
  }
  object.push_back(object_name);
  trial.push_back(trial_number);
  values.insert(values.end(), features.begin(), features.end());
}

namespace {

// A CSV reader over the whole file, refusing folders and dropping a UTF-8 byte-order mark
// (spreadsheets write one) so the header reads as typed.
CsvReader OpenCsv(const std::filesystem::path& path) {
  std::error_code error;
  if (std::filesystem::is_directory(path, error))
    throw InputError(path.string() + ": is a directory, expected a CSV file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path.string() + ": cannot open for reading");
  std::ostringstream buffer;
  buffer << in.rdbuf();
  if (in.bad()) throw InputError(path.string() + ": cannot read");
  std::string text = buffer.str();
  if (text.rfind("\xEF\xBB\xBF", 0) == 0) text.erase(0, 3);
  return CsvReader::FromString(std::move(text), path.string());
}

// A trial number: plain decimal digits within int (as the recordings number them).
int ParseTrial(const CsvReader& reader, std::size_t column) {
  const std::string_view text = Trim(reader.field(column));
  long long value = -1;
  const auto result = std::from_chars(text.data(), text.data() + text.size(), value);
  if (text.empty() || result.ec != std::errc() || result.ptr != text.data() + text.size() ||
      value < 0 || value > INT_MAX) {
    reader.Fail("field trial (column " + std::to_string(column + 1) +
                "): expected a trial number 0.." + std::to_string(INT_MAX) + ", got '" +
                std::string(text) + "'");
  }
  return static_cast<int>(value);
}

// An attribute name that can be a folder name and a CSV field as written (models/<attribute>/,
// observation_model.csv).
bool IsPlainName(const std::string& name) {
  if (name.empty() || name == "." || name == "..") return false;
  return name.find_first_of("/\\,\"\n\r") == std::string::npos;
}

}  // namespace

FeatureTable ReadFeatureTable(const std::filesystem::path& path) {
  auto reader = OpenCsv(path);
  if (!reader.Next()) throw InputError(path.string() + ": empty file (expected a header row)");
  if (reader.size() < 2 || Trim(reader.field(0)) != "object" || Trim(reader.field(1)) != "trial") {
    reader.Fail("expected header 'object,trial,f0,...'");
  }
  {
    std::map<std::string_view, std::size_t> names;  // column name -> 1-based column
    for (std::size_t j = 0; j < reader.size(); ++j) {
      const std::string_view name = Trim(reader.field(j));
      if (name.empty())
        reader.Fail("column " + std::to_string(j + 1) + " of the header has no name");
      const auto [it, fresh] = names.emplace(name, j + 1);
      if (!fresh) {
        reader.Fail("duplicate column name '" + std::string(name) + "' (columns " +
                    std::to_string(it->second) + " and " + std::to_string(j + 1) + ")");
      }
    }
  }
  if (reader.size() == 2)
    reader.Fail("header has no feature columns (expected 'object,trial,f0,...')");
  const int header_line = reader.line();
  FeatureTable table;
  table.num_features = reader.size() - 2;
  const std::size_t columns = reader.size();
  std::map<std::pair<std::string, int>, int> seen;  // (object, trial) -> line
  std::vector<double> row(table.num_features);
  while (reader.Next()) {
    if (reader.size() != columns) {
      reader.Fail("expected " + std::to_string(columns) + " columns, got " +
                  std::to_string(reader.size()));
    }
    std::string object(Trim(reader.field(0)));
    if (object.empty()) reader.Fail("field object (column 1) is empty");
    const int trial = ParseTrial(reader, 1);
    for (std::size_t j = 0; j < table.num_features; ++j) {
      if (!ParseDouble(reader.field(j + 2), &row[j])) {
        reader.Fail("field f" + std::to_string(j) + " (column " + std::to_string(j + 3) +
                    "): expected a number, got '" + std::string(reader.field(j + 2)) + "'");
      }
      if (!std::isfinite(row[j])) {
        reader.Fail("field f" + std::to_string(j) + " (column " + std::to_string(j + 3) +
                    "): value is not finite");
      }
    }
    const auto [it, fresh] = seen.emplace(std::make_pair(object, trial), reader.line());
    if (!fresh) {
      reader.Fail("duplicate row for object " + object + " trial " + std::to_string(trial) +
                  " (also at line " + std::to_string(it->second) + ")");
    }
    table.AddRow(object, trial, row);
  }
  if (table.num_rows() == 0) {
    throw InputError(path.string() + ":" + std::to_string(header_line) +
                     ": a header and no rows (expected one row per trial)");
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
  auto reader = OpenCsv(path);
  if (!reader.Next()) throw InputError(path.string() + ": empty file (expected a header row)");
  if (reader.size() != 3 || Trim(reader.field(0)) != "object" ||
      Trim(reader.field(1)) != "attribute" || Trim(reader.field(2)) != "value") {
    reader.Fail("expected header 'object,attribute,value'");
  }
  LabelTable labels;
  std::map<std::pair<std::string, std::string>, int> seen;  // (object, attribute) -> line
  while (reader.Next()) {
    if (reader.size() != 3) {
      reader.Fail("expected 3 columns, got " + std::to_string(reader.size()));
    }
    std::string object(Trim(reader.field(0)));
    std::string attribute(Trim(reader.field(1)));
    if (object.empty() || attribute.empty()) reader.Fail("empty object or attribute");
    long value = reader.Integer(2, "value");
    if (value != 0 && value != 1) reader.Fail("field value (column 3): expected 0 or 1");
    if (!IsPlainName(attribute)) {
      reader.Fail("field attribute (column 2): '" + attribute +
                  "' is not a plain name (no '/', '\\', ',', quote, line break, '.' or '..'; it "
                  "names a models/ folder)");
    }
    const auto [it, fresh] = seen.emplace(std::make_pair(object, attribute), reader.line());
    if (!fresh) {
      const auto previous = labels.by_attribute[attribute].at(object);
      if (previous != (value == 1)) {
        reader.Fail("object " + object + " attribute " + attribute + " is " +
                    std::to_string(value) + " here but " + (previous ? "1" : "0") + " at line " +
                    std::to_string(it->second));
      }
      continue;  // the same label twice
    }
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
