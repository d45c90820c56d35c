#include "extract/dataset_import.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <set>
#include <sstream>
#include <stdexcept>

#include "common/atomic_file.h"
#include "common/csv.h"
#include "common/format.h"
#include "extract/feature_table.h"

namespace onral::extract {
namespace {

namespace fs = std::filesystem;

constexpr int kTrialsPerObject = 5;

struct BehaviorName {
  const char* published;
  const char* canonical;
};
// Longest names first, so "lift_slow" wins over a hypothetical "lift".
constexpr BehaviorName kCy101Behaviors[] = {
    {"lift_slow", "lift"}, {"low_drop", "drop"}, {"crush", "press"}, {"look", "look"},
    {"grasp", "grasp"},    {"hold", "hold"},     {"shake", "shake"}, {"push", "push"},
    {"tap", "tap"},        {"poke", "poke"}};
constexpr BehaviorName kIspy32Behaviors[] = {{"look", "look"}, {"grasp", "grasp"}, {"lift", "lift"},
                                             {"hold", "hold"}, {"lower", "lower"}, {"drop", "drop"},
                                             {"push", "push"}, {"press", "press"}};

// docs/design.md "Costs": CY101's action_costs.txt lacks hold and press (crush).
const std::map<std::string, double> kCy101DesignCosts = {
    {"look", 0.5}, {"grasp", 4.5}, {"lift", 2.6}, {"hold", 1.0}, {"shake", 3.8},
    {"drop", 2.6}, {"push", 4.5},  {"tap", 4.2},  {"poke", 4.1}, {"press", 22.0}};

std::string Join(const std::vector<std::string>& items, std::size_t max_items) {
  std::string out;
  for (std::size_t i = 0; i < items.size() && i < max_items; ++i) {
    if (i) out += ", ";
    out += items[i];
  }
  if (items.size() > max_items) out += ", ... (" + std::to_string(items.size()) + " in all)";
  return out;
}

// Splits "<behavior>_<modality>" using the dataset's behavior names.
bool SplitContext(const std::string& stem, const BehaviorName* begin, const BehaviorName* end,
                  std::string* behavior, std::string* modality) {
  for (auto it = begin; it != end; ++it) {
    std::string prefix = std::string(it->published) + "_";
    if (stem.rfind(prefix, 0) == 0 && stem.size() > prefix.size()) {
      *behavior = it->canonical;
      *modality = stem.substr(prefix.size());
      return true;
    }
  }
  return false;
}

std::vector<fs::path> FeatureFiles(const fs::path& dir) {
  if (!fs::is_directory(dir)) throw InputError(dir.string() + ": no such folder");
  std::vector<fs::path> files;
  for (const auto& entry : fs::directory_iterator(dir)) {
    if (entry.is_regular_file() && entry.path().extension() == ".txt")
      files.push_back(entry.path());
  }
  std::sort(files.begin(), files.end());
  return files;
}

// Rows kept for one context, with the counts of every quirk met while reading it.
struct ContextRows {
  FeatureTable table;
  int rows_read = 0;
  int no_object_rows = 0;
  int alias_rows = 0;
  std::vector<std::string> unknown_keys;  // "key (line n)"
  std::vector<std::string> non_finite;    // "object trial k (line n)"
  std::vector<std::string> duplicates;    // "object trial k (line n)"
  std::vector<std::string> wrong_width;   // "key (line n: c columns, expected m)"
};

void AddChecked(ContextRows* rows, const CsvReader& reader, const std::string& object, int trial,
                std::vector<double>& values, std::set<std::pair<std::string, int>>* seen) {
  for (double v : values) {
    if (!std::isfinite(v)) {
      rows->non_finite.push_back(object + " trial " + std::to_string(trial) + " (line " +
                                 std::to_string(reader.line()) + ")");
      return;
    }
  }
  if (!seen->emplace(object, trial).second) {
    rows->duplicates.push_back(object + " trial " + std::to_string(trial) + " (line " +
                               std::to_string(reader.line()) + ")");
    return;
  }
  rows->table.AddRow(object, trial, values);
}

// The most common column count of a published file: rows of another width are quirks of the
// release (CY101's hold_haptics.txt has one row 7 values short), dropped and reported.
std::size_t ModalColumnCount(const fs::path& file) {
  auto reader = CsvReader::FromFile(file);
  std::map<std::size_t, int> count;
  while (reader.Next()) ++count[reader.size()];
  if (count.empty()) throw InputError(file.string() + ": empty file (expected feature rows)");
  return std::max_element(count.begin(), count.end(),
                          [](auto& a, auto& b) { return a.second < b.second; })
      ->first;
}

// Reads feature values from column `first` on; false (and reported) if the row's width is
// not the file's.
bool ReadValues(const CsvReader& reader, std::size_t first, std::size_t columns, ContextRows* rows,
                std::vector<double>* values) {
  if (reader.size() != columns) {
    rows->wrong_width.push_back(
        std::string(Trim(reader.field(0))) + " (line " + std::to_string(reader.line()) + ": " +
        std::to_string(reader.size()) + " columns, expected " + std::to_string(columns) + ")");
    return false;
  }
  if (columns <= first) reader.Fail("row has no feature values");
  values->resize(columns - first);
  for (std::size_t j = first; j < columns; ++j) {
    (*values)[j - first] = reader.Number(j, "f" + std::to_string(j - first));
  }
  return true;
}

// Sorted by (object, trial) so files diff cleanly between runs.
FeatureTable Sorted(const FeatureTable& table) {
  std::vector<std::size_t> order(table.num_rows());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return std::tie(table.object[a], table.trial[a]) < std::tie(table.object[b], table.trial[b]);
  });
  FeatureTable sorted;
  sorted.num_features = table.num_features;
  for (std::size_t i : order) sorted.AddRow(table.object[i], table.trial[i], table.row(i));
  return sorted;
}

