// session_bench: onral-session's reply times, in process: `observed` to the next reply on a
// synthetic robot's trial with video (extract, classify, belief update, next action), `query`
// with a cached policy, and the retraining after 40 new trials of a CY101-sized dataset
// through learn's caches (as a session retrains).
// Usage: session_bench [CY101_DATASET_DIR] (default $OUT_DIR/cy101, written by onral-import
// and onral-learn; that part is skipped without it).
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <unistd.h>
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/atomic_file.h"
#include "data/synth/recording_generator.h"
#include "extract/recordings.h"
#include "learn/artefacts.h"
#include "learn/cross_validation.h"
#include "learn/dataset.h"
#include "learn/learn_cache.h"
#include "learn/models.h"
#include "plan/onral_model.h"
#include "session/session.h"

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[v.size() / 2];
}

// A small learned synthetic set (look, lift, shake), as README's "Your own robot" makes one.
void MakeSyntheticDataset(const fs::path& work) {
  namespace synth = onral::synth;
  synth::GeneratorOptions generator;
  generator.out_dir = work / "rec";
  generator.num_objects = 12;
  generator.num_trials = 2;
  generator.seed = 5;
  generator.behaviors = {synth::Behavior::kLook, synth::Behavior::kLift, synth::Behavior::kShake};
  generator.threads = 2;
  synth::GenerateRecordings(generator);
  using onral::extract::Modality;
  onral::extract::ExtractOptions extract;
  extract.recordings_dir = work / "rec";
  extract.out_dir = work / "ds";
  extract.num_threads = 2;
  extract.behaviors = {"look"};
  extract.modalities = {Modality::kColor, Modality::kSurf, Modality::kShape};
  onral::extract::ExtractRecordings(extract);
  extract.behaviors = {"lift", "shake"};
  extract.modalities = {Modality::kSurf, Modality::kFlow, Modality::kAudio, Modality::kVibro, Modality::kHaptics};
  onral::extract::ExtractRecordings(extract);
  using namespace onral::learn;
  const Dataset dataset = LoadDataset(work / "ds" / "features", work / "ds" / "labels.csv");
  const std::vector<std::string> attributes = {"full", "heavy", "red"};
  std::vector<int> indices;
  for (const auto& a : attributes) indices.push_back(dataset.AttributeIndex(a));
  LearnOptions options;
  options.num_threads = 2;
  const CrossValidationResult cv = CrossValidate(dataset, indices, options);
  SaveModels(TrainModels(dataset, indices, cv, options), work / "ds" / "models");
  WriteAttributes(work / "ds" / "attributes.txt", attributes);
  WriteObservationModel(work / "ds" / "observation_model.csv", BuildObservationModel(dataset, cv, attributes));
  std::string costs = "behavior,cost\n";
  for (const auto& [role, cost] : onral::plan::Cy101Costs()) costs += role + "," + std::to_string(cost) + "\n";
  onral::WriteFileAtomically(work / "ds" / "costs.csv", costs);
  onral::WriteFileAtomically(work / "ds" / kLearnCompleteFile, "attributes.txt\nmodels/\nobservation_model.csv\n");
}

void BenchReplies(const fs::path& work) {
  namespace synth = onral::synth;
  MakeSyntheticDataset(work);
  onral::session::SessionOptions options;
  options.state_dir = work / "state";
  options.dataset_dir = work / "ds";
  options.loop.costs = onral::plan::Cy101Costs();
  options.loop.itrs.alpha = 1;
  options.loop.itrs.beta = 40;
  options.loop.auto_delta = true;
  options.batch = 1000;  // no retraining inside the timed replies
  auto session = onral::session::Session::Open(options);
  synth::GeneratorOptions robot;
  robot.out_dir = work / "live";
  robot.num_objects = 40;
  robot.seed = 5;
  std::vector<double> observed, query;
  const std::vector<std::string> attributes = {"full", "heavy", "red"};
  for (int q = 0; q < 30; ++q) {
    const std::string object = "obj_0" + std::to_string(13 + q % 20);
    const std::string request =
        nlohmann::json{{"cmd", "query"}, {"object", object}, {"attributes", {attributes[q % 3]}}}.dump();
    auto start = Clock::now();
    nlohmann::json reply = nlohmann::json::parse(session->Handle(request));
    if (q >= 3) query.push_back(Seconds(start));  // the first of each attribute solves its policy
    for (int step = 0; reply.contains("action"); ++step) {
      const fs::path trial = synth::GenerateTrial(robot, object, synth::BehaviorFromString(reply["action"]),
                                                  1000 + 60 * q + step);
      start = Clock::now();
      reply = nlohmann::json::parse(session->Handle(nlohmann::json{{"cmd", "observed"}, {"trial_dir", trial.string()}}.dump()));
      observed.push_back(Seconds(start));
    }
    session->Handle(R"({"cmd":"cancel"})");
  }
  std::printf("session_bench: observed -> next reply (synthetic trial with video: extract, classify, belief, next "
              "action): median %.1f ms of %zu (target <= 200 ms)\n",
              1e3 * Median(observed), observed.size());
  std::printf("session_bench: query with a cached policy: median %.2f ms of %zu (target < 50 ms)\n", 1e3 * Median(query),
              query.size());
}

