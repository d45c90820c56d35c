#include "learn/svm_classifier.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "common/atomic_file.h"
#include "common/csv.h"
#include "test_data.h"

namespace onral::learn {
namespace {

TEST(SvmClassifierTest, LearnsASeparableProblemAndRoundTripsThroughFiles) {
  // x0 > 0 is the attribute; x1 is noise.
  std::vector<double> rows;
  std::vector<bool> labels;
  std::mt19937_64 rng(3);
  std::normal_distribution<double> noise(0.0, 1.0);
  for (int i = 0; i < 40; ++i) {
    const double x0 = (i % 2 ? 1.0 : -1.0) * (0.5 + std::abs(noise(rng)));
    rows.push_back(x0);
    rows.push_back(noise(rng));
    labels.push_back(x0 > 0);
  }
  for (KernelType kernel : {KernelType::kLinear, KernelType::kRbf}) {
    SvmOptions options;
    options.kernel = kernel;
    options.c = 1.0;
    const auto classifier = SvmClassifier::Train(rows, 2, labels, options);
    EXPECT_TRUE(classifier.Predict(std::vector<double>{2.0, 0.0}));
    EXPECT_FALSE(classifier.Predict(std::vector<double>{-2.0, 0.0}));
    const auto path = testing::Scratch("svm_round_trip_" + ToString(kernel)) / "m.svm";
    classifier.Save(path);
    const auto loaded = SvmClassifier::Load(path);
    for (double x : {-1.5, -0.3, 0.4, 1.2}) {
      std::vector<double> row{x, 0.1};
      EXPECT_EQ(loaded.Predict(row), classifier.Predict(row));
      // libsvm writes support vectors with 8 significant digits.
      EXPECT_NEAR(loaded.Decision(row), classifier.Decision(row), 1e-6);
    }
  }
}

TEST(SvmClassifierTest, DecisionEqualsLibsvmBitForBit) {
  // 37 features (not a multiple of the lanes), a third of the values exactly 0, a constant
  // feature, labels from a noisy linear rule: many support vectors.
  const std::size_t width = 37, n = 90;
  std::mt19937_64 rng(11);
  std::normal_distribution<double> value(0.0, 1.0);
  auto row = [&] {
    std::vector<double> r(width);
    for (std::size_t j = 0; j < width; ++j)
      r[j] = j == 5 ? 2.5 : (rng() % 3 == 0 ? 0.0 : value(rng));
    return r;
  };
  std::vector<double> rows;
  std::vector<bool> labels;
  for (std::size_t i = 0; i < n; ++i) {
    const auto r = row();
    rows.insert(rows.end(), r.begin(), r.end());
    labels.push_back(r[0] + 0.5 * r[1] + value(rng) > 0);
  }
  const auto trained = SvmClassifier::Train(rows, width, labels, {});
  const auto dir = testing::Scratch("svm_bit_for_bit");
  const auto path = dir / "m.svm";
  trained.Save(path);
  const auto loaded = SvmClassifier::Load(path);
  int positive = 0;
  for (int q = 0; q < 200; ++q) {
    const auto r = row();
    EXPECT_EQ(trained.Decision(r), trained.LibsvmDecision(r));
    EXPECT_EQ(loaded.Decision(r), loaded.LibsvmDecision(r));
    positive += trained.Predict(r);
  }
  EXPECT_GT(positive, 20);
  EXPECT_LT(positive, 180);
  // Trained on libsvm's own kernel instead of the precomputed Gram matrix: the same model.
  SvmOptions own_kernel;
  own_kernel.precompute_linear_kernel = false;
  const auto reference = SvmClassifier::Train(rows, width, labels, own_kernel);
  const auto reference_path = dir / "reference.svm";
  reference.Save(reference_path);
  EXPECT_EQ(ReadFile(reference_path.string()), ReadFile(path.string()));
  for (int q = 0; q < 50; ++q) {
    const auto r = row();
    EXPECT_EQ(reference.Decision(r), trained.Decision(r));
  }
  // A non-finite feature takes libsvm's path (NaN compares unequal to itself).
  auto r = row();
  r[3] = std::numeric_limits<double>::infinity();
  EXPECT_EQ(std::isnan(trained.Decision(r)), std::isnan(trained.LibsvmDecision(r)));
}

// Our reader takes every value libsvm wrote: the loaded model saved again is the same file.
TEST(SvmClassifierTest, ALoadedModelSavesTheFileItWasReadFrom) {
  std::vector<double> rows;
  std::vector<bool> labels;
  std::mt19937_64 rng(5);
  std::normal_distribution<double> value(0.0, 1.0);
  for (int i = 0; i < 30; ++i) {
    for (int j = 0; j < 3; ++j) rows.push_back(j == 2 && i % 3 == 0 ? 0.0 : value(rng));
    labels.push_back(rows[rows.size() - 3] + value(rng) > 0);
  }
  for (KernelType kernel : {KernelType::kLinear, KernelType::kRbf}) {
    SvmOptions options;
    options.kernel = kernel;
    const auto dir = testing::Scratch("svm_resave_" + ToString(kernel));
    SvmClassifier::Train(rows, 3, labels, options).Save(dir / "m.svm");
    SvmClassifier::Load(dir / "m.svm").Save(dir / "again.svm");
    EXPECT_EQ(ReadFile((dir / "again.svm").string()), ReadFile((dir / "m.svm").string()));
    const std::string scale = ReadFile((dir / "m.svm.scale").string());
    const std::string again = ReadFile((dir / "again.svm.scale").string());
    EXPECT_EQ(again.substr(again.find('\n')), scale.substr(scale.find('\n')));  // but the name
  }
  // One class in training: no support vectors, and the loaded model still predicts it.
  const auto dir = testing::Scratch("svm_resave_one_class");
  SvmClassifier::Train(rows, 3, std::vector<bool>(30, false), {}).Save(dir / "m.svm");
  const auto loaded = SvmClassifier::Load(dir / "m.svm");
  EXPECT_FALSE(loaded.Predict(std::vector<double>{1.0, 2.0, 3.0}));
  loaded.Save(dir / "again.svm");
  EXPECT_EQ(ReadFile((dir / "again.svm").string()), ReadFile((dir / "m.svm").string()));
}

TEST(SvmClassifierTest, ScalingComesFromTrainingRowsOnly) {
  // Training rows x = 0, 2, 4, 6 -> mean 3, population std sqrt(5).
  std::vector<double> rows{0, 2, 4, 6};
  const auto classifier = SvmClassifier::Train(rows, 1, {false, false, true, true}, {});
  const auto path = testing::Scratch("svm_scaling") / "m.svm";
  classifier.Save(path);
  auto reader = CsvReader::FromFile(path.string() + ".scale", ' ');
  ASSERT_TRUE(reader.Next());  // comment line
  ASSERT_TRUE(reader.Next());
  EXPECT_DOUBLE_EQ(reader.Number(0, "mean"), 3.0);
  EXPECT_DOUBLE_EQ(reader.Number(1, "std"), std::sqrt(5.0));
}

TEST(SvmClassifierTest, OneClassTrainingPredictsThatClass) {
  std::vector<double> rows{1, 2, 3};
  const auto classifier = SvmClassifier::Train(rows, 1, {true, true, true}, {});
  EXPECT_TRUE(classifier.Predict(std::vector<double>{-100.0}));
  const auto negative = SvmClassifier::Train(rows, 1, {false, false, false}, {});
  EXPECT_FALSE(negative.Predict(std::vector<double>{100.0}));
}

TEST(SvmClassifierTest, OptionsNameTheBrokenField) {
  SvmOptions options;
  options.c = -1;
  try {
    options.Validate();
    FAIL();
  } catch (const std::invalid_argument& error) {
    EXPECT_STREQ(error.what(), "SvmOptions::c = -1. Violated constraint: > 0");
  }
}

TEST(SvmClassifierTest, LoadNamesTheMissingFile) {
  try {
    SvmClassifier::Load("/nonexistent/model.svm");
    FAIL();
  } catch (const InputError& error) {
    EXPECT_STREQ(error.what(), "/nonexistent/model.svm.scale: cannot open for reading");
  }
}

}  // namespace
}  // namespace onral::learn

