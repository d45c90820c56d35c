#include "extract/image.h"

#include <algorithm>
#include <cctype>
#include <climits>
#include <cstdlib>
#include <opencv2/core.hpp>
#include <opencv2/core/utils/logger.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <opencv2/videoio/registry.hpp>
#include <stdexcept>
#include <string>

#include "common/atomic_file.h"
#include "extract/image_decoders.h"

namespace onral::extract {
namespace {

namespace fs = std::filesystem;

// OpenCV's own log lines (a video backend's WARN and ERROR probes) off, once: a file it
// cannot read reaches the user as our one-line error naming the file.
void SilenceOpenCvLog() {
  static const bool silenced = [] {
    cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_SILENT);
    return true;
  }();
  (void)silenced;
}

Image FromMat(const cv::Mat& bgr) {
  cv::Mat rgb;
  if (bgr.channels() == 1) {
    cv::cvtColor(bgr, rgb, cv::COLOR_GRAY2RGB);
  } else if (bgr.channels() == 4) {
    cv::cvtColor(bgr, rgb, cv::COLOR_BGRA2RGB);
  } else {
    cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  }
  Image image(rgb.cols, rgb.rows, 3);
  for (int y = 0; y < rgb.rows; ++y) {
    std::copy_n(rgb.ptr<std::uint8_t>(y), rgb.cols * 3, image.pixels.data() + y * rgb.cols * 3);
  }
  return image;
}

bool IsImageFile(const fs::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  return ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".bmp";
}

std::vector<std::size_t> EvenlySpaced(std::size_t count, int max_frames) {
  std::vector<std::size_t> picks;
  if (max_frames <= 0 || count <= static_cast<std::size_t>(max_frames)) {
    for (std::size_t i = 0; i < count; ++i) picks.push_back(i);
    return picks;
  }
  for (int k = 0; k < max_frames; ++k) picks.push_back(k * count / max_frames);
  return picks;
}

}  // namespace

// PNG is decoded by our own libpng calls; JPEG and BMP are checked by our own pass before
// OpenCV decodes them. libpng and libjpeg print their errors and warnings to stderr (and
// libjpeg fills a truncated image with gray), OpenCV prints every exception of its readers.
Image ReadImage(const fs::path& path) {
  const std::string bytes = ReadFile(path);
  const auto fail = [&](const std::string& reason) {
    return std::runtime_error(path.string() + ": cannot read image" +
                              (reason.empty() ? "" : ": " + reason));
  };
  if (bytes.size() > static_cast<std::size_t>(INT_MAX)) throw fail("larger than 2 GB");
  try {
    if (IsPng(bytes)) return DecodePng(bytes);
    if (IsJpeg(bytes)) {
      CheckJpeg(bytes);
    } else if (IsBmp(bytes)) {
      CheckBmp(bytes);
    } else {
      throw std::runtime_error(bytes.empty() ? "empty file" : "not a PNG, JPEG or BMP file");
    }
  } catch (const std::runtime_error& error) {
    throw fail(error.what());
  }
  SilenceOpenCvLog();
  const cv::Mat encoded(1, static_cast<int>(bytes.size()), CV_8UC1,
                        const_cast<char*>(bytes.data()));
  cv::Mat mat;
  try {
    mat = cv::imdecode(encoded, cv::IMREAD_COLOR);
  } catch (const cv::Exception& error) {
    std::string reason = error.err;  // OpenCV's message without its file and line, on one line
    std::replace(reason.begin(), reason.end(), '\n', ' ');
    throw fail(reason);
  }
  if (mat.empty()) throw fail("");
  return FromMat(mat);
}

// Encoded in memory, then written atomically: no partial image is left, and no codec writes
// to the file (or complains about it) itself.
void WriteImage(const fs::path& path, const Image& image) {
  cv::Mat mat(image.height, image.width, image.channels == 1 ? CV_8UC1 : CV_8UC3,
              const_cast<std::uint8_t*>(image.pixels.data()));
  cv::Mat out;
  if (image.channels == 3)
    cv::cvtColor(mat, out, cv::COLOR_RGB2BGR);
  else
    out = mat;
  std::vector<std::uint8_t> encoded;
  SilenceOpenCvLog();
  bool ok = false;
  try {
    ok = cv::imencode(path.extension().string(), out, encoded);
  } catch (const cv::Exception&) {
    ok = false;  // no encoder for the extension
  }
  if (!ok) {
    throw std::runtime_error(path.string() + ": cannot write image (no encoder for '" +
                             path.extension().string() + "')");
  }
  WriteFileAtomically(path, std::string(encoded.begin(), encoded.end()));
}

Image ToGray(const Image& image) {
  if (image.channels == 1) return image;
  Image gray(image.width, image.height, 1);
  const std::size_t n = static_cast<std::size_t>(image.width) * image.height;
  const std::uint8_t* p = image.pixels.data();
  for (std::size_t i = 0; i < n; ++i, p += 3) {
    // ITU-R BT.601 luma in fixed point, as cv::cvtColor.
    gray.pixels[i] =
        static_cast<std::uint8_t>((p[0] * 4899 + p[1] * 9617 + p[2] * 1868 + 8192) >> 14);
  }
  return gray;
}

