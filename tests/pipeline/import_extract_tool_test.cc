// The command lines of onral-import and onral-extract, with the real binaries: usage errors
// exit 2 with one "<tool>: usage error: ..." line naming the flag, before any work.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "common/atomic_file.h"
#include "extract/image.h"
#include "tool_run.h"

namespace onral::testing {
namespace {

namespace fs = std::filesystem;

void ExpectUsageErrors(const std::string& tool, const fs::path& dir,
                       const std::vector<std::pair<std::string, std::string>>& cases) {
  for (const auto& [args, what] : cases) {
    const ToolRun run = RunToolBinary(tool, args, dir);
    EXPECT_EQ(run.status, 2) << tool << " " << args << "\n" << run.output;
    EXPECT_EQ(run.output, tool + ": usage error: " + what + " (see --help)\n")
        << tool << " " << args;
  }
}

TEST(ImportTool, BadCommandLinesExit2NamingTheFlag) {
  const fs::path dir = ToolScratch("import_tool_test");
  fs::create_directories(dir / "src");
  std::ofstream(dir / "file.txt") << "x";
  ExpectUsageErrors(
      "onral-import", dir,
      {
          {"cy101 --bogus", "The following argument was not expected: --bogus"},
          {"", "dataset is required"},
          {"cy102 --source src", "dataset: unknown dataset 'cy102' (expected cy101 or ispy32)"},
          {"cy101 --source nowhere --out o", "--source nowhere: no such folder"},
          {"cy101 --source file.txt --out o", "--source file.txt: is not a folder"},
          {"cy101 --source src --out file.txt", "--out file.txt: is not a folder"},
      });
  // The default source ($DATA_DIR/<dataset>) is named too, as an error (exit 1).
  ::setenv("DATA_DIR", (dir / "datasets").c_str(), 1);
  const ToolRun run = RunToolBinary("onral-import", "ispy32 --out o", dir);
  ::unsetenv("DATA_DIR");
  EXPECT_EQ(run.status, 1) << run.output;
  EXPECT_EQ(run.output, "onral-import: error: " + (dir / "datasets" / "ispy32").string() +
                            ": no such folder (the default --source, $DATA_DIR/<dataset>)\n");
  EXPECT_FALSE(fs::exists(dir / "o"));
}

// An output folder that cannot be written fails before any work, naming the flag (/proc
// refuses new folders even to root, whom permissions would not stop).
TEST(ImportTool, UnwritableOutputFolderFailsFirst) {
  const fs::path dir = ToolScratch("unwritable_out_test");
  fs::create_directories(dir / "recordings");
  for (const auto& [tool, args] : std::vector<std::pair<std::string, std::string>>{
           {"onral-import", "cy101 --source recordings --out /proc/onral_no_such/out"},
           {"onral-extract", "--recordings recordings --out /proc/onral_no_such/out"}}) {
    const ToolRun run = RunToolBinary(tool, args, dir);
    EXPECT_EQ(run.status, 1) << tool << "\n" << run.output;
    EXPECT_EQ(
        run.output.rfind(tool + ": error: --out /proc/onral_no_such/out: cannot write there (", 0),
        0u)
        << run.output;
    EXPECT_EQ(std::count(run.output.begin(), run.output.end(), '\n'), 1)
        << "one line: " << run.output;
  }
}

TEST(ExtractTool, BadCommandLinesExit2NamingTheFlag) {
  const fs::path dir = ToolScratch("extract_tool_test");
  fs::create_directories(dir / "rec");
  std::ofstream(dir / "file.txt") << "x";
  ExpectUsageErrors(
      "onral-extract", dir,
      {
          {"--bogus", "The following argument was not expected: --bogus"},
          {"--threads abc", "Could not convert: --threads = abc"},
          {"--threads -1", "--threads: expected a whole number in [0, 256], got -1"},
          {"--threads 100000", "--threads: expected a whole number in [0, 256], got 100000"},
          {"--color-bins 0", "--color-bins: expected a whole number in [1, 64], got 0"},
          {"--color-threshold -1",
           "--color-threshold: expected a whole number in [0, 765], got -1"},
          {"--color-frames -1", "--color-frames: expected a whole number in [0, 100000], got -1"},
          {"--hessian -1", "--hessian: expected a number >= 0, got -1"},
          {"--octaves 0", "--octaves: expected a whole number in [1, 8], got 0"},
          {"--intervals 9", "--intervals: expected a whole number in [1, 8], got 9"},
          {"--extended 2", "--extended: expected a whole number in [0, 1], got 2"},
          {"--upright -1", "--upright: expected a whole number in [0, 1], got -1"},
          {"--surf-frames -3", "--surf-frames: expected a whole number in [0, 100000], got -3"},
          {"--codebook-size 0", "--codebook-size: expected a whole number in [1, 100000], got 0"},
          {"--audio-time-bins 0",
           "--audio-time-bins: expected a whole number in [1, 10000], got 0"},
          {"--audio-frequency-bins -2",
           "--audio-frequency-bins: expected a whole number in [1, 10000], got -2"},
          {"--audio-window 8", "--audio-window: expected a whole number in [16, 1048576], got 8"},
          {"--vibro-window 0", "--vibro-window: expected a whole number in [16, 1048576], got 0"},
          {"--haptic-bins 0", "--haptic-bins: expected a whole number in [1, 10000], got 0"},
          {"--seed -1", "--seed: expected a whole number in [0, 18446744073709551615], got '-1'"},
          {"--seed 1x", "--seed: expected a whole number in [0, 18446744073709551615], got '1x'"},
          {"--hessian nan", "--hessian: expected a number >= 0, got nan"},
          {"--joints -1", "--joints: expected a whole number in [0, 10000], got -1"},
          {"--surf-object-only 3", "--surf-object-only: expected a whole number in [0, 1], got 3"},
          {"--recordings nowhere", "--recordings nowhere: no such folder"},
          {"--recordings file.txt", "--recordings file.txt: is not a folder"},
          {"--recordings rec --out file.txt", "--out file.txt: is not a folder"},
          {"--recordings rec --modalities color,color", "--modalities: 'color' appears twice"},
          {"--recordings rec --modalities ,", "--modalities: expected at least one modality"},
          {"--recordings rec --surf-pooling max", "--surf-pooling must be mean or bow, got 'max'"},
          {"surf .", "IMAGE .: is a directory"},
          {"surf none.png", "IMAGE none.png: no such file"},
          {"surf file.txt --octaves 0", "--octaves: expected a whole number in [1, 8], got 0"},
          {"background . --out b.png", "IMAGES .: is a directory"},
          {"background file.txt --out .", "--out .: is a directory"},
      });
}

// Broken videos: each reported in one line of ours, and OpenCV prints none of its own.
TEST(ExtractTool, BrokenVideosAreOurLinesOnly) {
  const fs::path dir = ToolScratch("extract_tool_broken");
  for (int k = 1; k <= 3; ++k) {
    const fs::path trial = dir / "recordings" / "cup" / "look" / ("trial_" + std::to_string(k));
    fs::create_directories(trial);
    std::ofstream(trial / "video.avi") << "RIFF not really a video " << k;
  }
  const ToolRun run =
      RunToolBinary("onral-extract", "--recordings recordings --out out --modalities color", dir);
  EXPECT_EQ(run.status, 1) << run.output;
  std::istringstream lines(run.output);
  int errors = 0;
  for (std::string line; std::getline(lines, line);) {
    EXPECT_EQ(line.rfind("onral-extract: ", 0), 0u) << "not our line: " << line;
    errors += line.find("onral-extract: error: ") == 0;
  }
  EXPECT_EQ(errors, 4) << run.output;  // three trials and the table not written
}

// A frame cut short (PNG and JPEG): libpng's "Read Error" and libjpeg's "Premature end of JPEG
// file" are not printed; each is our one line naming the file, with the reason.
TEST(ExtractTool, BrokenImagesAreOurLinesOnly) {
  const fs::path dir = ToolScratch("extract_tool_broken_images");
  extract::Image image(64, 48, 3);
  for (int y = 0; y < image.height; ++y)
    for (int x = 0; x < image.width; ++x)
      for (int c = 0; c < 3; ++c) image.at(x, y, c) = static_cast<std::uint8_t>(x * 4 + y * c);
  const fs::path look = dir / "recordings" / "cup" / "look";
  const fs::path good = look / "trial_3" / "frames" / "0001.png";
  fs::create_directories(good.parent_path());
  extract::WriteImage(good, image);
  extract::WriteImage(dir / "whole.jpg", image);
  const std::string png = ReadFile(good), jpeg = ReadFile(dir / "whole.jpg");
  WriteFileAtomically(look / "trial_1" / "frames" / "0001.png", png.substr(0, png.size() / 2));
  WriteFileAtomically(look / "trial_2" / "frames" / "0001.jpg", jpeg.substr(0, jpeg.size() / 2));
  WriteFileAtomically(dir / "cut.png", png.substr(0, png.size() / 2));
  const std::string png_error = "cannot read image: the file ends early (truncated)";
  const std::string jpeg_error = "cannot read image: Premature end of JPEG file";

  const ToolRun run =
      RunToolBinary("onral-extract", "--recordings recordings --out out --modalities color", dir);
  EXPECT_EQ(run.status, 1) << run.output;
  std::vector<std::string> errors;
  std::istringstream lines(run.output);
  for (std::string line; std::getline(lines, line);) {
    EXPECT_EQ(line.rfind("onral-extract: ", 0), 0u) << "not our line: " << line;
    if (line.rfind("onral-extract: error: ", 0) == 0) errors.push_back(line);
  }
  EXPECT_EQ(errors,
            (std::vector<std::string>{
                "onral-extract: error: recordings/cup/look/trial_1/frames/0001.png: " + png_error +
                    " (look_color)",
                "onral-extract: error: recordings/cup/look/trial_2/frames/0001.jpg: " + jpeg_error +
                    " (look_color)",
                "onral-extract: error: out/features/look_color.csv: not written (2 failed "
                "trials)"}));

  const ToolRun surf = RunToolBinary("onral-extract", "surf cut.png", dir);
  EXPECT_EQ(surf.status, 1);
  EXPECT_EQ(surf.output, "onral-extract: error: cut.png: " + png_error + "\n");
  const ToolRun background = RunToolBinary("onral-extract",
                                           "background recordings/cup/look/trial_2/frames/0001.jpg "
                                           "--out b.png",
                                           dir);
  EXPECT_EQ(background.status, 1);
  EXPECT_EQ(
      background.output,
      "onral-extract: error: recordings/cup/look/trial_2/frames/0001.jpg: " + jpeg_error + "\n");
  EXPECT_FALSE(fs::exists(dir / "b.png"));
}

// Without --modalities, no colour table for a behavior whose frames are all gray; a list that
// names color gets it.
TEST(ExtractTool, ColourOnlyWhereTheFramesHaveColour) {
  const fs::path dir = ToolScratch("extract_tool_gray_colour");
  for (const std::string object : {"cup", "box"}) {
    for (const std::string behavior : {"look", "shake"}) {
      extract::Image frame(32, 24, behavior == "look" ? 3 : 1);
      for (std::size_t i = 0; i < frame.pixels.size(); ++i)
        frame.pixels[i] = static_cast<std::uint8_t>(i * 7 + object.size() * 40);
      const fs::path frames = dir / "recordings" / object / behavior / "trial_1" / "frames";
      fs::create_directories(frames);
      extract::WriteImage(frames / "0001.png", frame);
    }
  }
  const ToolRun plain = RunToolBinary("onral-extract", "--recordings recordings --out out", dir);
  EXPECT_EQ(plain.status, 0) << plain.output;
  EXPECT_NE(plain.output.find("onral-extract: skipped: out/features/shake_color.csv: not written: "
                              "the frames of shake are gray in all 2 trials (a monochrome camera; "
                              "--modalities with color extracts it anyway)\n"),
            std::string::npos)
      << plain.output;
  EXPECT_TRUE(fs::exists(dir / "out" / "features" / "look_color.csv"));
  EXPECT_TRUE(fs::exists(dir / "out" / "features" / "shake_surf.csv"));
  EXPECT_FALSE(fs::exists(dir / "out" / "features" / "shake_color.csv"));
  const ToolRun named =
      RunToolBinary("onral-extract", "--recordings recordings --out out --modalities color", dir);
  EXPECT_EQ(named.status, 0) << named.output;
  EXPECT_TRUE(fs::exists(dir / "out" / "features" / "shake_color.csv"));
}

}  // namespace
}  // namespace onral::testing
