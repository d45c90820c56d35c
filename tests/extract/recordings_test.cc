#include "extract/recordings.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <numbers>
#include <thread>

#include "common/atomic_file.h"
#include "extract/feature_table.h"
#include "extract/signal.h"
#include "test_images.h"
#include "tests/testing/scratch.h"

namespace onral::extract {
namespace {

namespace fs = std::filesystem;

class RecordingsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = onral::testing::ScratchRoot() / "extract_recordings" /
            ::testing::UnitTest::GetInstance()->current_test_info()->name();
    fs::remove_all(root_);
    recordings_ = root_ / "recordings";
    out_ = root_ / "out";
    for (const std::string object : {"red_cup", "blue_box"}) {
      for (int k = 1; k <= 2; ++k) AddTrial(object, k);
    }
    WriteFileAtomically(recordings_ / "labels.csv",
                        "object,attribute,value\nred_cup,red,1\nblue_box,red,0\n");
    options_.recordings_dir = recordings_;
    options_.out_dir = out_;
    options_.modalities = {Modality::kColor, Modality::kSurf, Modality::kAudio, Modality::kHaptics};
    options_.color.bins_per_channel = 4;
  }

  void AddTrial(const std::string& object, int k) {
    const fs::path look = recordings_ / object / "look" / ("trial_" + std::to_string(k));
    fs::create_directories(look / "frames");
    Image frame = testing::Texture(128, 96, 100 + k + object.size());
    WriteImage(look / "frames" / "0001.png", frame);
    const fs::path shake = recordings_ / object / "shake" / ("trial_" + std::to_string(k));
    fs::create_directories(shake);
    std::vector<double> tone(8000);
    const double frequency = object == "red_cup" ? 500 : 3000;
    for (int i = 0; i < 8000; ++i)
      tone[i] = 0.4 * std::sin(2 * std::numbers::pi * frequency * i / 8000);
    WriteWav(shake / "audio.wav", tone, 8000);
    std::string haptics = "t,j1,j2\n";
    for (int i = 0; i < 20; ++i)
      haptics += std::to_string(i * 0.1) + ",1," + std::to_string(k) + "\n";
    WriteFileAtomically(shake / "haptics.csv", haptics);
  }

  static bool Contains(const std::vector<std::string>& lines, const std::string& text) {
    return std::any_of(lines.begin(), lines.end(),
                       [&](const std::string& l) { return l.find(text) != std::string::npos; });
  }

  fs::path root_, recordings_, out_;
  ExtractOptions options_;
};

TEST_F(RecordingsTest, WritesFeatureTablesAndLabels) {
  std::vector<std::pair<int, int>> calls;  // (done, total)
  const ExtractReport report = ExtractRecordings(
      options_, [&](const fs::path&, int done, int total) { calls.emplace_back(done, total); });
  ASSERT_TRUE(report.ok()) << report.errors.front();
  EXPECT_EQ(report.num_trials, 8);
  EXPECT_EQ(report.num_trials_computed, 8);
  EXPECT_EQ(report.num_computed, 16);  // 4 look x (color, surf) + 4 shake x (audio, haptics)
  // Progress counts trials, not results: a start call, then one per finished trial.
  ASSERT_EQ(calls.size(), 9u);
  for (int k = 0; k <= 8; ++k) EXPECT_EQ(calls[k], std::make_pair(k, 8)) << k;
  const FeatureTable color = ReadFeatureTable(out_ / "features" / "look_color.csv");
  EXPECT_EQ(color.num_features, 64u);
  ASSERT_EQ(color.num_rows(), 4u);
  EXPECT_EQ(color.object[0], "blue_box");
  EXPECT_EQ(color.trial[1], 2);
  EXPECT_EQ(ReadFeatureTable(out_ / "features" / "look_surf.csv").num_features, 128u);
  const FeatureTable audio = ReadFeatureTable(out_ / "features" / "shake_audio.csv");
  EXPECT_EQ(audio.num_features, 100u);
  const FeatureTable haptics = ReadFeatureTable(out_ / "features" / "shake_haptics.csv");
  ASSERT_EQ(haptics.num_features, 20u);
  EXPECT_DOUBLE_EQ(haptics.row(1)[10], 2.0);  // blue_box trial 2, joint 2 = 2
  EXPECT_FALSE(fs::exists(out_ / "features" / "look_audio.csv"));
  const LabelTable labels = ReadLabelTable(out_ / "labels.csv");
  EXPECT_TRUE(labels.by_attribute.at("red").at("red_cup"));
}