Image Rotate90(const Image& image) {
  Image out(image.height, image.width, image.channels);
  for (int y = 0; y < image.height; ++y) {
    for (int x = 0; x < image.width; ++x) {
      for (int c = 0; c < image.channels; ++c)
        out.at(image.height - 1 - y, x, c) = image.at(x, y, c);
    }
  }
  return out;
}

Image MedianImage(const std::vector<Image>& images) {
  if (images.empty()) throw std::runtime_error("median image: no images");
  const Image& first = images.front();
  for (const Image& image : images) {
    if (image.width != first.width || image.height != first.height ||
        image.channels != first.channels) {
      throw std::runtime_error("median image: images differ in size (" +
                               std::to_string(image.width) + "x" + std::to_string(image.height) +
                               " vs " + std::to_string(first.width) + "x" +
                               std::to_string(first.height) + ")");
    }
  }
  Image median(first.width, first.height, first.channels);
  std::vector<std::uint8_t> values(images.size());
  for (std::size_t i = 0; i < median.pixels.size(); ++i) {
    for (std::size_t k = 0; k < images.size(); ++k) values[k] = images[k].pixels[i];
    std::nth_element(values.begin(), values.begin() + values.size() / 2, values.end());
    median.pixels[i] = values[values.size() / 2];
  }
  return median;
}

Image ForegroundMask(const Image& image, const Image& background, int threshold, int open_radius) {
  if (image.width != background.width || image.height != background.height ||
      image.channels != background.channels) {
    throw std::runtime_error("background is " + std::to_string(background.width) + "x" +
                             std::to_string(background.height) + ", frame is " +
                             std::to_string(image.width) + "x" + std::to_string(image.height));
  }
  Image mask(image.width, image.height, 1);
  const std::size_t n = static_cast<std::size_t>(image.width) * image.height;
  for (std::size_t i = 0; i < n; ++i) {
    int diff = 0;
    for (int c = 0; c < image.channels; ++c) {
      diff += std::abs(image.pixels[i * image.channels + c] -
                       background.pixels[i * image.channels + c]);
    }
    mask.pixels[i] = diff > threshold ? 255 : 0;
  }
  if (open_radius > 0) {
    cv::Mat mat(mask.height, mask.width, CV_8UC1, mask.pixels.data());
    const cv::Mat kernel = cv::getStructuringElement(
        cv::MORPH_RECT, cv::Size(2 * open_radius + 1, 2 * open_radius + 1));
    cv::morphologyEx(mat, mat, cv::MORPH_OPEN, kernel);  // in place on mask's pixels
  }
  return mask;
}

std::vector<fs::path> FrameInputFiles(const fs::path& trial_dir) {
  std::vector<fs::path> files;
  for (const char* name : {"video.avi", "video.mp4", "video.mkv"}) {
    if (fs::is_regular_file(trial_dir / name)) return {trial_dir / name};
  }
  const fs::path folder = trial_dir / "frames";
  if (fs::is_directory(folder)) {
    for (const auto& entry : fs::directory_iterator(folder)) {
      if (entry.is_regular_file() && IsImageFile(entry.path())) files.push_back(entry.path());
    }
    std::sort(files.begin(), files.end());
  }
  return files;
}

std::vector<Image> ReadFrames(const fs::path& video_or_folder, int max_frames) {
  std::vector<Image> frames;
  if (fs::is_directory(video_or_folder)) {
    std::vector<fs::path> files;
    for (const auto& entry : fs::directory_iterator(video_or_folder)) {
      if (entry.is_regular_file() && IsImageFile(entry.path())) files.push_back(entry.path());
    }
    std::sort(files.begin(), files.end());
    if (files.empty())
      throw std::runtime_error(video_or_folder.string() + ": no frame images (png, jpg)");
    for (std::size_t i : EvenlySpaced(files.size(), max_frames))
      frames.push_back(ReadImage(files[i]));
    return frames;
  }
  // Named backends only: with CAP_ANY, OpenCV also offers the file name to its camera
  // backends (gPhoto2, GStreamer), and gPhoto2's probe is not thread-safe (extraction opens
  // videos from several threads). FFmpeg reads every container we accept; OpenCV's own
  // MJPEG reader stands in for a build without FFmpeg.
  SilenceOpenCvLog();
  const int backend =
      cv::videoio_registry::hasBackend(cv::CAP_FFMPEG) ? cv::CAP_FFMPEG : cv::CAP_OPENCV_MJPEG;
  cv::VideoCapture capture(video_or_folder.string(), backend);
  if (!capture.isOpened())
    throw std::runtime_error(video_or_folder.string() + ": cannot open video");
  std::vector<cv::Mat> all;
  cv::Mat frame;
  while (capture.read(frame) && !frame.empty()) all.push_back(frame.clone());
  if (all.empty()) throw std::runtime_error(video_or_folder.string() + ": video has no frames");
  for (std::size_t i : EvenlySpaced(all.size(), max_frames)) frames.push_back(FromMat(all[i]));
  return frames;
}

}  // namespace onral::extract
