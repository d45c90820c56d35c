// Every rendered file parses: WAV by libsndfile, PNG by OpenCV, PCD header, CSV widths.
#include <gtest/gtest.h>
#include <sndfile.h>

#include <cstring>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "data/synth/recording_generator.h"

namespace onral::synth {
namespace {

struct Reader {
  const std::string* bytes;
  sf_count_t position = 0;
};

SF_INFO ReadWav(const std::string& bytes, std::vector<float>& samples) {
  SF_VIRTUAL_IO io{
      [](void* d) -> sf_count_t { return static_cast<Reader*>(d)->bytes->size(); },
      [](sf_count_t offset, int whence, void* d) -> sf_count_t {
        auto* r = static_cast<Reader*>(d);
        r->position = (whence == SEEK_SET   ? 0
                       : whence == SEEK_CUR ? r->position
                                            : r->bytes->size()) +
                      offset;
        return r->position;
      },
      [](void* out, sf_count_t count, void* d) -> sf_count_t {
        auto* r = static_cast<Reader*>(d);
        const sf_count_t n = std::min<sf_count_t>(count, r->bytes->size() - r->position);
        std::memcpy(out, r->bytes->data() + r->position, n);
        r->position += n;
        return n;
      },
      nullptr, [](void* d) -> sf_count_t { return static_cast<Reader*>(d)->position; }};
  Reader reader{&bytes};
  SF_INFO info{};
  SNDFILE* file = sf_open_virtual(&io, SFM_READ, &info, &reader);
  EXPECT_NE(file, nullptr) << sf_strerror(nullptr);
  if (file == nullptr) return info;
  samples.resize(info.frames * info.channels);
  EXPECT_EQ(sf_readf_float(file, samples.data(), info.frames), info.frames);
  sf_close(file);
  return info;
}

std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> lines;
  std::stringstream in(text);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

const TrialFile& Find(const std::vector<TrialFile>& files, const std::string& name) {
  for (const TrialFile& f : files) {
    if (f.name == name) return f;
  }
  throw std::runtime_error("no " + name);
}

TEST(FilesTest, ManipulationTrialFilesParse) {
  const ObjectProperties object = SampleObject(1, "obj_004");
  const RenderOptions render;
  const std::vector<TrialFile> files = RenderTrial(object, Behavior::kGrasp, 1, 1, render);
  std::vector<std::string> names;
  for (const TrialFile& f : files) names.push_back(f.name);
  EXPECT_EQ(names, TrialFileNames(Behavior::kGrasp, render));

  std::vector<float> samples;
  const SF_INFO info = ReadWav(Find(files, "audio.wav").bytes, samples);
  EXPECT_EQ(info.samplerate, 16000);
  EXPECT_EQ(info.channels, 1);
  EXPECT_EQ(info.frames, 32000);  // grasp lasts 2 s
  EXPECT_EQ(info.format, SF_FORMAT_WAV | SF_FORMAT_PCM_16);

  const std::string& png = Find(files, "frames/0001.png").bytes;
  const cv::Mat frame =
      cv::imdecode(cv::Mat(1, static_cast<int>(png.size()), CV_8UC1, const_cast<char*>(png.data())),
                   cv::IMREAD_UNCHANGED);
  EXPECT_EQ(frame.cols, 160);
  EXPECT_EQ(frame.rows, 120);
  EXPECT_EQ(frame.channels(), 1);  // the manipulation camera is monochrome

  const auto haptics = Lines(Find(files, "haptics.csv").bytes);
  EXPECT_EQ(haptics[0], "t,j1,j2,j3,j4,j5,j6,j7");
  EXPECT_EQ(haptics.size(), 1u + 201u);  // 2 s at 100 Hz, both ends
  EXPECT_EQ(std::count(haptics[1].begin(), haptics[1].end(), ','), 7);
  EXPECT_EQ(haptics[1].substr(0, 5), "0.00,");
  const auto fingers = Lines(Find(files, "fingers.csv").bytes);
  EXPECT_EQ(fingers[0], "t,f1,f2,f3,f4,f5,f6");
  const auto vibro = Lines(Find(files, "vibro.csv").bytes);
  EXPECT_EQ(vibro[0], "t,ax,ay,az");
  EXPECT_EQ(vibro.size(), 1u + 1001u);  // 2 s at 500 Hz
}

TEST(FilesTest, LookTrialHasColorFramesAndAPointCloud) {
  ObjectProperties object = SampleObject(1, "obj_005");
  object.shape = Shape::kBox;
  const std::vector<TrialFile> files = RenderTrial(object, Behavior::kLook, 2, 1, RenderOptions{});
  const std::string& png = Find(files, "frames/0003.png").bytes;
  const cv::Mat frame =
      cv::imdecode(cv::Mat(1, static_cast<int>(png.size()), CV_8UC1, const_cast<char*>(png.data())),
                   cv::IMREAD_UNCHANGED);
  EXPECT_EQ(frame.channels(), 3);
  EXPECT_THROW(Find(files, "audio.wav"), std::runtime_error);

  const auto pcd = Lines(Find(files, "cloud.pcd").bytes);
  ASSERT_GT(pcd.size(), 11u);
  EXPECT_EQ(pcd[1], "VERSION 0.7");
  EXPECT_EQ(pcd[2], "FIELDS x y z");
  EXPECT_EQ(pcd[6], "WIDTH 500");
  EXPECT_EQ(pcd[9], "POINTS 500");
  EXPECT_EQ(pcd[10], "DATA ascii");
  EXPECT_EQ(pcd.size(), 11u + 500u);
  // Every point lies on the object's surface (a box: within its extent, up to noise).
  for (std::size_t i = 11; i < pcd.size(); ++i) {
    std::stringstream line(pcd[i]);
    double x, y, z;
    ASSERT_TRUE(line >> x >> y >> z) << pcd[i];
    EXPECT_LE(std::abs(x), object.size_m / 2.0 + 0.005);
    EXPECT_LE(z, object.height_m + 0.005);
  }
}

}  // namespace
}  // namespace onral::synth
