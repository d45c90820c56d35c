// Malformed learn inputs and outputs (model, scale, fusion files, feature folders, an unfinished
// run's folder) give one-line errors naming the file and line, never a crash or a silent drop.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "common/atomic_file.h"
#include "common/csv.h"
#include "learn/artefacts.h"
#include "learn/dataset.h"
#include "learn/models.h"
#include "learn/observation_model.h"
#include "learn/svm_classifier.h"
#include "test_data.h"

namespace onral::learn {
namespace {

namespace fs = std::filesystem;

void Write(const fs::path& path, const std::string& text) { WriteFileAtomically(path, text); }

// A binary linear C-SVC over 2 features with 4 support vectors, as svm_save_model writes it.
const char kHeader[] =
    "svm_type c_svc\n"
    "kernel_type linear\n"
    "nr_class 2\n"
    "total_sv 4\n"
    "rho 0.5\n"
    "label 1 0\n"
    "nr_sv 2 2\n"
    "SV\n";
const char kVectors[] =
    "0.25 1:1 2:0.5 \n"
    "0.25 1:0.75 2:-0.5 \n"
    "-0.25 1:-1 2:0.5 \n"
    "-0.25 1:-0.875 2:0.25 \n";
const char kScale[] = "# feature standardisation\n0 1\n0 1\n";

std::string Replace(std::string text, const std::string& from, const std::string& to) {
  const auto at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

// The error of loading `model` (with `scale` beside it), or "loaded".
std::string LoadError(const std::string& name, const std::string& model,
                      const std::string& scale = kScale) {
  const auto path = testing::Scratch("learn_inputs_" + name) / "look_color.svm";
  Write(path, model);
  Write(path.string() + ".scale", scale);
  try {
    SvmClassifier::Load(path);
  } catch (const InputError& error) {
    return Replace(error.what(), path.string(), "M");
  }
  return "loaded";
}

TEST(SvmModelFileTest, AWellFormedModelLoadsAndPredicts) {
  const auto path = testing::Scratch("learn_inputs_valid") / "look_color.svm";
  Write(path, std::string(kHeader) + kVectors);
  Write(path.string() + ".scale", kScale);
  const auto classifier = SvmClassifier::Load(path);
  EXPECT_EQ(classifier.num_features(), 2u);
  // 0.25 * (x.(1,.5) + x.(.75,-.5)) - 0.25 * (x.(-1,.5) + x.(-.875,.25)) - 0.5 at x = (1, 0).
  EXPECT_NEAR(classifier.Decision(std::vector<double>{1.0, 0.0}),
              0.25 * (1 + 0.75 + 1 + 0.875) - 0.5, 1e-12);
  // CRLF line ends read the same.
  std::string crlf;
  for (char c : std::string(kHeader) + kVectors)
    crlf += c == '\n' ? std::string("\r\n") : std::string(1, c);
  EXPECT_EQ(LoadError("crlf", crlf), "loaded");
}

TEST(SvmModelFileTest, TotalSvIsCheckedAgainstTheVectorsPresent) {
  const std::string vectors = kVectors;
  EXPECT_EQ(LoadError("huge", Replace(Replace(kHeader, "total_sv 4", "total_sv 2000000000"),
                                      "nr_sv 2 2", "nr_sv 1000000000 1000000000") +
                                  vectors),
            "M:4: total_sv is 2000000000 but the file holds 4 support-vector lines (after line 8)");
  EXPECT_EQ(LoadError("five", Replace(Replace(kHeader, "total_sv 4", "total_sv 5"), "nr_sv 2 2",
                                      "nr_sv 3 2") +
                                  vectors),
            "M:4: total_sv is 5 but the file holds 4 support-vector lines (after line 8)");
  EXPECT_EQ(LoadError("many", Replace(Replace(kHeader, "total_sv 4", "total_sv 100000"),
                                      "nr_sv 2 2", "nr_sv 50000 50000") +
                                  vectors),
            "M:4: total_sv is 100000 but the file holds 4 support-vector lines (after line 8)");
  EXPECT_EQ(LoadError("three", Replace(Replace(kHeader, "total_sv 4", "total_sv 3"), "nr_sv 2 2",
                                       "nr_sv 2 1") +
                                   vectors),
            "M:4: total_sv is 3 but the file holds 4 support-vector lines (after line 8)");
  EXPECT_EQ(LoadError("sum", Replace(kHeader, "total_sv 4", "total_sv 5") + vectors),
            "M:7: nr_sv sums to 4, total_sv (line 4) is 5");
  EXPECT_EQ(LoadError("overflow", Replace(kHeader, "total_sv 4", "total_sv 99999999999") + vectors),
            "M:4: total_sv: expected a count 0..2147483647, got '99999999999'");
  EXPECT_EQ(LoadError("negative", Replace(kHeader, "total_sv 4", "total_sv -4") + vectors),
            "M:4: total_sv: expected a count 0..2147483647, got '-4'");
  // A blank line among the vectors would be read by libsvm as one more (empty) vector.
  EXPECT_EQ(LoadError("blank", std::string(kHeader) +
                                   "0.25 1:1 2:0.5\n\n0.25 1:0.75\n-0.25 1:-1\n-0.25 1:-0.875\n"),
            "M:4: total_sv is 4 but the file holds 5 support-vector lines (after line 8)");
  EXPECT_EQ(LoadError("trailing_blank", std::string(kHeader) + kVectors + "\n\n"), "loaded");
}

TEST(SvmModelFileTest, HeaderKeysAndPerClassCounts) {
  const std::string vectors = kVectors;
  EXPECT_EQ(LoadError("rho", Replace(kHeader, "rho 0.5", "rho 0.5 0.25") + vectors),
            "M:5: 'rho' expects 1 value (nr_class 2), got 2");
  EXPECT_EQ(LoadError("label", Replace(kHeader, "label 1 0", "label 1") + vectors),
            "M:6: 'label' expects 2 values (nr_class 2), got 1");
  EXPECT_EQ(LoadError("no_label", Replace(kHeader, "label 1 0\n", "") + vectors),
            "M:7: header has no 'label' line");
  EXPECT_EQ(LoadError("no_rho", Replace(kHeader, "rho 0.5\n", "") + vectors),
            "M:7: header has no 'rho' line");
  EXPECT_EQ(LoadError("nr_class", Replace(kHeader, "nr_class 2", "nr_class 3") + vectors),
            "M:3: nr_class: expected 1 or 2 (a binary classifier), got '3'");
  EXPECT_EQ(LoadError("same_labels", Replace(kHeader, "label 1 0", "label 1 1") + vectors),
            "M:6: the two labels are equal");
  EXPECT_EQ(LoadError("repeated", Replace(kHeader, "rho 0.5\n", "rho 0.5\nrho 0.5\n") + vectors),
            "M:6: 'rho' repeated (first at line 5)");
  EXPECT_EQ(LoadError("unknown", Replace(kHeader, "rho 0.5\n", "rho 0.5\ncolour blue\n") + vectors),
            "M:6: unexpected header key 'colour' (expected a binary C-SVC model)");
  EXPECT_EQ(LoadError("rho_nan", Replace(kHeader, "rho 0.5", "rho nan") + vectors),
            "M:5: rho value 1: expected a finite number, got 'nan'");
  EXPECT_EQ(LoadError("type", Replace(kHeader, "c_svc", "nu_svc") + vectors),
            "M:1: svm_type 'nu_svc', expected c_svc");
  EXPECT_EQ(LoadError("truncated", "svm_type c_svc\nkernel_type linear\nnr_cl"),
            "M:3: unexpected header key 'nr_cl' (expected a binary C-SVC model)");
  EXPECT_EQ(LoadError("no_sv", "svm_type c_svc\nkernel_type linear\nnr_class 2\n"),
            "M:3: no 'SV' line (truncated or not a libsvm model)");
  EXPECT_EQ(LoadError("empty", ""), "M:1: no 'SV' line (truncated or not a libsvm model)");
  EXPECT_EQ(LoadError("bom", "\xEF\xBB\xBF" + std::string(kHeader) + vectors),
            "M:1: starts with a byte-order mark (expected plain ASCII)");
  EXPECT_EQ(LoadError("rbf", Replace(kHeader, "linear", "rbf") + vectors),
            "M:2: an rbf kernel needs a gamma line");
}

// What svm_train keeps when training saw one class: no support vectors, its label predicted.
TEST(SvmModelFileTest, OneClassModelsHoldNoSupportVectors) {
  const std::string one_class =
      "svm_type c_svc\nkernel_type linear\nnr_class 1\ntotal_sv 0\nrho\nlabel 1\nnr_sv 0\nSV\n";
  EXPECT_EQ(LoadError("one_class", one_class), "loaded");
  const auto path = testing::Scratch("learn_inputs_one_class") / "look_color.svm";
  Write(path, one_class);
  Write(path.string() + ".scale", kScale);
  EXPECT_TRUE(SvmClassifier::Load(path).Predict(std::vector<double>{-5.0, 5.0}));
  EXPECT_EQ(LoadError("one_class_vectors", Replace(Replace(one_class, "total_sv 0", "total_sv 2"),
                                                   "nr_sv 0", "nr_sv 2") +
                                               "1:0.5\n2:0.25\n"),
            "M:4: total_sv is 2 with nr_class 1 (a one-class model has no support vectors)");
}

TEST(SvmModelFileTest, SupportVectorLines) {
  const std::string header = kHeader;
  const std::string rest = "0.25 1:0.75 2:-0.5\n-0.25 1:-1 2:0.5\n-0.25 1:-0.875 2:0.25\n";
  EXPECT_EQ(LoadError("token", header + "0.25 1:1 2=0.5\n" + rest),
            "M:9: expected index:value with a finite value, got '2=0.5'");
  EXPECT_EQ(LoadError("value_nan", header + "0.25 1:1 2:nan\n" + rest),
            "M:9: expected index:value with a finite value, got '2:nan'");
  EXPECT_EQ(LoadError("value_inf", header + "0.25 1:inf\n" + rest),
            "M:9: expected index:value with a finite value, got '1:inf'");
  EXPECT_EQ(LoadError("coefficient", header + "x 1:1\n" + rest),
            "M:9: coefficient: expected a finite number, got 'x'");
  EXPECT_EQ(LoadError("decreasing", header + "0.25 2:1 1:0.5\n" + rest),
            "M:9: index 1 after 2: indices must increase");
  EXPECT_EQ(LoadError("repeated", header + "0.25 1:1 1:0.5\n" + rest),
            "M:9: index 1 after 1: indices must increase");
  EXPECT_EQ(LoadError("zero", header + "0.25 0:1\n" + rest),
            "M:9: index 0 outside 1..2 (the features of the .scale file)");
  EXPECT_EQ(LoadError("wide", header + "0.25 3:1\n" + rest),
            "M:9: index 3 outside 1..2 (the features of the .scale file)");
  EXPECT_EQ(LoadError("huge_index", header + "0.25 99999999999999999999:1\n" + rest),
            "M:9: expected index:value with a finite value, got '99999999999999999999:1'");
}

TEST(SvmModelFileTest, ScaleFileValuesAndWidth) {
  const std::string model = std::string(kHeader) + kVectors;
  auto scale_error = [&](const std::string& name, const std::string& scale) {
    return Replace(LoadError("scale_" + name, model, scale), ".scale", "");
  };
  EXPECT_EQ(scale_error("nan", "0 1\nnan 1\n"), "M:2: mean: expected a finite number, got 'nan'");
  EXPECT_EQ(scale_error("inf", "0 inf\n0 1\n"),
            "M:1: std: expected a finite number > 0, got 'inf'");
  EXPECT_EQ(scale_error("zero", "0 1\n0 0\n"), "M:2: std: expected a finite number > 0, got '0'");
  EXPECT_EQ(scale_error("tiny", "0 1\n0 1e-320\n"),
            "M:2: std: expected a finite number > 0, got '1e-320'");
  EXPECT_EQ(scale_error("fields", "0 1 2\n0 1\n"), "M:1: expected 'mean std', got 3 fields");
  EXPECT_EQ(scale_error("empty", ""), "M: empty file (expected one 'mean std' per feature)");
  // One feature fewer than the model's indices.
  EXPECT_EQ(LoadError("scale_narrow", model, "0 1\n"),
            "M:9: index 2 outside 1..1 (the features of the .scale file)");
  const auto dir = testing::Scratch("learn_inputs_scale_dir");
  Write(dir / "look_color.svm", model);
  fs::create_directories(dir / "look_color.svm.scale");
  try {
    SvmClassifier::Load(dir / "look_color.svm");
    FAIL();
  } catch (const InputError& error) {
    EXPECT_EQ(std::string(error.what()),
              (dir / "look_color.svm.scale").string() + ": is a directory, expected a file");
  }
}

// A models/ folder with one attribute "red" and the model above for look_color.
fs::path MakeModels(const std::string& name) {
  const auto dir = testing::Scratch("learn_inputs_models_" + name) / "models";
  Write(dir / "red" / "look_color.svm", std::string(kHeader) + kVectors);
  Write(dir / "red" / "look_color.svm.scale", kScale);
  Write(dir / "red" / "fusion.csv", "behavior,modality,weight,majority\nlook,color,0.5,1\n");
  return dir;
}

std::string LoadModelsError(const fs::path& dir) {
  try {
    LoadModels(dir);
  } catch (const InputError& error) {
    return Replace(error.what(), dir.string(), "D");
  }
  return "loaded";
}

TEST(FusionFileTest, EveryAttributeFolderNeedsAWellFormedFusionCsv) {
  const auto dir = MakeModels("valid");
  EXPECT_EQ(LoadModelsError(dir), "loaded");
  Write(dir / "blue" / "fusion.csv", "");
  EXPECT_EQ(LoadModelsError(dir),
            "D/blue/fusion.csv: empty file (expected header 'behavior,modality,weight,majority')");
  Write(dir / "blue" / "fusion.csv", "behavior,modality,weight,majority\n");
  EXPECT_EQ(LoadModelsError(dir),
            "D/blue/fusion.csv:1: a header and no rows (expected one row per trained context)");
  fs::remove(dir / "blue" / "fusion.csv");
  EXPECT_EQ(LoadModelsError(dir),
            "D/blue/fusion.csv: missing (every models/<attribute>/ folder has one; rerun "
            "onral-learn run)");
  fs::remove_all(dir / "blue");
  auto fusion_error = [&](const std::string& rows) {
    Write(dir / "red" / "fusion.csv", "behavior,modality,weight,majority\n" + rows);
    return LoadModelsError(dir);
  };
  EXPECT_EQ(fusion_error("look,color,0.5,1\nlook,color,0.5,1\n"),
            "D/red/fusion.csv:3: context look_color repeated (first at line 2)");
  EXPECT_EQ(fusion_error("look,color,nan,1\n"),
            "D/red/fusion.csv:2: field weight (column 3): expected a finite number >= 0");
  EXPECT_EQ(fusion_error("look,color,0.5,2\n"),
            "D/red/fusion.csv:2: field majority (column 4): expected 0 or 1");
  EXPECT_EQ(fusion_error("../x,color,0.5,1\n"),
            "D/red/fusion.csv:2: field behavior: '../x' is not a behavior name");
  EXPECT_EQ(fusion_error("look,grey,0.5,1\n"),
            "D/red/look_grey.svm.scale: cannot open for reading");
}

TEST(FusionFileTest, AnAttributeWithoutABehaviorHasNoClassifierThere) {
  // "blue" has no look models: its slot for look is sized but empty (not out of bounds).
  const auto dir = MakeModels("partial");
  Write(dir / "blue" / "push_audio.svm", std::string(kHeader) + kVectors);
  Write(dir / "blue" / "push_audio.svm.scale", kScale);
  Write(dir / "blue" / "fusion.csv", "behavior,modality,weight,majority\npush,audio,0.5,0\n");
  Write(dir / "red" / "push_audio.svm", std::string(kHeader) + kVectors);
  Write(dir / "red" / "push_audio.svm.scale", kScale);
  Write(dir / "red" / "fusion.csv",
        "behavior,modality,weight,majority\nlook,color,0.5,1\npush,audio,0.5,1\n");
  const ModelSet models = LoadModels(dir);
  ASSERT_EQ(models.attributes, (std::vector<std::string>{"blue", "red"}));
  const int look = models.BehaviorIndex("look");
  ASSERT_GE(look, 0);
  ASSERT_EQ(models.fused[look][0].contexts.size(), 1u);
  EXPECT_FALSE(models.fused[look][0].contexts[0].has_value());
  EXPECT_TRUE(models.fused[look][1].contexts[0].has_value());
}

TEST(LoadDatasetTest, AFolderInPlaceOfAFeatureFileIsAnError) {
  const auto dir = testing::Scratch("learn_inputs_dataset_dir");
  Write(dir / "labels.csv", "object,attribute,value\na,red,1\nb,red,0\n");
  Write(dir / "features" / "look_color.csv", "object,trial,f0\na,1,0.5\nb,1,0.25\n");
  fs::create_directories(dir / "features" / "push_audio.csv");
  try {
    LoadDataset(dir / "features", dir / "labels.csv");
    FAIL() << "the push behavior was dropped silently";
  } catch (const InputError& error) {
    EXPECT_EQ(std::string(error.what()), (dir / "features" / "push_audio.csv").string() +
                                             ": is a directory, expected a feature table");
  }
  fs::remove_all(dir / "features" / "push_audio.csv");
  Write(dir / "features" / "push_audio.csv", "object,trial,f0\n");
  try {
    LoadDataset(dir / "features", dir / "labels.csv");
    FAIL() << "a header-only table gives a behavior without trials (Theta 1,1,1,1)";
  } catch (const InputError& error) {
    EXPECT_EQ(std::string(error.what()),
              (dir / "features" / "push_audio.csv").string() +
                  ":1: a header and no rows (expected one row per trial)");
  }
}

TEST(AttributesFileTest, ByteOrderMarkAndFolders) {
  const auto dir = testing::Scratch("learn_inputs_attributes");
  Write(dir / "attributes.txt", "\xEF\xBB\xBFred\r\nblue\r\n");
  EXPECT_EQ(ReadAttributes(dir / "attributes.txt"), (std::vector<std::string>{"red", "blue"}));
  fs::create_directories(dir / "folder.txt");
  try {
    ReadAttributes(dir / "folder.txt");
    FAIL();
  } catch (const InputError& error) {
    EXPECT_EQ(std::string(error.what()),
              (dir / "folder.txt").string() + ": is a directory, expected a file");
  }
}

// --- the onral-learn binary: a small real dataset, real libsvm ---------------------------------

const fs::path kLearn = fs::path(ONRAL_BINARY_DIR) / "bin" / "onral-learn";

struct Result {
  int status = -1;
  std::string out, err;
};

Result RunLearn(const std::string& args, const fs::path& scratch) {
  const auto out = scratch / "stdout.txt", err = scratch / "stderr.txt";
  const std::string command =
      kLearn.string() + " " + args + " > " + out.string() + " 2> " + err.string();
  const int raw = std::system(command.c_str());
  Result result;
  result.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : 128 + WTERMSIG(raw);
  result.out = ReadFile(out);
  result.err = ReadFile(err);
  return result;
}

// 8 objects x 3 trials, look_color (2 features) and push_audio (1 feature): "red" follows f0.
fs::path MakeDataset(const std::string& name) {
  const auto dir = testing::Scratch("learn_inputs_run_" + name) / "data";
  std::ostringstream labels, look, push;
  labels << "object,attribute,value\n";
  look << "object,trial,f0,f1\n";
  push << "object,trial,f0\n";
  for (int o = 0; o < 8; ++o) {
    const bool red = o % 2 == 0;
    labels << "o" << o << ",red," << (red ? 1 : 0) << "\n";
    for (int t = 1; t <= 3; ++t) {
      look << "o" << o << "," << t << "," << (red ? 1.0 : -1.0) + 0.125 * t << "," << 0.25 * o
           << "\n";
      push << "o" << o << "," << t << "," << 0.5 * t + (red ? 0.25 : 0.0) << "\n";
    }
  }
  Write(dir / "labels.csv", labels.str());
  Write(dir / "features" / "look_color.csv", look.str());
  Write(dir / "features" / "push_audio.csv", push.str());
  Write(dir / "attributes.in", "red\n");
  return dir;
}

std::string RunArgs(const fs::path& dir) {
  return "run --dataset-dir " + dir.string() + " --attributes " + (dir / "attributes.in").string() +
         " --folds 2 --threads 1";
}

TEST(LearnCompleteTest, ReadersRefuseAFolderWhoseRunDidNotFinish) {
  const auto dir = MakeDataset("marker");
  const auto run = RunLearn(RunArgs(dir), dir.parent_path());
  ASSERT_EQ(run.status, 0) << run.err;
  ASSERT_TRUE(fs::exists(dir / kLearnCompleteFile));
  EXPECT_EQ(ReadObservationModel(dir / "observation_model.csv").entries.size(), 2u);
  EXPECT_EQ(LoadModels(dir / "models").attributes, (std::vector<std::string>{"red"}));
  EXPECT_EQ(LoadModels((dir / "models").string() + "/").attributes.size(), 1u);

  // Killed between Theta and models/: every file is there but the marker.
  fs::remove(dir / kLearnCompleteFile);
  const std::string unfinished =
      (dir / kLearnCompleteFile).string() +
      ": missing: the last onral-learn run in this folder did not finish (rerun it)";
  try {
    ReadObservationModel(dir / "observation_model.csv");
    FAIL();
  } catch (const InputError& error) {
    EXPECT_EQ(std::string(error.what()), unfinished);
  }
  try {
    LoadModels(dir / "models");
    FAIL();
  } catch (const InputError& error) {
    EXPECT_EQ(std::string(error.what()), unfinished);
  }
  const auto predict = RunLearn("predict --models " + (dir / "models").string() + " --features " +
                                    (dir / "features" / "look_color.csv").string(),
                                dir.parent_path());
  EXPECT_EQ(predict.status, 1);
  EXPECT_EQ(predict.out, "");
  EXPECT_EQ(predict.err, "onral-learn: error: " + unfinished + "\n");

  // A run without models: Theta is complete, the old models/ are not this run's.
  const auto no_models = RunLearn(RunArgs(dir) + " --no-models", dir.parent_path());
  ASSERT_EQ(no_models.status, 0) << no_models.err;
  EXPECT_EQ(ReadObservationModel(dir / "observation_model.csv").entries.size(), 2u);
  try {
    LoadModels(dir / "models");
    FAIL();
  } catch (const InputError& error) {
    EXPECT_EQ(std::string(error.what()),
              (dir / kLearnCompleteFile).string() +
                  ": the last onral-learn run did not write models/ (run without --no-models)");
  }

  // A run that fails on its input before writing leaves the previous outputs as they were.
  Write(dir / "labels.csv", "object,attribute,value\no0,red,1\no0,red,0\n");
  EXPECT_EQ(RunLearn(RunArgs(dir), dir.parent_path()).status, 1);
  EXPECT_TRUE(fs::exists(dir / kLearnCompleteFile));

  // A hand-written Theta in a folder learn never ran in needs no marker.
  const auto plain = testing::Scratch("learn_inputs_plain_theta");
  Write(plain / "observation_model.csv",
        "attribute,behavior,tp,fp,fn,tn,kappa,n_labeled\nred,look,8,2,2,8,0.6,20\n");
  EXPECT_EQ(ReadObservationModel(plain / "observation_model.csv").entries.size(), 1u);
}

TEST(LearnCompleteTest, ANewRunRemovesTheMarkerBeforeWriting) {
  const auto dir = MakeDataset("rerun");
  ASSERT_EQ(RunLearn(RunArgs(dir), dir.parent_path()).status, 0);
  const std::string theta = ReadFile(dir / "observation_model.csv");
  // The rerun is killed at once by a read-only folder for its new outputs: it cannot
  // write cv/ (its first output), so nothing it leaves may look finished.
  fs::remove_all(dir / "cv");
  Write(dir / "cv", "not a folder\n");
  const auto rerun = RunLearn(RunArgs(dir), dir.parent_path());
  EXPECT_EQ(rerun.status, 1);
  EXPECT_FALSE(fs::exists(dir / kLearnCompleteFile));
  EXPECT_FALSE(fs::exists(dir / "observation_model.csv"));
  fs::remove(dir / "cv");
  ASSERT_EQ(RunLearn(RunArgs(dir), dir.parent_path()).status, 0);
  EXPECT_EQ(ReadFile(dir / "observation_model.csv"), theta);
  EXPECT_TRUE(fs::exists(dir / kLearnCompleteFile));
}

TEST(LearnCliTest, PredictWritesNothingOnAnError) {
  const auto dir = MakeDataset("predict");
  ASSERT_EQ(RunLearn(RunArgs(dir), dir.parent_path()).status, 0);
  const std::string predict = "predict --models " + (dir / "models").string() + " --features ";
  const auto good =
      RunLearn(predict + (dir / "features" / "look_color.csv").string(), dir.parent_path());
  ASSERT_EQ(good.status, 0) << good.err;
  EXPECT_EQ(good.out.substr(0, good.out.find('\n')), "object,trial,red");
  // One column more than the model: the header must not be on stdout already.
  const auto wide = dir.parent_path() / "wide" / "look_color.csv";
  Write(wide, "object,trial,f0,f1,f2\no0,1,1,0,0\n");
  const auto mismatch = RunLearn(predict + wide.string(), dir.parent_path());
  EXPECT_EQ(mismatch.status, 1);
  EXPECT_EQ(mismatch.out, "");
  EXPECT_EQ(mismatch.err,
            "onral-learn: error: " + wide.string() + ": 3 features, the model of red expects 2\n");
  // An empty fusion.csv: an error, not an empty field.
  Write(dir / "models" / "red" / "fusion.csv", "");
  const auto empty =
      RunLearn(predict + (dir / "features" / "look_color.csv").string(), dir.parent_path());
  EXPECT_EQ(empty.status, 1);
  EXPECT_EQ(empty.out, "");
  EXPECT_EQ(empty.err, "onral-learn: error: " + (dir / "models" / "red" / "fusion.csv").string() +
                           ": empty file (expected header 'behavior,modality,weight,majority')\n");
  // No fusion.csv: an error, not a dropped column.
  fs::remove(dir / "models" / "red" / "fusion.csv");
  const auto missing =
      RunLearn(predict + (dir / "features" / "look_color.csv").string(), dir.parent_path());
  EXPECT_EQ(missing.status, 1);
  EXPECT_EQ(missing.out, "");
}

// Model files that libsvm's own reader would complain about on stderr ("unknown svm type.",
// "ERROR: fscanf failed to read model", ...): predict prints our one line naming the file.
TEST(LearnCliTest, BrokenModelFilesAreOneLineOfOurs) {
  const auto dir = MakeDataset("broken_model");
  ASSERT_EQ(RunLearn(RunArgs(dir), dir.parent_path()).status, 0);
  const auto model = dir / "models" / "red" / "look_color.svm";
  const std::string saved = ReadFile(model);
  const std::string header = saved.substr(0, saved.find("SV\n") + 3);
  const std::string vectors = saved.substr(header.size());
  const struct {
    std::string text, where_and_what;
  } cases[] = {
      {"svm_type c_svc\nkernel_type linear\nnr_class", ":3: 'nr_class' expects 1 value, got 0"},
      {header.substr(0, header.find("rho")), ":4: no 'SV' line (truncated or not a libsvm model)"},
      {Replace(header, "c_svc", "nu_svc") + vectors, ":1: svm_type 'nu_svc', expected c_svc"},
      {Replace(header, "linear", "polynomial") + vectors,
       ":2: kernel_type 'polynomial', expected linear or rbf"},
      {Replace(header, "nr_class 2\n", "nr_class 2\ndegree 3\n") + vectors,
       ":4: unexpected header key 'degree' (expected a binary C-SVC model)"},
      {"", ":1: no 'SV' line (truncated or not a libsvm model)"},
      // A damaged token's control bytes are shown escaped, never written to the terminal.
      {Replace(header, "c_svc", "c\x0c\x1b[2Jsvc") + vectors,
       ":1: svm_type 'c\\x0c\\x1b[2Jsvc', expected c_svc"},
  };
  for (const auto& c : cases) {
    Write(model, c.text);
    const auto predict = RunLearn("predict --models " + (dir / "models").string() + " --features " +
                                      (dir / "features" / "look_color.csv").string(),
                                  dir.parent_path());
    EXPECT_EQ(predict.status, 1) << c.where_and_what;
    EXPECT_EQ(predict.out, "");
    EXPECT_EQ(predict.err, "onral-learn: error: " + model.string() + c.where_and_what + "\n");
  }
  Write(model, saved);
  EXPECT_EQ(RunLearn("predict --models " + (dir / "models").string() + " --features " +
                         (dir / "features" / "look_color.csv").string(),
                     dir.parent_path())
                .err,
            "");
}

// A small set under the default thresholds: the error names the flags, the counts found and
// values that work; those values then do.
TEST(LearnCliTest, SmallSetErrorNamesTheCountsAndTheFlags) {
  const auto dir = MakeDataset("small");
  const std::string run = "run --dataset-dir " + dir.string() + " --folds 2 --threads 1";
  const auto refused = RunLearn(run, dir.parent_path());
  EXPECT_EQ(refused.status, 1);
  EXPECT_EQ(refused.err.substr(refused.err.find("onral-learn: error:")),
            "onral-learn: error: no attribute has >= 5 positive and >= 5 negative objects "
            "(--min-positive, "
            "--min-negative) among 8 objects; closest: red 4 positive/4 negative; --min-positive 4 "
            "--min-negative 4 "
            "keeps at least one\n");
  EXPECT_FALSE(fs::exists(dir / "cv"));
  const auto accepted = RunLearn(run + " --min-positive 4 --min-negative 4", dir.parent_path());
  EXPECT_EQ(accepted.status, 0) << accepted.err;
  EXPECT_EQ(ReadAttributes(dir / "attributes.txt"), std::vector<std::string>{"red"});
}

TEST(LearnCliTest, BadFlagValuesAreUsageErrorsNamingTheFlag) {
  const auto dir = MakeDataset("usage");
  const std::string run =
      "run --dataset-dir " + dir.string() + " --attributes " + (dir / "attributes.in").string();
  const struct {
    std::string args, message;
  } cases[] = {
      {run + " --c -1", "--c -1: expected a finite number > 0"},
      {run + " --c inf", "--c inf: expected a finite number > 0"},
      {run + " --gamma nan", "--gamma nan: expected a finite number >= 0 (0: 1 / num_features)"},
      {run + " --folds 1", "--folds 1: expected >= 2"},
      {run + " --threads -1", "--threads -1: expected >= 0 (0: all cores)"},
      {run + " --num-attributes 0", "--num-attributes 0: expected >= 1"},
      {run + " --min-positive -3", "--min-positive -3: expected >= 1"},
      {run + " --min-negative 0", "--min-negative 0: expected >= 1"},
  };
  for (const auto& c : cases) {
    const auto result = RunLearn(c.args, dir.parent_path());
    EXPECT_EQ(result.status, 2) << c.args;
    EXPECT_EQ(result.err, "onral-learn: usage error: " + c.message + " (see --help)\n") << c.args;
  }
  // CLI11's own errors (conversion 104, validation 105, required 106) also exit 2.
  for (const std::string& args :
       {run + " --c abc", run + " --seed -1", run + " --folds 99999999999", std::string("run"),
        run + " --kernel poly", std::string("predict --models x")}) {
    const auto result = RunLearn(args, dir.parent_path());
    EXPECT_EQ(result.status, 2) << args;
    EXPECT_NE(result.err.find("--"), std::string::npos) << args << ": " << result.err;
  }
  EXPECT_FALSE(fs::exists(dir / "cv"));  // no usage error started a run
}

}  // namespace
}  // namespace onral::learn