std::string DescribeContext(const std::string& dataset, const std::string& file,
                            const std::string& context, const ContextRows& rows,
                            const std::vector<std::string>& objects) {
  std::ostringstream line;
  line << dataset << ": " << file << " -> " << context << ".csv: " << rows.rows_read << " rows, "
       << rows.table.num_rows() << " kept, width " << rows.table.num_features;
  if (rows.no_object_rows) line << "; " << rows.no_object_rows << " no_object rows skipped";
  if (rows.alias_rows)
    line << "; " << rows.alias_rows << " <family>_t1_<k> keys read as <family>_1 trial k";
  if (!rows.unknown_keys.empty())
    line << "; " << rows.unknown_keys.size()
         << " unknown keys skipped: " << Join(rows.unknown_keys, 3);
  if (!rows.non_finite.empty())
    line << "; " << rows.non_finite.size()
         << " non-finite rows dropped: " << Join(rows.non_finite, 3);
  if (!rows.wrong_width.empty())
    line << "; " << rows.wrong_width.size()
         << " rows of the wrong width dropped: " << Join(rows.wrong_width, 3);
  if (!rows.duplicates.empty())
    line << "; " << rows.duplicates.size()
         << " duplicate rows skipped (first kept): " << Join(rows.duplicates, 3);
  std::set<std::pair<std::string, int>> present;
  for (std::size_t i = 0; i < rows.table.num_rows(); ++i)
    present.emplace(rows.table.object[i], rows.table.trial[i]);
  std::vector<std::string> missing;
  for (const auto& object : objects) {
    for (int t = 1; t <= kTrialsPerObject; ++t) {
      if (!present.count({object, t})) missing.push_back(object + " trial " + std::to_string(t));
    }
  }
  if (!missing.empty()) line << "; " << missing.size() << " trials missing: " << Join(missing, 3);
  return line.str();
}

std::map<std::string, double> ReadCosts(const fs::path& path, char delimiter,
                                        const BehaviorName* begin, const BehaviorName* end,
                                        ImportReport* report) {
  auto reader = CsvReader::FromFile(path, delimiter);
  std::map<std::string, double> costs;
  while (reader.Next()) {
    if (reader.size() < 2)
      reader.Fail("expected 'behavior cost', got " + std::to_string(reader.size()) + " fields");
    std::string name(Trim(reader.field(0)));
    std::string canonical;
    for (auto it = begin; it != end; ++it) {
      if (name == it->published || name == it->canonical) canonical = it->canonical;
    }
    if (canonical.empty()) reader.Fail("unknown behavior '" + name + "'");
    double cost = reader.Number(1, "cost");
    if (!(cost > 0)) reader.Fail("field cost: must be > 0");
    costs[canonical] = cost;
  }
  if (costs.empty()) throw InputError(path.string() + ": empty file (expected behavior costs)");
  return costs;
}

void WriteCosts(const fs::path& path, const std::map<std::string, double>& costs) {
  AtomicFileWriter writer(path);
  writer.stream() << "behavior,cost\n";
  for (const auto& [behavior, cost] : costs)
    writer.stream() << behavior << ',' << FormatDouble(cost) << '\n';
  writer.Commit();
}

