// session_bench: onral-session's reply times, in process: `observed` to the next reply on a
// synthetic robot's trial with video (extract, classify, belief update, next action), `query`
// with a cached policy, and the retraining after 40 labeled queries on a CY101-sized dataset
// (WriteGeneration, as a session retrains).
// Usage: session_bench [CY101_DATASET_DIR] (default $OUT_DIR/cy101, written by onral-import
// and onral-learn; that part is skipped without it).
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "common/atomic_file.h"
#include "data/synth/recording_generator.h"
#include "extract/recordings.h"
#include "learn/artefacts.h"
#include "learn/cross_validation.h"
#include "learn/dataset.h"
#include "learn/models.h"
#include "plan/onral_model.h"
#include "session/retraining.h"
#include "session/session.h"

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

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
  extract.modalities = {Modality::kSurf, Modality::kFlow, Modality::kAudio, Modality::kVibro,
                        Modality::kHaptics};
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
  WriteObservationModel(work / "ds" / "observation_model.csv",
                        BuildObservationModel(dataset, cv, attributes));
  std::string costs = "behavior,cost\n";
  for (const auto& [role, cost] : onral::plan::Cy101Costs())
    costs += role + "," + std::to_string(cost) + "\n";
  onral::WriteFileAtomically(work / "ds" / "costs.csv", costs);
  onral::WriteFileAtomically(work / "ds" / kLearnCompleteFile,
                             "attributes.txt\nmodels/\nobservation_model.csv\n");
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
        nlohmann::json{{"cmd", "query"}, {"object", object}, {"attributes", {attributes[q % 3]}}}
            .dump();
    auto start = Clock::now();
    nlohmann::json reply = nlohmann::json::parse(session->Handle(request));
    if (q >= 3) query.push_back(Seconds(start));  // the first of each attribute solves its policy
    for (int step = 0; reply.contains("action"); ++step) {
      const fs::path trial = synth::GenerateTrial(
          robot, object, synth::BehaviorFromString(reply["action"]), 1000 + 60 * q + step);
      start = Clock::now();
      reply = nlohmann::json::parse(session->Handle(
          nlohmann::json{{"cmd", "observed"}, {"trial_dir", trial.string()}}.dump()));
      observed.push_back(Seconds(start));
    }
    session->Handle(R"({"cmd":"cancel"})");
  }
  std::printf(
      "session_bench: observed -> next reply (synthetic trial with video: extract, classify, "
      "belief, next "
      "action): median %.1f ms of %zu (target <= 200 ms)\n",
      1e3 * Median(observed), observed.size());
  std::printf("session_bench: query with a cached policy: median %.2f ms of %zu (target < 50 ms)\n",
              1e3 * Median(query), query.size());
}

// Copies instance i of `from` to `to` with `labels` (the rows are copied first: AddInstance
// may grow the storage a span of the same dataset points into).
void CopyInstance(const onral::learn::BehaviorData& from, std::size_t i,
                  onral::learn::BehaviorData* to, int trial,
                  const std::vector<std::int8_t>& labels) {
  std::vector<std::vector<double>> copies(from.modalities.size());
  std::vector<std::span<const double>> rows(from.modalities.size());
  for (std::size_t m = 0; m < from.modalities.size(); ++m) {
    if (!from.present[m][i]) continue;
    const auto row = from.row(m, i);
    copies[m].assign(row.begin(), row.end());
    rows[m] = copies[m];
  }
  onral::learn::AddInstance(to, from.object[i], trial, rows, labels);
}

// The behaviors' structure of `dataset` without instances.
onral::learn::Dataset EmptyLike(const onral::learn::Dataset& dataset) {
  onral::learn::Dataset empty;
  empty.attributes = dataset.attributes;
  for (const auto& data : dataset.behaviors) {
    onral::learn::BehaviorData b;
    b.behavior = data.behavior;
    b.modalities = data.modalities;
    b.widths = data.widths;
    b.values.resize(data.modalities.size());
    b.present.resize(data.modalities.size());
    b.labels.resize(dataset.attributes.size());
    empty.behaviors.push_back(std::move(b));
  }
  return empty;
}

