#include "learn/svm_classifier.h"

#include <gtest/gtest.h>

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