ImportReport ImportCy101(const ImportOptions& options) {
  ImportReport report;
  const fs::path& src = options.source_dir;
  // Objects.
  std::vector<std::string> objects;
  {
    auto reader = CsvReader::FromFile(src / "objects.txt", '\t');
    while (reader.Next()) {
      std::string name(Trim(reader.field(0)));
      if (name == "no_object") {
        report.summary.push_back(
            "cy101: objects.txt: 'no_object' (recordings without an object) left out");
        continue;
      }
      objects.push_back(name);
    }
    if (objects.empty())
      throw InputError((src / "objects.txt").string() + ": empty file (expected object names)");
  }
  const std::set<std::string> known(objects.begin(), objects.end());

  // Labels: absent words are false (README); words trimmed of stray spaces.
  LabelTable labels;
  {
    auto reader = CsvReader::FromFile(src / "cy101_labels.csv");
    if (!reader.Next() || reader.size() != 2 || Trim(reader.field(0)) != "object")
      throw InputError((src / "cy101_labels.csv").string() + ":1: expected header 'object,words'");
    std::map<std::string, std::set<std::string>> words_of;
    std::set<std::string> vocabulary;
    std::vector<std::string> unknown_objects;
    int trimmed = 0;
    while (reader.Next()) {
      if (reader.size() != 2)
        reader.Fail("expected 2 columns (object,\"words\"), got " + std::to_string(reader.size()));
      std::string object(Trim(reader.field(0)));
      if (!known.count(object)) {
        if (object != "no_object") unknown_objects.push_back(object);
        continue;
      }
      std::string_view words = reader.field(1);
      std::size_t start = 0;
      while (start <= words.size()) {
        std::size_t comma = words.find(',', start);
        if (comma == std::string_view::npos) comma = words.size();
        std::string_view raw = words.substr(start, comma - start);
        std::string_view word = Trim(raw);
        if (word.size() != raw.size()) ++trimmed;
        if (!word.empty()) {
          words_of[object].insert(std::string(word));
          vocabulary.insert(std::string(word));
        }
        start = comma + 1;
      }
    }
    std::vector<std::string> unlabeled;
    for (const auto& object : objects) {
      if (!words_of.count(object)) unlabeled.push_back(object);
    }
    for (const auto& attribute : vocabulary) {
      for (const auto& object : objects) {
        if (std::find(unlabeled.begin(), unlabeled.end(), object) != unlabeled.end()) continue;
        labels.Set(object, attribute, words_of[object].count(attribute) > 0);
      }
    }
    report.num_attributes = static_cast<int>(vocabulary.size());
    std::ostringstream line;
    line << "cy101: cy101_labels.csv: " << vocabulary.size() << " attribute words over "
         << words_of.size() << " objects (absent word = false); " << trimmed
         << " words had stray spaces, trimmed";
    if (!unknown_objects.empty())
      line << "; rows of objects not in objects.txt skipped: " << Join(unknown_objects, 3);
    if (!unlabeled.empty())
      line << "; objects without a label row (no labels): " << Join(unlabeled, 3);
    report.summary.push_back(line.str());
  }

  // Features.
  for (const auto& file : FeatureFiles(src / "sensorimotor_features")) {
    std::string behavior, modality;
    if (!SplitContext(file.stem().string(), std::begin(kCy101Behaviors), std::end(kCy101Behaviors),
                      &behavior, &modality)) {
      report.summary.push_back("cy101: " + file.filename().string() +
                               ": not a <behavior>_<modality> file, skipped");
      continue;
    }
    const std::size_t columns = ModalColumnCount(file);
    auto reader = CsvReader::FromFile(file);
    ContextRows rows;
    std::set<std::pair<std::string, int>> seen;
    std::vector<double> values;
    while (reader.Next()) {
      ++rows.rows_read;
      std::string key(Trim(reader.field(0)));
      if (!ReadValues(reader, 1, columns, &rows, &values)) continue;
      if (key.rfind("no_object", 0) == 0) {
        ++rows.no_object_rows;
        continue;
      }
      std::string object;
      int trial = 0;
      bool alias = false;
      if (!ParseCy101Key(key, &object, &trial, &alias) || !known.count(object)) {
        rows.unknown_keys.push_back(key + " (line " + std::to_string(reader.line()) + ")");
        continue;
      }
      if (alias) ++rows.alias_rows;
      AddChecked(&rows, reader, object, trial, values, &seen);
    }
    if (rows.rows_read == 0)
      throw InputError(file.string() + ": empty file (expected feature rows)");
    const std::string context = behavior + "_" + modality;
    WriteFeatureTable(options.out_dir / "features" / (context + ".csv"), Sorted(rows.table));
    report.summary.push_back(
        DescribeContext("cy101", file.filename().string(), context, rows, objects));
    ++report.num_contexts;
  }

  auto costs = ReadCosts(src / "action_costs.txt", ' ', std::begin(kCy101Behaviors),
                         std::end(kCy101Behaviors), &report);
  std::vector<std::string> filled;
  for (const auto& [behavior, cost] : kCy101DesignCosts) {
    if (!costs.count(behavior)) {
      costs[behavior] = cost;
      filled.push_back(behavior + " " + FormatDouble(cost));
    }
  }
  if (!filled.empty()) {
    report.summary.push_back("cy101: action_costs.txt lacks " + Join(filled, 10) +
                             " s: taken from docs/design.md");
  }
  WriteCosts(options.out_dir / "costs.csv", costs);
  WriteLabelTable(options.out_dir / "labels.csv", labels);
  report.num_objects = static_cast<int>(objects.size());
  return report;
}

