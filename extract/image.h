#pragma once

#include <cstdint>
#include <filesystem>
#include <vector>

namespace onral::extract {

/// An 8-bit image in memory, rows top to bottom, channels interleaved (RGB order when 3).
/// Our own type so that no OpenCV type appears in a header.
struct Image {
  int width = 0;
  int height = 0;
  int channels = 0;
  std::vector<std::uint8_t> pixels;  // height * width * channels

  Image() = default;
  Image(int w, int h, int c, std::uint8_t fill = 0)
      : width(w), height(h), channels(c), pixels(static_cast<std::size_t>(w) * h * c, fill) {}
  bool empty() const { return pixels.empty(); }
  std::uint8_t& at(int x, int y, int c = 0) {
    return pixels[(static_cast<std::size_t>(y) * width + x) * channels + c];
  }
  std::uint8_t at(int x, int y, int c = 0) const {
    return pixels[(static_cast<std::size_t>(y) * width + x) * channels + c];
  }
};

/// Reads a PNG, JPEG or BMP file (told by its content) as RGB (channels 3), pixel for pixel as
/// OpenCV's imread(IMREAD_COLOR) does, but a truncated or damaged file is an error and nothing
/// is printed. @throws std::runtime_error naming the file and the reason.
Image ReadImage(const std::filesystem::path& path);
/// Writes an image atomically (format from the extension). @throws std::runtime_error naming
/// the file.
void WriteImage(const std::filesystem::path& path, const Image& image);
/// Gray (channels 1) from RGB with the usual luma weights; a gray image is returned as is.
Image ToGray(const Image& image);
/// Rotates by 90 degrees clockwise (exact, no resampling).
Image Rotate90(const Image& image);

/// Per-pixel, per-channel median of images of one size: from many trials of a fixed camera it
/// is the empty scene, a background for the color histogram. @throws std::runtime_error if
/// there are none or their sizes differ.
Image MedianImage(const std::vector<Image>& images);
/// Object mask (channels 1, 255 = object): pixels whose sum of |image - background| over the
/// channels exceeds `threshold`, then a morphological opening with a square of side
/// 2 open_radius + 1 (removes thin edges of things that moved a little, e.g. an arm).
/// @throws std::runtime_error if the sizes differ.
Image ForegroundMask(const Image& image, const Image& background, int threshold,
                     int open_radius = 2);

/// The camera frames of a trial: `video.avi` (any container OpenCV reads) or the images of a
/// `frames/` folder sorted by name (png, jpg, jpeg). At most `max_frames` (evenly spaced;
/// 0 = all). @throws std::runtime_error naming the file if nothing can be read.
std::vector<Image> ReadFrames(const std::filesystem::path& video_or_folder, int max_frames = 0);
/// The frame files the trial's camera input consists of (the video, or each frame image).
std::vector<std::filesystem::path> FrameInputFiles(const std::filesystem::path& trial_dir);

}  // namespace onral::extract
