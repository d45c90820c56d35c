// learn_bench: wall time of the full cross-validation of a dataset (all contexts, the selected
// attributes) and of one retraining of one attribute after 10 new trials.
// Usage: learn_bench [DATASET_DIR] (default $OUT_DIR/cy101, written by onral-import).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>

#include "learn/artefacts.h"
#include "learn/attribute_selection.h"
#include "learn/cross_validation.h"
#include "learn/dataset.h"

int main(int argc, char** argv) {
  namespace fs = std::filesystem;
  using namespace onral::learn;
  using Clock = std::chrono::steady_clock;
  const char* out = std::getenv("OUT_DIR");
  const fs::path dir = argc > 1 ? fs::path(argv[1]) : fs::path(out ? out : "out") / "cy101";
  if (!fs::exists(dir / "features") || !fs::exists(dir / "attributes.txt")) {
    std::printf(
        "learn_bench: skipped: %s has no features/ and attributes.txt (run make experiments "
        "first)\n",
        dir.string().c_str());
    return 0;
  }
  Dataset dataset = LoadDataset(dir / "features", dir / "labels.csv");
  std::vector<int> attributes;
  for (const auto& name : ReadAttributes(dir / "attributes.txt"))
    attributes.push_back(dataset.AttributeIndex(name));
  LearnOptions options;
  std::size_t contexts = 0;
  for (const auto& b : dataset.behaviors) contexts += b.modalities.size();
  auto start = Clock::now();
  CrossValidate(dataset, attributes, options);
  const double full = std::chrono::duration<double>(Clock::now() - start).count();
  std::printf(
      "learn_bench: full CV of %s: %zu contexts x %zu attributes, 5 folds, default options: %.2f s "
      "(target <= 60 s)\n",
      dir.filename().string().c_str(), contexts, attributes.size(), full);
  // Retraining one attribute after 10 new trials: append 10 copies of existing trials to a
  // behavior with new instance ids, then cross-validate that attribute alone.
  auto& behavior = dataset.behaviors[0];
  for (int k = 0; k < 10; ++k) {
    std::vector<std::span<const double>> rows;
    for (std::size_t m = 0; m < behavior.modalities.size(); ++m) rows.push_back(behavior.row(m, k));
    std::vector<std::int8_t> labels;
    for (std::size_t a = 0; a < dataset.attributes.size(); ++a)
      labels.push_back(behavior.labels[a][k]);
    AddInstance(&behavior, behavior.object[k], 100 + k, rows, labels);
  }
  std::vector<double> times;
  for (int repeat = 0; repeat < 3; ++repeat) {
    start = Clock::now();
    CrossValidate(dataset, {attributes[0]}, options);
    times.push_back(std::chrono::duration<double>(Clock::now() - start).count());
  }
  std::sort(times.begin(), times.end());
  std::printf(
      "learn_bench: retrain one attribute (%s, all contexts) after 10 new trials: median %.3f s of "
      "3; ratio to full CV %.3f\n",
      dataset.attributes[attributes[0]].c_str(), times[1], times[1] / full);
  return 0;
}