ImportReport ImportIspy32(const ImportOptions& options) {
  ImportReport report;
  const fs::path& src = options.source_dir;
  std::map<long, std::string> name_of;
  std::vector<std::string> objects;
  {
    auto reader = CsvReader::FromFile(src / "object_list.csv");
    while (reader.Next()) {
      if (reader.size() != 2)
        reader.Fail("expected 'name,id', got " + std::to_string(reader.size()) + " fields");
      std::string name(Trim(reader.field(0)));
      long id = reader.Integer(1, "id");
      if (!name_of.emplace(id, name).second)
        reader.Fail("duplicate object id " + std::to_string(id));
      objects.push_back(name);
    }
    if (objects.empty())
      throw InputError((src / "object_list.csv").string() + ": empty file (expected name,id rows)");
  }
  std::sort(objects.begin(), objects.end());

  LabelTable labels;
  {
    auto reader = CsvReader::FromFile(src / "labels.csv");
    if (!reader.Next() || Trim(reader.field(0)) != "predicate")
      throw InputError((src / "labels.csv").string() + ":1: expected header 'predicate,1,2,...'");
    std::vector<long> ids;
    for (std::size_t j = 1; j < reader.size(); ++j) {
      long id = reader.Integer(j, "object id");
      if (!name_of.count(id))
        reader.Fail("unknown object id " + std::to_string(id) + " (column " +
                    std::to_string(j + 1) + ")");
      ids.push_back(id);
    }
    const std::size_t columns = reader.size();
    int attributes = 0, known_values = 0, unknown_values = 0;
    while (reader.Next()) {
      if (reader.size() != columns)
        reader.Fail("expected " + std::to_string(columns) + " columns, got " +
                    std::to_string(reader.size()));
      std::string attribute(Trim(reader.field(0)));
      ++attributes;
      for (std::size_t j = 1; j < columns; ++j) {
        double v = reader.Number(j, "object " + std::to_string(ids[j - 1]));
        if (v == 1.0) {
          labels.Set(name_of[ids[j - 1]], attribute, true);
          ++known_values;
        } else if (v == -1.0) {
          labels.Set(name_of[ids[j - 1]], attribute, false);
          ++known_values;
        } else if (v == 0.0) {
          ++unknown_values;
        } else {
          reader.Fail("field object " + std::to_string(ids[j - 1]) + ": expected 1, -1 or 0, got " +
                      std::string(reader.field(j)));
        }
      }
    }
    report.num_attributes = attributes;
    report.summary.push_back("ispy32: labels.csv: " + std::to_string(attributes) + " attributes, " +
                             std::to_string(known_values) + " labeled values, " +
                             std::to_string(unknown_values) +
                             " unknown (0.0) values left out (neither true nor false)");
  }

  const fs::path dir = src / "sensorimotor_features";
  for (const auto& file : FeatureFiles(dir)) {
    const std::string stem = file.stem().string();
    if (stem == "look_vgg_ids") continue;
    std::string behavior, modality;
    if (!SplitContext(stem, std::begin(kIspy32Behaviors), std::end(kIspy32Behaviors), &behavior,
                      &modality)) {
      report.summary.push_back("ispy32: " + file.filename().string() +
                               ": not a <behavior>_<modality> file, skipped");
      continue;
    }
    if (modality == "position") {
      fs::path effort = dir / (stem.substr(0, stem.size() - 8) + "effort.txt");
      if (fs::exists(effort) && ReadFile(effort) == ReadFile(file)) {
        report.summary.push_back("ispy32: " + file.filename().string() + " is byte-identical to " +
                                 effort.filename().string() + ": loaded once (as " + behavior +
                                 "_haptics), not counted twice");
        continue;
      }
    }
    if (modality == "effort") modality = "haptics";
    const std::size_t columns = ModalColumnCount(file);
    auto reader = CsvReader::FromFile(file);
    ContextRows rows;
    std::set<std::pair<std::string, int>> seen;
    std::vector<double> values;
    // look_vgg rows start with an image path; their (object, trial) come from look_vgg_ids.txt.
    const bool vgg = stem == "look_vgg";
    std::vector<std::pair<long, long>> vgg_ids;
    if (vgg) {
      auto ids = CsvReader::FromFile(dir / "look_vgg_ids.txt");
      while (ids.Next()) vgg_ids.emplace_back(ids.Integer(0, "object_id"), ids.Integer(1, "trial"));
    }
    while (reader.Next()) {
      long id = 0, trial = 0;
      if (vgg) {
        if (static_cast<std::size_t>(rows.rows_read) >= vgg_ids.size())
          reader.Fail("more rows than look_vgg_ids.txt has ids (" + std::to_string(vgg_ids.size()) +
                      ")");
        std::tie(id, trial) = vgg_ids[rows.rows_read];
        ++rows.rows_read;
        if (!ReadValues(reader, 1, columns, &rows, &values)) continue;
      } else {
        ++rows.rows_read;
        id = reader.Integer(0, "object_id");
        trial = reader.Integer(1, "trial");
        if (!ReadValues(reader, 2, columns, &rows, &values)) continue;
      }
      auto it = name_of.find(id);
      if (it == name_of.end()) {
        rows.unknown_keys.push_back("object id " + std::to_string(id) + " (line " +
                                    std::to_string(reader.line()) + ")");
        continue;
      }
      AddChecked(&rows, reader, it->second, static_cast<int>(trial), values, &seen);
    }
    if (rows.rows_read == 0)
      throw InputError(file.string() + ": empty file (expected feature rows)");
    if (vgg && static_cast<std::size_t>(rows.rows_read) != vgg_ids.size()) {
      report.summary.push_back("ispy32: look_vgg.txt has " + std::to_string(rows.rows_read) +
                               " rows but look_vgg_ids.txt " + std::to_string(vgg_ids.size()) +
                               " ids");
    }
    const std::string context = behavior + "_" + modality;
    WriteFeatureTable(options.out_dir / "features" / (context + ".csv"), Sorted(rows.table));
    report.summary.push_back(
        DescribeContext("ispy32", file.filename().string(), context, rows, objects));
    ++report.num_contexts;
  }

  auto costs = ReadCosts(src / "action_costs.txt", ',', std::begin(kIspy32Behaviors),
                         std::end(kIspy32Behaviors), &report);
  report.summary.push_back("ispy32: costs from the second column of action_costs.txt");
  WriteCosts(options.out_dir / "costs.csv", costs);
  WriteLabelTable(options.out_dir / "labels.csv", labels);
  report.num_objects = static_cast<int>(objects.size());
  return report;
}

}  // namespace

