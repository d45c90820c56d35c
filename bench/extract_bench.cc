// Extract benchmark: our SURF against OpenCV's SIFT on the same images in the same run,
// frames per second of color + SURF + flow on 640x480 frames, and the real-time factor of
// audio extraction. Plain timing loops; prints medians and ratios.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <string>
#include <vector>

#include "extract/audio_spectrum.h"
#include "extract/color_histogram.h"
#include "extract/image.h"
#include "extract/optical_flow.h"
#include "extract/surf.h"

namespace {

namespace ex = onral::extract;
namespace fs = std::filesystem;

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[v.size() / 2];
}

double Seconds(const std::function<void()>& body) {
  const auto start = std::chrono::steady_clock::now();
  body();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

ex::Image FromMat(const cv::Mat& bgr) {
  cv::Mat rgb;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  ex::Image image(rgb.cols, rgb.rows, 3);
  for (int y = 0; y < rgb.rows; ++y)
    std::copy_n(rgb.ptr<std::uint8_t>(y), rgb.cols * 3, image.pixels.data() + y * rgb.cols * 3);
  return image;
}

std::vector<cv::Mat> LoadPhotos() {
  std::vector<cv::Mat> photos;
  const char* env = std::getenv("ONRAL_SHARED_DATASETS");
  const fs::path dir =
      fs::path(env != nullptr ? env : ONRAL_SOURCE_DIR "/../shared/datasets") / "ispy32" / "images";
  for (int i = 1; i <= 32; ++i) {
    cv::Mat m = cv::imread((dir / (std::to_string(i) + ".jpg")).string(), cv::IMREAD_COLOR);
    if (!m.empty()) {
      if (m.cols != 640 || m.rows != 480)
        cv::resize(m, m, cv::Size(640, 480), 0, 0, cv::INTER_AREA);
      photos.push_back(m);
    }
  }
  if (photos.empty()) {  // no dataset: textured random images
    std::printf("(ispy32 photos not found under %s: using random textures)\n", dir.c_str());
    cv::RNG rng(1);
    for (int i = 0; i < 8; ++i) {
      cv::Mat m(480, 640, CV_8UC3);
      rng.fill(m, cv::RNG::UNIFORM, 0, 255);
      cv::GaussianBlur(m, m, cv::Size(0, 0), 3);
      photos.push_back(m);
    }
  }
  return photos;
}

// Median over rounds of the total time over all images.
struct Timing {
  double per_image_ms = 0;
  double keypoints = 0;
};

Timing TimeSurf(const std::vector<ex::Image>& images, int rounds, int threads) {
  ex::SurfOptions options;  // hessian 400, 4 octaves, 3 intervals, 128-d
  options.num_threads = threads;
  std::vector<double> times;
  double keypoints = 0;
  for (int r = 0; r < rounds; ++r) {
    keypoints = 0;
    times.push_back(Seconds([&] {
      for (const auto& image : images)
        keypoints += ex::DetectAndDescribeSurf(image, options).keypoints.size();
    }));
  }
  return {1000 * Median(times) / images.size(), keypoints / images.size()};
}

Timing TimeSift(const std::vector<cv::Mat>& images, int rounds) {
  auto sift = cv::SIFT::create();
  std::vector<double> times;
  double keypoints = 0;
  for (int r = 0; r < rounds; ++r) {
    keypoints = 0;
    times.push_back(Seconds([&] {
      for (const auto& image : images) {
        cv::Mat gray, descriptors;
        cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
        std::vector<cv::KeyPoint> kps;
        sift->detectAndCompute(gray, cv::noArray(), kps, descriptors);
        keypoints += kps.size();
      }
    }));
  }
  return {1000 * Median(times) / images.size(), keypoints / images.size()};
}

}  // namespace

