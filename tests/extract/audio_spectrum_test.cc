#include "extract/audio_spectrum.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>

#include "common/atomic_file.h"
#include "tests/testing/scratch.h"

namespace onral::extract {
namespace {

namespace fs = std::filesystem;

fs::path TempDir(const std::string& name) {
  return onral::testing::ScratchDir("extract_audio/" + name);
}

std::vector<double> Tone(double frequency, double rate, double seconds, double amplitude = 0.5) {
  std::vector<double> s(static_cast<std::size_t>(rate * seconds));
  for (std::size_t i = 0; i < s.size(); ++i)
    s[i] = amplitude * std::sin(2 * std::numbers::pi * frequency * i / rate);
  return s;
}

int LoudestBand(const std::vector<double>& grid, int t, int F) {
  return static_cast<int>(std::max_element(grid.begin() + t * F, grid.begin() + (t + 1) * F) -
                          (grid.begin() + t * F));
}

TEST(AudioSpectrumTest, PureToneLandsInItsFrequencyBin) {
  // 8 kHz sampling, 10 bands of 400 Hz: 1000 Hz is band 2, 3100 Hz band 7.
  for (auto [frequency, band] : {std::pair{1000.0, 2}, std::pair{3100.0, 7}}) {
    Signal signal{8000, {Tone(frequency, 8000, 2.0)}};
    const auto grid = AudioSpectrum(signal);
    ASSERT_EQ(grid.size(), 100u);
    for (int t = 0; t < 10; ++t) EXPECT_EQ(LoudestBand(grid, t, 10), band) << "time bin " << t;
  }
}

TEST(AudioSpectrumTest, ToneStartingHalfwayShowsInLaterTimeBins) {
  std::vector<double> samples(16000, 0.0);
  const auto tone = Tone(2200, 8000, 1.0);
  std::copy(tone.begin(), tone.end(), samples.begin() + 8000);
  const auto grid = AudioSpectrum(Signal{8000, {samples}});
  EXPECT_DOUBLE_EQ(grid[1 * 10 + 5], std::log(1e-6));  // silence
  EXPECT_GT(grid[8 * 10 + 5], grid[1 * 10 + 5] + 5);   // band 5 holds 2200 Hz
  EXPECT_EQ(LoudestBand(grid, 8, 10), 5);
}

TEST(AudioSpectrumTest, WavRoundTripAndTruncation) {
  const fs::path dir = TempDir("wav");
  WriteWav(dir / "tone.wav", Tone(1000, 8000, 1.0), 8000);
  const Signal signal = ReadSignal(dir / "tone.wav");
  EXPECT_EQ(signal.sample_rate, 8000);
  ASSERT_EQ(signal.num_samples(), 8000u);
  EXPECT_EQ(LoudestBand(AudioSpectrum(signal), 0, 10), 2);

  const std::string bytes = ReadFile(dir / "tone.wav");
  WriteFileAtomically(dir / "cut.wav", bytes.substr(0, bytes.size() / 2));
  try {
    ReadSignal(dir / "cut.wav");
    FAIL();
  } catch (const std::runtime_error& error) {
    EXPECT_NE(std::string(error.what()).find("cut.wav: truncated WAV"), std::string::npos)
        << error.what();
  }
  WriteFileAtomically(dir / "junk.wav", "not a sound file at all");
  EXPECT_THROW(ReadSignal(dir / "junk.wav"), std::runtime_error);
}

TEST(AudioSpectrumTest, CsvSignalRateFromTimeAndErrors) {
  const fs::path dir = TempDir("csv");
  std::string text = "t,x,y\n";
  for (int i = 0; i < 2000; ++i) {
    const double v = std::sin(2 * std::numbers::pi * 125 * i / 1000.0);
    text += std::to_string(i / 1000.0) + "," + std::to_string(v) + "," + std::to_string(v) + "\n";
  }
  WriteFileAtomically(dir / "vibro.csv", text);
  const Signal signal = ReadSignal(dir / "vibro.csv");
  EXPECT_NEAR(signal.sample_rate, 1000, 1e-6);
  EXPECT_EQ(signal.channels.size(), 2u);
  EXPECT_EQ(LoudestBand(AudioSpectrum(signal), 3, 10), 2);  // 125 Hz of 500: band 2

  // Accelerometer: gravity on z, a 125 Hz vibration on x, its opposite on y. Per-channel
  // spectra keep it (averaging the axes would cancel it); the mean removal drops gravity.
  std::string accel = "t,ax,ay,az\n";
  for (int i = 0; i < 2000; ++i) {
    const double v = 0.5 * std::sin(2 * std::numbers::pi * 125 * i / 1000.0);
    accel +=
        std::to_string(i / 1000.0) + "," + std::to_string(v) + "," + std::to_string(-v) + ",9.81\n";
  }
  WriteFileAtomically(dir / "accel.csv", accel);
  const auto grid = AudioSpectrum(ReadSignal(dir / "accel.csv"));
  EXPECT_EQ(LoudestBand(grid, 3, 10), 2);
  EXPECT_LT(grid[3 * 10 + 0], grid[3 * 10 + 2] - 3);

  WriteFileAtomically(dir / "nan.csv", "t,x\n0,1\n0.001,nan\n");
  try {
    ReadSignal(dir / "nan.csv");
    FAIL();
  } catch (const std::runtime_error& error) {
    EXPECT_NE(std::string(error.what()).find("nan.csv:3:"), std::string::npos) << error.what();
  }
  WriteFileAtomically(dir / "cols.csv", "t,x\n0,1\n0.001,2,3\n");
  try {
    ReadSignal(dir / "cols.csv");
    FAIL();
  } catch (const std::runtime_error& error) {
    EXPECT_NE(std::string(error.what()).find("cols.csv:3: expected 2 columns, got 3"),
              std::string::npos)
        << error.what();
  }
}

TEST(AudioSpectrumTest, ShortSignalStillGivesFullGrid) {
  const auto grid = AudioSpectrum(Signal{8000, {Tone(1000, 8000, 0.05)}});  // 400 samples
  ASSERT_EQ(grid.size(), 100u);
  for (int t = 0; t < 10; ++t) EXPECT_EQ(LoudestBand(grid, t, 10), 2);
  EXPECT_THROW(AudioSpectrum(Signal{8000, {std::vector<double>(10, 0.0)}}), std::runtime_error);
}

}  // namespace
}  // namespace onral::extract