TEST_F(RecordingsTest, SecondRunUsesCacheAndNewTrialIsTheOnlyWork) {
  ASSERT_TRUE(ExtractRecordings(options_).ok());
  const std::string before = ReadFile(out_ / "features" / "look_surf.csv");
  ExtractReport again = ExtractRecordings(options_);
  EXPECT_EQ(again.num_computed, 0);
  EXPECT_EQ(again.num_cached, 16);
  EXPECT_EQ(ReadFile(out_ / "features" / "look_surf.csv"), before);

  EXPECT_EQ(again.num_trials_computed, 0);
  AddTrial("red_cup", 3);
  again = ExtractRecordings(options_);
  EXPECT_EQ(again.num_computed, 4);
  EXPECT_EQ(again.num_trials_computed, 2);
  EXPECT_EQ(again.num_cached, 16);
  EXPECT_EQ(ReadFeatureTable(out_ / "features" / "look_color.csv").num_rows(), 5u);

  // Changing one input recomputes that trial's result only; changing an option redoes its modality.
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  WriteFileAtomically(recordings_ / "blue_box" / "shake" / "trial_1" / "haptics.csv",
                      "t,j1,j2\n0,5,5\n1,5,5\n");
  again = ExtractRecordings(options_);
  EXPECT_EQ(again.num_computed, 1);
  options_.color.bins_per_channel = 8;
  again = ExtractRecordings(options_);
  EXPECT_EQ(again.num_computed, 5);
  EXPECT_EQ(ReadFeatureTable(out_ / "features" / "look_color.csv").num_features, 512u);
}

TEST_F(RecordingsTest, BadInputIsOneLineAndNoPartialFile) {
  ASSERT_TRUE(ExtractRecordings(options_).ok());
  const fs::path wav = recordings_ / "red_cup" / "shake" / "trial_2" / "audio.wav";
  const std::string bytes = ReadFile(wav);
  WriteFileAtomically(wav, bytes.substr(0, 3000));
  const fs::path haptics = recordings_ / "blue_box" / "shake" / "trial_2" / "haptics.csv";
  WriteFileAtomically(haptics, "t,j1,j2\n0,1,1\n0.1,nan,1\n");
  fs::remove_all(recordings_ / "blue_box" / "look" / "trial_2" / "frames");
  fs::create_directories(recordings_ / "blue_box" / "look" / "trial_2");

  const ExtractReport report = ExtractRecordings(options_);
  EXPECT_FALSE(report.ok());
  EXPECT_TRUE(Contains(report.errors, wav.string() + ": truncated WAV")) << report.errors.front();
  EXPECT_TRUE(
      Contains(report.errors, haptics.string() + ":3: field j1 (column 2): value is not finite"));
  EXPECT_TRUE(Contains(report.errors, "shake_audio.csv: not written (1 failed trial)"));
  EXPECT_FALSE(fs::exists(out_ / "features" / "shake_audio.csv"));  // stale file removed
  EXPECT_FALSE(fs::exists(out_ / "features" / "shake_haptics.csv"));
  EXPECT_TRUE(Contains(report.skipped, (recordings_ / "blue_box" / "look" / "trial_2").string() +
                                           ": no color input"));
  EXPECT_EQ(ReadFeatureTable(out_ / "features" / "look_color.csv").num_rows(),
            3u);  // other trials go on
}