// The session's retraining (WriteGeneration, as Session retrains) after 40 labeled N = 1
// queries that each performed three behaviors on a training object, labeled for the queried
// attribute. `robot`: the data before them; `queried`: the attributes the queries draw from.
void TimeRetrain(const std::string& what, const onral::learn::Dataset& robot,
                 const onral::learn::Dataset& recorded,
                 const std::vector<std::string>& training_objects,
                 const std::vector<std::string>& attributes, const std::vector<int>& indices,
                 const std::vector<int>& queried, const fs::path& work) {
  using namespace onral::learn;
  LearnOptions options;
  options.num_threads = 2;
  const fs::path gen_a = work / (what + "_a"), gen_b = work / (what + "_b");
  std::set<int> all;
  for (int s = 0; s < static_cast<int>(attributes.size()); ++s) all.insert(s);
  auto start = Clock::now();
  onral::session::WriteGeneration(robot, attributes, indices, all, options, {}, gen_a);
  const double first = Seconds(start);
  Dataset grown = robot;
  std::mt19937_64 rng(7);
  std::set<int> changed;
  int added = 0;
  for (int q = 0; q < 40; ++q) {
    const std::string& object = training_objects[rng() % training_objects.size()];
    const int slot = queried[rng() % queried.size()];
    for (int k = 0; k < 3; ++k) {
      const std::size_t b = rng() % recorded.behaviors.size();
      const auto& data = recorded.behaviors[b];
      std::vector<std::size_t> of_object;
      for (std::size_t i = 0; i < data.num_instances(); ++i) {
        if (data.object[i] == object) of_object.push_back(i);
      }
      if (of_object.empty()) continue;
      std::vector<std::int8_t> labels(recorded.attributes.size(), -1);
      const std::size_t i = of_object[rng() % of_object.size()];
      labels[indices[slot]] = data.labels[indices[slot]][i];
      if (labels[indices[slot]] < 0) continue;
      CopyInstance(data, i, &grown.behaviors[b], 5000 + 3 * q + k, labels);
      changed.insert(slot);
      ++added;
    }
  }
  start = Clock::now();
  const auto update =
      onral::session::WriteGeneration(grown, attributes, indices, changed, options, gen_a, gen_b);
  const double seconds = Seconds(start);
  std::size_t before = 0;
  for (const auto& data : robot.behaviors) before += data.num_instances();
  std::printf(
      "session_bench: retrain after 40 queries (%d new instances) on %s (%zu instances, %zu "
      "attributes, %zu "
      "behaviors): %.2f s, %zu attributes retrained (target <= 2 s; generation 0: %.2f s)\n",
      added, what.c_str(), before, attributes.size(), robot.behaviors.size(), seconds,
      update.retrained.size(), first);
}

// Retraining on a CY101-sized dataset: the robot's data as the loop's pretraining leaves it
// (each behavior once on each object of a seeded third), with queries on all attributes and
// on one; then the whole dataset folder as the robot's data.
void BenchRetrain(const fs::path& dir, const fs::path& work) {
  using namespace onral::learn;
  const Dataset dataset = LoadDataset(dir / "features", dir / "labels.csv");
  const std::vector<std::string> attributes = ReadAttributes(dir / "attributes.txt");
  std::vector<int> indices;
  for (const auto& name : attributes) indices.push_back(dataset.AttributeIndex(name));
  std::set<std::string> names;
  for (const auto& data : dataset.behaviors) names.insert(data.object.begin(), data.object.end());
  std::vector<std::string> objects(names.begin(), names.end());
  std::mt19937_64 rng(1);
  std::shuffle(objects.begin(), objects.end(), rng);
  const std::size_t third = objects.size() / 3;
  const std::set<std::string> pretraining(objects.begin(), objects.begin() + third);
  const std::vector<std::string> training(objects.begin() + third, objects.begin() + 2 * third);
  Dataset robot = EmptyLike(dataset);
  for (std::size_t b = 0; b < dataset.behaviors.size(); ++b) {
    std::set<std::string> done;
    const auto& data = dataset.behaviors[b];
    for (std::size_t i = 0; i < data.num_instances(); ++i) {
      if (!pretraining.count(data.object[i]) || !done.insert(data.object[i]).second) continue;
      std::vector<std::int8_t> labels;
      for (std::size_t a = 0; a < dataset.attributes.size(); ++a)
        labels.push_back(data.labels[a][i]);
      CopyInstance(data, i, &robot.behaviors[b], data.trial[i], labels);
    }
  }
  std::vector<int> every(attributes.size());
  for (std::size_t s = 0; s < every.size(); ++s) every[s] = static_cast<int>(s);
  const std::string name = dir.filename().string();
  TimeRetrain(name + " pretraining, all attributes queried", robot, dataset, training, attributes,
              indices, every, work);
  TimeRetrain(name + " pretraining, one attribute queried", robot, dataset, training, attributes,
              indices, {0}, work);
  TimeRetrain(name + " whole dataset, all attributes queried", dataset, dataset, training,
              attributes, indices, every, work);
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
    std::printf(
        "session_bench: retrain skipped: %s has no features/ and attributes.txt (run make "
        "experiments first)\n",
        dir.string().c_str());
  }
  fs::remove_all(work);
  return 0;
}