// The session's retraining (Session's Retrain: cached CV, cached models, Theta) after 40 new
// trials spread over the behaviors, as 40 queries of look plus one other behavior add them.
void BenchRetrain(const fs::path& dir, const fs::path& work) {
  using namespace onral::learn;
  Dataset dataset = LoadDataset(dir / "features", dir / "labels.csv");
  std::vector<int> indices;
  std::vector<std::string> attributes = ReadAttributes(dir / "attributes.txt");
  for (const auto& name : attributes) indices.push_back(dataset.AttributeIndex(name));
  LearnOptions options;
  options.num_threads = 2;
  const fs::path cache = work / "learn_cache", models_a = work / "gen_a", models_b = work / "gen_b";
  auto start = Clock::now();
  CachedCrossValidation cached = CrossValidateCached(dataset, indices, options, cache);
  ModelSet models = TrainModelsCached(dataset, indices, cached, options, models_a / "models", models_a);
  SaveModels(models, models_a / "models");
  RecordModels(models, cached.keys, models_a);
  const double cold = Seconds(start);
  for (const int spread : {1, 0}) {
    Dataset grown = dataset;
    // 40 new trials: copies of existing instances under new trial numbers, labeled as their object.
    for (int k = 0; k < 40; ++k) {
      auto& behavior = grown.behaviors[spread ? (k % 2 == 0 ? 0 : 1 + (k / 2) % (grown.behaviors.size() - 1)) : 0];
      const std::size_t i = (7 * k) % behavior.num_instances();
      std::vector<std::span<const double>> rows;
      for (std::size_t m = 0; m < behavior.modalities.size(); ++m) {
        rows.push_back(behavior.present[m][i] ? behavior.row(m, i) : std::span<const double>{});
      }
      std::vector<std::int8_t> labels;
      for (std::size_t a = 0; a < grown.attributes.size(); ++a) labels.push_back(behavior.labels[a][i]);
      // Copy the rows first: AddInstance may move the storage they point into.
      std::vector<std::vector<double>> copies;
      for (auto row : rows) copies.emplace_back(row.begin(), row.end());
      for (std::size_t m = 0; m < rows.size(); ++m) rows[m] = rows[m].empty() ? rows[m] : std::span<const double>(copies[m]);
      AddInstance(&behavior, behavior.object[i], 5000 + k, rows, labels);
    }
    fs::remove_all(models_b);
    start = Clock::now();
    CachedCrossValidation again = CrossValidateCached(grown, indices, options, cache);
    ModelSet retrained = TrainModelsCached(grown, indices, again, options, models_a / "models", models_a);
    SaveModels(retrained, models_b / "models");
    RecordModels(retrained, again.keys, models_b);
    WriteObservationModel(models_b / "observation_model.csv", BuildObservationModel(grown, again.cv, attributes));
    const double seconds = Seconds(start);
    int recomputed = 0;
    for (const auto& change : again.changes) recomputed += change.recomputed;
    std::printf("session_bench: retrain after 40 new trials (%s) of %s, %zu attributes: %.2f s, %d of %zu behaviors "
                "recomputed (target <= 2 s; first, cold: %.2f s)\n",
                spread ? "look and the others" : "one behavior", dir.filename().string().c_str(), attributes.size(),
                seconds, recomputed, grown.behaviors.size(), cold);
  }
}

}  // namespace

int main(int argc, char** argv) {
  const fs::path work = fs::temp_directory_path() / ("session_bench." + std::to_string(::getpid()));
  fs::remove_all(work);
  BenchReplies(work / "replies");
  const char* out = std::getenv("OUT_DIR");
  const fs::path dir = argc > 1 ? fs::path(argv[1]) : fs::path(out ? out : "out") / "cy101";
  if (fs::exists(dir / "features") && fs::exists(dir / "attributes.txt")) {
    BenchRetrain(dir, work / "retrain");
  } else {
    std::printf("session_bench: retrain skipped: %s has no features/ and attributes.txt (run make experiments first)\n",
                dir.string().c_str());
  }
  fs::remove_all(work);
  return 0;
}
