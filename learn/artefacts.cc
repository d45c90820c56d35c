#include "learn/artefacts.h"

#include <algorithm>
#include <map>
#include <sstream>

#include "common/atomic_file.h"
#include "common/csv.h"
#include "common/format.h"

namespace onral::learn {

ObservationModel BuildObservationModel(const Dataset& dataset, const CrossValidationResult& cv,
                                       const std::vector<std::string>& attributes,
                                       const ObservationModelOptions& options) {
  ObservationModel model;
  for (const auto& attribute : attributes) {
    const int a = dataset.AttributeIndex(attribute);
    for (const auto& score : cv.behaviors) {
      if (score.attribute != attribute) continue;
      ObservationModelEntry entry;
      entry.attribute = attribute;
      entry.behavior = score.behavior;
      Confusion counts = score.confusion;
      const double n = counts.Total();
      if (options.chance_floor && score.kappa <= 0 && n > 0) {
        const double positives = counts.tp + counts.fn, predicted = counts.tp + counts.fp;
        counts = {positives * predicted / n, (n - positives) * predicted / n,
                  positives * (n - predicted) / n, (n - positives) * (n - predicted) / n};
      }
      const Confusion smoothed = counts.Smoothed();
      entry.tp = smoothed.tp, entry.fp = smoothed.fp, entry.fn = smoothed.fn,
      entry.tn = smoothed.tn;
      entry.kappa = score.kappa;
      entry.n_labeled = a < 0 ? 0 : dataset.NumLabeled(dataset.BehaviorIndex(score.behavior), a);
      model.entries.push_back(entry);
    }
  }
  return model;
}

namespace {
void WriteCounts(std::ostream& out, const Score& s) {
  out << FormatDouble(s.confusion.tp) << ',' << FormatDouble(s.confusion.fp) << ','
      << FormatDouble(s.confusion.fn) << ',' << FormatDouble(s.confusion.tn) << ','
      << FormatDouble(s.kappa) << ',' << s.n << '\n';
}
}  // namespace

void WriteCrossValidation(const std::filesystem::path& dir, const CrossValidationResult& cv) {
  std::map<std::string, std::ostringstream> files;
  for (const auto& s : cv.contexts) {
    auto& out = files[s.context];
    if (out.tellp() == 0) out << "attribute,tp,fp,fn,tn,kappa,n\n";
    out << s.attribute << ',';
    WriteCounts(out, s);
  }
  for (auto& [context, out] : files) WriteFileAtomically(dir / (context + ".csv"), out.str());
  std::ostringstream behaviors;
  behaviors << "behavior,attribute,tp,fp,fn,tn,kappa,n\n";
  for (const auto& s : cv.behaviors) {
    behaviors << s.behavior << ',' << s.attribute << ',';
    WriteCounts(behaviors, s);
  }
  WriteFileAtomically(dir / "behaviors.csv", behaviors.str());
}

void WriteAttributes(const std::filesystem::path& path,
                     const std::vector<std::string>& attributes) {
  std::string text;
  for (const auto& attribute : attributes) text += attribute + "\n";
  WriteFileAtomically(path, text);
}

std::vector<std::string> ReadAttributes(const std::filesystem::path& path) {
  std::string text = ReadFile(path);
  if (text.rfind("\xEF\xBB\xBF", 0) == 0) text.erase(0, 3);  // an editor's byte-order mark
  auto reader = CsvReader::FromString(std::move(text), path.string());
  std::vector<std::string> attributes;
  while (reader.Next()) {
    std::string name(Trim(reader.field(0)));
    if (reader.size() != 1 || name.empty()) reader.Fail("expected one attribute name a line");
    attributes.push_back(name);
  }
  if (attributes.empty())
    throw InputError(path.string() + ": empty file (expected attribute names)");
  return attributes;
}

}  // namespace onral::learn