// A behavior seen only through a monochrome camera (gray frames, stored as gray or as RGB):
// with skip_gray_color no colour table, a skip line, an older table removed; any colour in
// one trial keeps it.
TEST_F(RecordingsTest, GrayFramesGetNoColourTableWhenAsked) {
  options_.modalities = {Modality::kColor};
  options_.skip_gray_color = true;
  for (const std::string object : {"red_cup", "blue_box"}) {
    for (int k = 1; k <= 2; ++k) {
      const fs::path frames =
          recordings_ / object / "shake" / ("trial_" + std::to_string(k)) / "frames";
      fs::create_directories(frames);
      const Image gray = ToGray(testing::Texture(64, 48, 7 + k + object.size()));
      WriteImage(frames / "0001.png", gray);
      Image rgb(gray.width, gray.height, 3);
      for (std::size_t i = 0; i < gray.pixels.size(); ++i)
        rgb.pixels[3 * i] = rgb.pixels[3 * i + 1] = rgb.pixels[3 * i + 2] = gray.pixels[i];
      WriteImage(frames / "0002.png", rgb);
    }
  }
  const fs::path shake_color = out_ / "features" / "shake_color.csv";
  WriteFileAtomically(shake_color, "object,trial,f0\nred_cup,1,0\n");
  const ExtractReport report = ExtractRecordings(options_);
  ASSERT_TRUE(report.ok()) << report.errors.front();
  EXPECT_TRUE(fs::exists(out_ / "features" / "look_color.csv"));
  EXPECT_FALSE(fs::exists(shake_color));
  EXPECT_TRUE(Contains(report.removed, shake_color.string()));
  EXPECT_TRUE(Contains(report.skipped,
                       shake_color.string() +
                           ": not written: the frames of shake are gray in all 4 trials "
                           "(a monochrome camera; --modalities with color extracts it anyway)"));

  // Colour in one frame of one trial: the behavior's camera has colour.
  Image colored = ReadImage(recordings_ / "red_cup" / "shake" / "trial_2" / "frames" / "0002.png");
  colored.at(3, 3, 0) = static_cast<std::uint8_t>(colored.at(3, 3, 1) ^ 0x80);
  WriteImage(recordings_ / "red_cup" / "shake" / "trial_2" / "frames" / "0002.png", colored);
  ASSERT_TRUE(ExtractRecordings(options_).ok());
  EXPECT_EQ(ReadFeatureTable(shake_color).num_rows(), 4u);

  // Asked for by name (skip_gray_color false): colour of gray frames too.
  WriteImage(recordings_ / "red_cup" / "shake" / "trial_2" / "frames" / "0002.png",
             ToGray(colored));
  options_.skip_gray_color = false;
  ASSERT_TRUE(ExtractRecordings(options_).ok());
  EXPECT_EQ(ReadFeatureTable(shake_color).num_rows(), 4u);
}

TEST_F(RecordingsTest, BrokenVideoFramesAndCloudAreNamed) {
  options_.modalities = {Modality::kColor, Modality::kFlow, Modality::kShape};
  const fs::path video_trial = recordings_ / "red_cup" / "look" / "trial_1";
  fs::remove_all(video_trial / "frames");
  WriteFileAtomically(video_trial / "video.avi", "RIFF\x10\0\0\0AVI junk");
  const fs::path bad_png = recordings_ / "blue_box" / "look" / "trial_1" / "frames" / "0002.png";
  WriteFileAtomically(bad_png, "not a png");
  WriteFileAtomically(recordings_ / "blue_box" / "look" / "trial_2" / "cloud.pcd",
                      "VERSION 0.7\nFIELDS x y\n");
  const ExtractReport report = ExtractRecordings(options_);
  EXPECT_FALSE(report.ok());
  EXPECT_TRUE(
      Contains(report.errors, (video_trial / "video.avi").string() + ": cannot open video"));
  EXPECT_TRUE(Contains(report.errors, bad_png.string() + ": cannot read image"));
  EXPECT_TRUE(Contains(report.errors, "cloud.pcd:2: header has no DATA line"))
      << ::testing::PrintToString(report.errors);
  EXPECT_TRUE(Contains(report.errors, "cannot open video (look_flow)"));
  EXPECT_FALSE(fs::exists(out_ / "features" / "look_color.csv"));
  EXPECT_FALSE(fs::exists(out_ / "features" / "look_shape.csv"));
  // Trials with one frame have no flow input: skipped, not failed.
  EXPECT_TRUE(Contains(report.skipped, "no flow input"));
}

TEST_F(RecordingsTest, BagOfWordsUsesCodebookObjects) {
  options_.modalities = {Modality::kSurf};
  options_.surf_pooling = SurfPooling::kBagOfWords;
  options_.codebook.num_words = 4;
  options_.codebook_objects = {"red_cup"};
  ASSERT_TRUE(ExtractRecordings(options_).ok());
  const FeatureTable surf = ReadFeatureTable(out_ / "features" / "look_surf.csv");
  ASSERT_EQ(surf.num_features, 4u);
  for (std::size_t i = 0; i < surf.num_rows(); ++i) {
    double sum = 0;
    for (double v : surf.row(i)) sum += v;
    EXPECT_NEAR(sum, 1.0, 1e-9);
  }
  const std::string first = ReadFile(out_ / "features" / "look_surf.csv");
  ASSERT_TRUE(ExtractRecordings(options_).ok());  // from cached descriptors, same seed: same file
  EXPECT_EQ(ReadFile(out_ / "features" / "look_surf.csv"), first);
}

TEST_F(RecordingsTest, MissingFolderIsAnError) {
  options_.recordings_dir = root_ / "nowhere";
  EXPECT_THROW(ExtractRecordings(options_), std::runtime_error);
}

}  // namespace
}  // namespace onral::extract
