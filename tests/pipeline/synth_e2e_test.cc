// End to end on generated recordings, with the real binaries of the build:
// onral-synth -> onral-extract -> onral-learn -> onral-experiment. The generator documents
// which behavior carries which property (data/synth/README.md); the learned classifiers must
// find exactly that, and ITRS on the learned dataset must improve over its training.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "tests/testing/scratch.h"

namespace {

namespace fs = std::filesystem;

const fs::path kBin = fs::path(ONRAL_BINARY_DIR) / "bin";
const fs::path kSource = ONRAL_SOURCE_DIR;

fs::path Scratch(const std::string& name) { return onral::testing::ScratchRoot() / name; }

// Runs a command line; its output goes to `log`. Returns the exit status.
int RunCommand(const std::string& command, const fs::path& log) {
  const int status = std::system((command + " > " + log.string() + " 2>&1").c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::string ReadText(const fs::path& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

std::vector<std::vector<std::string>> ReadCsv(const fs::path& path) {
  std::vector<std::vector<std::string>> rows;
  std::ifstream in(path);
  for (std::string line; std::getline(in, line);) {
    std::vector<std::string> fields;
    std::stringstream stream(line);
    for (std::string field; std::getline(stream, field, ',');) fields.push_back(field);
    rows.push_back(fields);
  }
  return rows;
}

// cv/<context>.csv: attribute -> kappa.
std::map<std::string, double> ContextKappas(const fs::path& file) {
  std::map<std::string, double> kappa;
  const auto rows = ReadCsv(file);
  if (rows.empty()) return kappa;
  EXPECT_EQ(rows[0], (std::vector<std::string>{"attribute", "tp", "fp", "fn", "tn", "kappa", "n"}))
      << file;
  for (std::size_t r = 1; r < rows.size(); ++r) kappa[rows[r].at(0)] = std::stod(rows[r].at(5));
  return kappa;
}

// Generated, extracted and learned once for the suite: the chain is the expensive part.
class SynthEndToEnd : public ::testing::Test {
 protected:
  // Exceptions become a failing status: an exception escaping SetUpTestSuite() would make
  // GoogleTest mark the tests skipped, which ctest would report as a skip, not a failure.
  static void SetUpTestSuite() {
    try {
      RunChain();
    } catch (const std::exception& error) {
      status_ = -1;
      error_ = error.what();
    }
  }

  static void RunChain() {
    // ctest runs each test of the suite in its own process, possibly side by side (-j2):
    // one folder per process.
    root_ = Scratch("synth_e2e_" + std::to_string(::getpid()));
    fs::remove_all(root_);
    fs::create_directories(root_ / "dataset");
    const std::string behaviors = "look,grasp,lift,shake,push,tap,poke,press";
    // 30 objects: about 6 red, 10 heavy, 5 full (data/synth/README.md), enough positives for
    // a 5-fold kappa; 3 trials each.
    status_ = RunCommand(
        (kBin / "onral-synth").string() + " --out " + (root_ / "recordings").string() +
            " --objects 30 --trials 3 --seed 1 --threads 2 --quiet --behaviors " + behaviors,
        root_ / "synth.log");
    if (status_ != 0) return;
    // As in CY101, color only for look (the monochrome workspace camera of the other
    // behaviors has no color to histogram, docs/synth.md); of the rest the modalities the
    // checks need (surf, flow, vibro and shape cost most and are not checked).
    status_ =
        RunCommand((kBin / "onral-extract").string() + " --recordings " +
                       (root_ / "recordings").string() + " --out " + (root_ / "look").string() +
                       " --behaviors look --modalities color --threads 2",
                   root_ / "extract_look.log");
    if (status_ != 0) return;
    status_ =
        RunCommand((kBin / "onral-extract").string() + " --recordings " +
                       (root_ / "recordings").string() + " --out " + (root_ / "dataset").string() +
                       " --behaviors grasp,lift,shake,push,tap,poke,press --modalities "
                       "audio,haptics,fingers --threads 2",
                   root_ / "extract.log");
    if (status_ != 0) return;
    fs::copy_file(root_ / "look" / "features" / "look_color.csv",
                  root_ / "dataset" / "features" / "look_color.csv");
    std::ofstream(root_ / "attributes.txt") << "red\nheavy\nfull\n";
    status_ = RunCommand((kBin / "onral-learn").string() + " run --dataset-dir " +
                             (root_ / "dataset").string() + " --attributes " +
                             (root_ / "attributes.txt").string() + " --threads 2",
                         root_ / "learn.log");
  }

  static void TearDownTestSuite() {
    // Keep the folder (and its logs) only when something failed.
    const auto* suite = ::testing::UnitTest::GetInstance()->current_test_suite();
    if (status_ == 0 && suite != nullptr && suite->Passed()) fs::remove_all(root_);
  }

  void SetUp() override {
    ASSERT_EQ(status_, 0) << "the chain failed (" << error_ << "); logs in " << root_ << ":\n"
                          << ReadText(root_ / "synth.log") << ReadText(root_ / "extract_look.log")
                          << ReadText(root_ / "extract.log") << ReadText(root_ / "learn.log");
  }

  static double Kappa(const std::string& context, const std::string& attribute) {
    const auto kappas = ContextKappas(root_ / "dataset" / "cv" / (context + ".csv"));
    const auto it = kappas.find(attribute);
    EXPECT_NE(it, kappas.end()) << context << " has no score for " << attribute;
    return it == kappas.end() ? 0.0 : it->second;
  }

  static std::vector<std::string> Contexts() {
    std::vector<std::string> contexts;
    for (const auto& entry : fs::directory_iterator(root_ / "dataset" / "cv")) {
      const std::string stem = entry.path().stem().string();
      if (stem != "behaviors") contexts.push_back(stem);
    }
    std::sort(contexts.begin(), contexts.end());
    return contexts;
  }

  static inline fs::path root_;
  static inline int status_ = -1;
  static inline std::string error_;
};

TEST_F(SynthEndToEnd, PropertyCarryingContextsClassifyTheirAttribute) {
  EXPECT_GE(Kappa("look_color", "red"), 0.8);
  EXPECT_GE(Kappa("lift_haptics", "heavy"), 0.7);
  EXPECT_GE(Kappa("shake_audio", "full"), 0.7);
}

TEST_F(SynthEndToEnd, PropertyFreeContextsStayNearChance) {
  const std::set<std::string> weight_and_contents_free = {"look", "grasp", "push",
                                                          "tap",  "poke",  "press"};
  int checked = 0;
  for (const std::string& context : Contexts()) {
    const std::string behavior = context.substr(0, context.find('_'));
    if (behavior != "look") {
      EXPECT_LT(Kappa(context, "red"), 0.3) << context << " sees color";
      ++checked;
    }
    if (weight_and_contents_free.count(behavior)) {
      EXPECT_LT(Kappa(context, "heavy"), 0.3) << context << " senses weight";
      EXPECT_LT(Kappa(context, "full"), 0.3) << context << " senses contents";
      ++checked;
    }
  }
  // Every non-look behavior has audio and haptics contexts (grasp also fingers); look color.
  EXPECT_EQ(checked, (7 * 2 + 1) + (1 + 3 + 4 * 2));
}

TEST_F(SynthEndToEnd, ItrsImprovesTestAccuracyOverTraining) {
  const fs::path dataset = root_ / "dataset";
  fs::copy_file(kSource / "pipelines" / "synth_costs.csv", dataset / "costs.csv",
                fs::copy_options::overwrite_existing);
  const fs::path out = root_ / "itrs";
  ASSERT_EQ(
      RunCommand((kBin / "onral-experiment").string() + " --config " +
                     (kSource / "pipelines" / "configs" / "synth_n1.json").string() +
                     " --dataset-dir " + dataset.string() +
                     " --set strategy=itrs --seed 1 --threads 2 --set num_batches=4 --set "
                     "trials_per_batch=40" +
                     " --set learn.num_folds=5 --set num_test_trials=300 --out " + out.string(),
                 root_ / "experiment.log"),
      0)
      << ReadText(root_ / "experiment.log");
  std::vector<double> accuracy;
  for (const auto& row : ReadCsv(out / "curve.csv")) {
    if (row.size() == 4 && row[0] != "batch" && row[0].find('#') == std::string::npos)
      accuracy.push_back(std::stod(row[2]));
  }
  ASSERT_EQ(accuracy.size(), 5u) << ReadText(out / "curve.csv");
  EXPECT_GT(accuracy.back(), accuracy.front()) << ReadText(out / "curve.csv");
}

}  // namespace