int main(int argc, char** argv) {
  const int rounds = argc > 1 ? std::max(1, std::atoi(argv[1])) : 3;  // extract_bench [rounds]
  const std::vector<cv::Mat> photos = LoadPhotos();
  std::vector<ex::Image> images;
  for (const auto& m : photos) images.push_back(FromMat(m));
  std::printf("extract_bench: %zu images 640x480, median of %d rounds, OpenCV threads %d\n",
              images.size(), rounds, cv::getNumThreads());

  // SURF vs SIFT, both with OpenCV's thread pool, then both on one thread (images are
  // passed to SIFT as gray, the gray conversion of ours is inside the timing).
  TimeSurf(images, 1, 0);
  TimeSift(photos, 1);  // warm-up
  const Timing surf = TimeSurf(images, rounds, 0);
  const Timing sift = TimeSift(photos, rounds);
  std::printf(
      "detect+describe, default threads: our SURF (hessian 400, 128-d) %.2f ms/image (%.0f "
      "keypoints), "
      "OpenCV SIFT %.2f ms/image (%.0f keypoints), ratio SURF/SIFT %.2f (target <= 1.5)\n",
      surf.per_image_ms, surf.keypoints, sift.per_image_ms, sift.keypoints,
      surf.per_image_ms / sift.per_image_ms);
  const int threads = cv::getNumThreads();
  cv::setNumThreads(1);
  const Timing surf1 = TimeSurf(images, rounds, 1);
  const Timing sift1 = TimeSift(photos, rounds);
  std::printf(
      "detect+describe, one thread:      our SURF %.2f ms/image, OpenCV SIFT %.2f ms/image, ratio "
      "%.2f\n",
      surf1.per_image_ms, sift1.per_image_ms, surf1.per_image_ms / sift1.per_image_ms);
  ex::SurfOptions upright;
  upright.upright = true;
  upright.extended = false;
  std::vector<double> times;
  for (int r = 0; r < rounds; ++r) {
    times.push_back(Seconds([&] {
      for (const auto& image : images) ex::DetectAndDescribeSurf(image, upright);
    }));
  }
  std::printf("one thread, U-SURF 64-d: %.2f ms/image\n", 1000 * Median(times) / images.size());
  cv::setNumThreads(threads);

  // Frames per second on a 640x480 sequence: a photo translating 2 px per frame.
  std::vector<ex::Image> frames;
  for (int f = 0; f < 20; ++f) {
    cv::Mat shifted;
    cv::Mat shift = (cv::Mat_<double>(2, 3) << 1, 0, 2.0 * f, 0, 1, 0);
    cv::warpAffine(photos[0], shifted, shift, photos[0].size(), cv::INTER_LINEAR,
                   cv::BORDER_REFLECT);
    frames.push_back(FromMat(shifted));
  }
  std::vector<double> color_t, surf_t, flow_t;
  for (int r = 0; r < rounds; ++r) {
    color_t.push_back(Seconds([&] { ex::ColorHistogram(frames, nullptr); }));
    surf_t.push_back(Seconds([&] {
      for (const auto& frame : frames) ex::DetectAndDescribeSurf(frame);
    }));
    flow_t.push_back(Seconds([&] { ex::OpticalFlowSummary(frames); }));
  }
  const double n = static_cast<double>(frames.size());
  const double c = Median(color_t), s = Median(surf_t), fl = Median(flow_t);
  std::printf(
      "frames/s on 640x480: color %.0f, SURF %.1f, flow (Farneback at 320x240) %.1f, "
      "color+SURF+flow %.1f\n",
      n / c, n / s, (n - 1) / fl, n / (c + s + fl));

  // Audio: 10 s at 44.1 kHz.
  ex::Signal signal;
  signal.sample_rate = 44100;
  signal.channels.resize(1);
  std::mt19937_64 rng(1);
  std::normal_distribution<double> noise(0, 0.1);
  for (int i = 0; i < 441000; ++i)
    signal.channels[0].push_back(0.5 * std::sin(2 * M_PI * 440 * i / 44100.0) + noise(rng));
  std::vector<double> audio_t;
  for (int r = 0; r < rounds; ++r) audio_t.push_back(Seconds([&] { ex::AudioSpectrum(signal); }));
  std::printf(
      "audio STFT (window 1024, hop 512) on 10 s of 44.1 kHz: %.2f ms, real-time factor %.0fx\n",
      1000 * Median(audio_t), 10.0 / Median(audio_t));
  return 0;
}
