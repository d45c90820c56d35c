// onral-learn: per-context SVMs with object-grouped cross-validation, the behavior-level
// observation model (Theta), attribute selection, final models and prediction.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <mutex>
#include <sstream>

#include "common/atomic_file.h"
#include "common/csv.h"
#include "common/progress.h"
#include "common/tool.h"
#include "extract/feature_table.h"
#include "learn/artefacts.h"
#include "learn/attribute_selection.h"
#include "learn/cross_validation.h"
#include "learn/learn_cache.h"
#include "learn/models.h"

namespace {

struct RunOptions {
  std::string dataset_dir;
  std::string attributes_file;  // given: skip selection
  std::string kernel = "linear";
  onral::learn::LearnOptions learn;
  onral::learn::SelectionOptions selection;
  bool write_models = true;
  bool use_cache = true;  // learn_cache/: reuse the results of behaviors whose inputs are unchanged
};

// Flag values the library would reject, named by the flag the user typed (usage errors).
void ValidateRunOptions(const RunOptions& options) {
  auto fail = [](const std::string& flag, double value, const char* constraint) {
    std::ostringstream message;
    message << flag << " " << value << ": expected " << constraint;
    throw onral::UsageError(message.str());
  };
  const auto& learn = options.learn;
  if (!(std::isfinite(learn.svm.c) && learn.svm.c > 0))
    fail("--c", learn.svm.c, "a finite number > 0");
  if (!(std::isfinite(learn.svm.gamma) && learn.svm.gamma >= 0))
    fail("--gamma", learn.svm.gamma, "a finite number >= 0 (0: 1 / num_features)");
  if (learn.folds.num_folds < 2) fail("--folds", learn.folds.num_folds, ">= 2");
  if (learn.num_threads < 0) fail("--threads", learn.num_threads, ">= 0 (0: all cores)");
  if (options.selection.num_attributes < 1)
    fail("--num-attributes", options.selection.num_attributes, ">= 1");
  if (options.selection.min_positive_objects < 1)
    fail("--min-positive", options.selection.min_positive_objects, ">= 1");
  if (options.selection.min_negative_objects < 1)
    fail("--min-negative", options.selection.min_negative_objects, ">= 1");
}

// The attributes to score: those of --attributes (each must have labels in the dataset), or
// every candidate with enough positive and negative objects.
std::vector<int> AttributesToScore(const onral::learn::Dataset& dataset, const RunOptions& options,
                                   const std::filesystem::path& dir) {
  if (options.attributes_file.empty())
    return onral::learn::CandidateAttributes(dataset, options.selection);
  std::vector<int> attributes;
  for (const auto& name : onral::learn::ReadAttributes(options.attributes_file)) {
    const int a = dataset.AttributeIndex(name);
    if (a < 0)
      throw onral::InputError(options.attributes_file + ": attribute '" + name +
                              "' has no labels in " + (dir / "labels.csv").string());
    attributes.push_back(a);
  }
  return attributes;
}

// Cross-validation of every context, with a progress bar on stderr; through learn_cache/
// (only behaviors whose inputs changed are recomputed) unless `use_cache` is off.
onral::learn::CachedCrossValidation CrossValidateAll(const onral::learn::Dataset& dataset,
                                                     const std::vector<int>& attributes,
                                                     const onral::learn::LearnOptions& learn,
                                                     bool use_cache,
                                                     const std::filesystem::path& cache_dir) {
  using namespace onral::learn;
  std::unique_ptr<onral::Progress> progress;
  std::mutex mutex;
  const ProgressCallback advance = [&](std::size_t, std::size_t total) {
    std::lock_guard<std::mutex> lock(mutex);
    if (!progress)
      progress =
          std::make_unique<onral::Progress>("onral-learn: cross-validation", total,
                                            onral::StderrIsTerminal(), 10, "context-fold jobs");
    progress->Advance();
  };
  if (use_cache) return CrossValidateCached(dataset, attributes, learn, cache_dir, advance);
  CachedCrossValidation cached;
  cached.cv = CrossValidate(dataset, attributes, learn, advance);
  cached.folds = FoldsComparison::kNotCompared;
  for (const auto& b : dataset.behaviors)
    cached.changes.push_back({b.behavior, true, {}, {}, false});
  return cached;
}

// Trains the final models of the selected attributes (reusing unchanged behaviors' models
// from the last run with the cache) and replaces models/ with them. Says what was reused.
onral::learn::ModelReuse TrainAndSaveModels(const onral::learn::Dataset& dataset,
                                            const std::vector<std::string>& selected,
                                            const onral::learn::CachedCrossValidation& cached,
                                            const onral::learn::LearnOptions& learn, bool use_cache,
                                            const std::filesystem::path& dir) {
  namespace fs = std::filesystem;
  using namespace onral::learn;
  const fs::path cache_dir = dir / "learn_cache";
  ModelReuse reuse;
  std::vector<int> selected_indices;
  for (const auto& name : selected) selected_indices.push_back(dataset.AttributeIndex(name));
  ModelSet models = use_cache ? TrainModelsCached(dataset, selected_indices, cached, learn,
                                                  dir / "models", cache_dir, &reuse)
                              : TrainModels(dataset, selected_indices, cached.cv, learn);
  if (!use_cache)
    for (const auto& b : dataset.behaviors) reuse.trained.push_back(b.behavior);
  // A fresh folder renamed into place: no model of an attribute no longer selected stays.
  const fs::path fresh = dir / ".models.new";
  fs::remove_all(fresh);
  fs::create_directories(fresh);
  SaveModels(models, fresh);
  fs::remove_all(dir / "models");
  fs::rename(fresh, dir / "models");
  if (use_cache) RecordModels(models, cached.keys, cache_dir);
  return reuse;
}

// The two summary lines of learn_changes.txt (after its title and folds lines), on stderr.
void PrintChangeSummary(const std::string& changes) {
  std::istringstream lines(changes);
  std::string line;
  std::getline(lines, line);  // title
  std::getline(lines, line);  // folds
  for (int k = 0; k < 2 && std::getline(lines, line); ++k)
    std::fprintf(stderr, "onral-learn: %s\n", line.c_str());
}

// A readable table on stdout: best context and best behavior per selected attribute.
void PrintBestScores(const onral::learn::CrossValidationResult& cv,
                     const std::vector<std::string>& selected) {
  using onral::learn::Score;
  std::printf("attribute,best_context,context_kappa,best_behavior,behavior_kappa\n");
  for (const auto& name : selected) {
    const Score* best_context = nullptr;
    const Score* best_behavior = nullptr;
    for (const auto& s : cv.contexts)
      if (s.attribute == name && (!best_context || s.kappa > best_context->kappa))
        best_context = &s;
    for (const auto& s : cv.behaviors)
      if (s.attribute == name && (!best_behavior || s.kappa > best_behavior->kappa))
        best_behavior = &s;
    std::printf("%s,%s,%.3f,%s,%.3f\n", name.c_str(),
                best_context ? best_context->context.c_str() : "",
                best_context ? best_context->kappa : 0.0,
                best_behavior ? best_behavior->behavior.c_str() : "",
                best_behavior ? best_behavior->kappa : 0.0);
  }
}

int Run(const RunOptions& options) {
  namespace fs = std::filesystem;
  using namespace onral::learn;
  ValidateRunOptions(options);
  const fs::path dir = options.dataset_dir;
  std::error_code error;
  if (fs::is_directory(dir, error))
    onral::CheckWritableFolder(dir, "--dataset-dir");  // outputs go there
  onral::RemoveStaleTemporaryFiles(dir, true);         // left by a learn run that was killed
  LearnOptions learn = options.learn;
  learn.svm.kernel = KernelTypeFromString(options.kernel);
  const auto start = std::chrono::steady_clock::now();
  const Dataset dataset = LoadDataset(dir / "features", dir / "labels.csv");
  const std::vector<int> attributes = AttributesToScore(dataset, options, dir);
  std::size_t contexts = 0;
  for (const auto& b : dataset.behaviors) contexts += b.modalities.size();
  std::fprintf(stderr,
               "onral-learn: %s: %zu behaviors, %zu contexts, %zu of %zu attributes to score\n",
               dir.string().c_str(), dataset.behaviors.size(), contexts, attributes.size(),
               dataset.attributes.size());
  if (attributes.empty()) {
    if (!options.attributes_file.empty())
      throw onral::InputError(options.attributes_file + ": lists no attribute");
    throw std::runtime_error(NoCandidateMessage(dataset, options.selection));
  }
  // From here on the folder's outputs change: readers refuse it until the marker is back.
  const fs::path marker = dir / kLearnCompleteFile;
  fs::remove(marker);
  fs::remove(dir / "observation_model.csv");
  const CachedCrossValidation cached =
      CrossValidateAll(dataset, attributes, learn, options.use_cache, dir / "learn_cache");
  const CrossValidationResult& cv = cached.cv;
  WriteCrossValidation(dir / "cv", cv);
  std::vector<std::string> selected;
  if (!options.attributes_file.empty()) {
    for (int a : attributes) selected.push_back(dataset.attributes[a]);
  } else {
    selected = SelectAttributes(cv, options.selection);
  }
  WriteAttributes(dir / "attributes.txt", selected);
  const ObservationModel theta = BuildObservationModel(dataset, cv, selected);
  ModelReuse reuse;
  if (options.write_models)
    reuse = TrainAndSaveModels(dataset, selected, cached, learn, options.use_cache, dir);
  const std::string changes = FormatLearnChanges(cached, options.write_models ? &reuse : nullptr);
  onral::WriteFileAtomically(dir / "learn_changes.txt", changes);
  // Theta last (the make target of this stage), then the marker readers check.
  WriteObservationModel(dir / "observation_model.csv", theta);
  onral::WriteFileAtomically(marker, std::string("cv/\nattributes.txt\n") +
                                         (options.write_models ? "models/\n" : "") +
                                         "learn_changes.txt\nobservation_model.csv\n");
  PrintChangeSummary(changes);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::fprintf(stderr,
               "onral-learn: selected %zu attributes; wrote cv/, attributes.txt, "
               "observation_model.csv%s in %.1f s\n",
               selected.size(), options.write_models ? ", models/" : "", seconds);
  PrintBestScores(cv, selected);
  return 0;
}

int Predict(const std::string& models_dir, const std::string& features_file) {
  using namespace onral::learn;
  const ModelSet models = LoadModels(models_dir);
  const auto table = onral::extract::ReadFeatureTable(features_file);
  std::string behavior, modality;
  if (!SplitContextName(std::filesystem::path(features_file).stem().string(), &behavior, &modality))
    throw onral::InputError(features_file + ": file name is not <behavior>_<modality>.csv");
  const int b = models.BehaviorIndex(behavior);
  if (b < 0)
    throw onral::InputError(features_file + ": no models for behavior '" + behavior + "' in " +
                            models_dir);
  const auto& modalities = models.modalities[b];
  const auto it = std::find(modalities.begin(), modalities.end(), modality);
  if (it == modalities.end())
    throw onral::InputError(features_file + ": no models for context " + behavior + "_" + modality);
  const std::size_t m = it - modalities.begin();
  for (std::size_t s = 0; s < models.attributes.size(); ++s) {
    const auto& classifier = models.fused[b][s].contexts[m];
    if (classifier && classifier->num_features() != table.num_features) {
      throw onral::InputError(features_file + ": " + std::to_string(table.num_features) +
                              " features, the model of " + models.attributes[s] + " expects " +
                              std::to_string(classifier->num_features()));
    }
  }
  // The whole table before any of it is written: an error leaves stdout empty. An attribute
  // with no model for this context (no labeled trial of it) has an empty field.
  std::string out = "object,trial";
  for (const auto& a : models.attributes) out += "," + a;
  out += "\n";
  for (std::size_t i = 0; i < table.num_rows(); ++i) {
    out += onral::CsvEscape(table.object[i]) + "," + std::to_string(table.trial[i]);
    for (std::size_t s = 0; s < models.attributes.size(); ++s) {
      const auto& classifier = models.fused[b][s].contexts[m];
      out += classifier ? (classifier->Predict(table.row(i)) ? ",1" : ",0") : ",";
    }
    out += "\n";
  }
  std::fwrite(out.data(), 1, out.size(), stdout);
  if (std::fflush(stdout) != 0 || std::ferror(stdout))
    throw std::runtime_error("cannot write the predictions to stdout");
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return onral::RunTool("onral-learn", [&] {
    CLI::App app{"Per-context SVM classifiers, object-grouped cross-validation, observation model"};
    app.require_subcommand(1);
    RunOptions run;
    auto* run_cmd = app.add_subcommand(
        "run", "cross-validate, select attributes, write Theta and final models");
    run_cmd
        ->add_option("--dataset-dir", run.dataset_dir,
                     "folder with features/ and labels.csv; outputs go there")
        ->required();
    run_cmd->add_option("--attributes", run.attributes_file,
                        "file of attributes to use (one a line) instead of selecting");
    run_cmd->add_option("--kernel", run.kernel, "linear or rbf")
        ->capture_default_str()
        ->check(CLI::IsMember({"linear", "rbf"}));
    run_cmd->add_option("--c", run.learn.svm.c, "SVM C")->capture_default_str();
    run_cmd->add_option("--gamma", run.learn.svm.gamma, "RBF gamma (0: 1/num_features)")
        ->capture_default_str();
    run_cmd
        ->add_option("--folds", run.learn.folds.num_folds,
                     "object-grouped folds (>= objects: leave-one-object-out)")
        ->capture_default_str();
    run_cmd->add_option("--seed", run.learn.folds.seed, "seed of the fold assignment")
        ->capture_default_str()
        ->check(CLI::NonNegativeNumber);
    run_cmd->add_option("--threads", run.learn.num_threads, "worker threads (0: all cores)")
        ->capture_default_str();
    run_cmd->add_option("--num-attributes", run.selection.num_attributes, "attributes to select")
        ->capture_default_str();
    run_cmd
        ->add_option("--min-positive", run.selection.min_positive_objects,
                     "positive objects an attribute needs")
        ->capture_default_str();
    run_cmd
        ->add_option("--min-negative", run.selection.min_negative_objects,
                     "negative objects an attribute needs")
        ->capture_default_str();
    bool no_nested = false, no_models = false;
    run_cmd->add_flag("--no-nested-weights", no_nested,
                      "fusion weights from outer-CV kappa (faster, leaks)");
    run_cmd->add_flag("--no-models", no_models, "skip training and writing the final models");
    bool no_cache = false;
    run_cmd->add_flag("--no-cache", no_cache,
                      "recompute every behavior (ignore and keep learn_cache/)");
    std::string models_dir, features_file;
    auto* predict_cmd = app.add_subcommand(
        "predict", "predict every selected attribute for each row of a features file");
    predict_cmd->add_option("--models", models_dir, "models/ folder written by run")->required();
    predict_cmd->add_option("--features", features_file, "<behavior>_<modality>.csv")->required();
    onral::ParseCommandLine(app, argc, argv);
    if (*run_cmd) {
      run.learn.nested_fusion_weights = !no_nested;
      run.write_models = !no_models;
      run.use_cache = !no_cache;
      return Run(run);
    }
    return Predict(models_dir, features_file);
  });
}