namespace onral::learn {
namespace {

std::vector<double> Rows(std::mt19937_64* rng, int n, std::vector<bool>* labels) {
  std::normal_distribution<double> noise(0.0, 1.0);
  std::vector<double> rows;
  for (int i = 0; i < n; ++i) {
    const bool y = i % 3 == 0;
    rows.push_back((y ? 1.0 : -1.0) + noise(*rng));
    rows.push_back(5.0 + 3.0 * noise(*rng));
    rows.push_back(noise(*rng));
    labels->push_back(y);
  }
  return rows;
}

// The shared-kernel path must give the same decisions as a classifier trained on the same
// rows, for either kernel.
TEST(SharedKernelTest, MatchesSvmClassifierOnTheSameRows) {
  std::mt19937_64 rng(21);
  std::vector<bool> labels;
  const auto rows = Rows(&rng, 30, &labels);
  std::vector<bool> unused;
  const auto queries = Rows(&rng, 10, &unused);
  for (KernelType kernel : {KernelType::kLinear, KernelType::kRbf}) {
    SvmOptions options;
    options.kernel = kernel;
    options.c = 1.0;
    SharedKernel shared(rows, 3, options);
    shared.SetQueries(queries);
    std::vector<std::size_t> all(30);
    for (std::size_t i = 0; i < 30; ++i) all[i] = i;
    const auto decisions = shared.TrainAndDecide(all, labels);
    const auto classifier = SvmClassifier::Train(rows, 3, labels, options);
    for (std::size_t q = 0; q < 10; ++q) {
      const std::span<const double> row(queries.data() + 3 * q, 3);
      EXPECT_NEAR(decisions[q], classifier.Decision(row), 1e-6)
          << ToString(kernel) << " query " << q;
    }
  }
}

// Scaling from the training rows only: a far outlier among the queries (the test fold) must
// not move any other query's decision. With the queries in the statistics it would.
TEST(SharedKernelTest, QueriesNeverEnterTheScaling) {
  std::mt19937_64 rng(4);
  std::vector<bool> labels;
  const auto rows = Rows(&rng, 30, &labels);
  std::vector<double> queries{0.5, 5.0, 0.0, -0.5, 4.0, 1.0};
  SvmOptions options;
  options.kernel = KernelType::kRbf;
  SharedKernel shared(rows, 3, options);
  std::vector<std::size_t> all(30);
  for (std::size_t i = 0; i < 30; ++i) all[i] = i;
  shared.SetQueries(queries);
  const auto alone = shared.TrainAndDecide(all, labels);
  auto with_outlier = queries;
  with_outlier.insert(with_outlier.end(), {1e4, -1e4, 1e4});
  shared.SetQueries(with_outlier);
  const auto together = shared.TrainAndDecide(all, labels);
  ASSERT_EQ(together.size(), 3u);
  EXPECT_DOUBLE_EQ(together[0], alone[0]);
  EXPECT_DOUBLE_EQ(together[1], alone[1]);
}

TEST(SharedKernelTest, OneClassSubsetGivesConstantDecisions) {
  std::mt19937_64 rng(8);
  std::vector<bool> labels;
  const auto rows = Rows(&rng, 12, &labels);
  SharedKernel shared(rows, 3, {});
  shared.SetQueries(std::vector<double>{0, 0, 0, 1, 1, 1});
  const auto decisions = shared.TrainAndDecide({1, 2, 4}, {false, false, false});
  EXPECT_EQ(decisions, (std::vector<double>{-1.0, -1.0}));
}

}  // namespace
}  // namespace onral::learn