PublishedDataset PublishedDatasetFromString(const std::string& name) {
  if (name == "cy101") return PublishedDataset::kCy101;
  if (name == "ispy32") return PublishedDataset::kIspy32;
  throw std::invalid_argument("unknown dataset '" + name + "' (expected cy101 or ispy32)");
}

std::string ToString(PublishedDataset dataset) {
  return dataset == PublishedDataset::kCy101 ? "cy101" : "ispy32";
}

bool ParseCy101Key(const std::string& key, std::string* object, int* trial, bool* was_alias) {
  auto digits = [](std::string_view s) {
    return !s.empty() && s.size() < 6 &&
           std::all_of(s.begin(), s.end(), [](char c) { return c >= '0' && c <= '9'; });
  };
  const std::size_t at = key.rfind("_t");
  if (at == std::string::npos || at == 0) return false;
  std::string_view rest = std::string_view(key).substr(at + 2);
  if (digits(rest)) {
    *object = key.substr(0, at);
    *trial = std::stoi(std::string(rest));
    *was_alias = false;
    return *trial > 0;
  }
  // "<family>_t1_<k>": object <family>_1, trial k.
  if (rest.size() > 2 && rest.substr(0, 2) == "1_" && digits(rest.substr(2))) {
    *object = key.substr(0, at) + "_1";
    *trial = std::stoi(std::string(rest.substr(2)));
    *was_alias = true;
    return *trial > 0;
  }
  return false;
}

ImportReport ImportDataset(const ImportOptions& options) {
  return options.dataset == PublishedDataset::kCy101 ? ImportCy101(options) : ImportIspy32(options);
}

}  // namespace onral::extract
