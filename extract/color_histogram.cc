#include "extract/color_histogram.h"

#include <cstdlib>
#include <stdexcept>
#include <string>

namespace onral::extract {

void ColorHistogramOptions::Validate() const {
  if (bins_per_channel < 1 || bins_per_channel > 64) {
    throw std::invalid_argument("ColorHistogramOptions::bins_per_channel must be in [1, 64]");
  }
  if (open_radius < 0)
    throw std::invalid_argument("ColorHistogramOptions::open_radius must be >= 0");
  if (foreground_threshold < 0) {
    throw std::invalid_argument("ColorHistogramOptions::foreground_threshold must be >= 0");
  }
}

ColorHistogramResult ColorHistogram(const std::vector<Image>& frames, const Image* background,
                                    const ColorHistogramOptions& options) {
  options.Validate();
  const int B = options.bins_per_channel;
  std::vector<long> counts(static_cast<std::size_t>(B) * B * B, 0);
  std::vector<long> all_counts(counts.size(), 0);
  long object_pixels = 0, all_pixels = 0;
  for (const Image& frame : frames) {
    if (frame.channels != 3) throw std::runtime_error("color histogram: frame is not RGB");
    const bool masked = background != nullptr;
    if (masked && (background->width != frame.width || background->height != frame.height ||
                   background->channels != 3)) {
      throw std::runtime_error("color histogram: background is " +
                               std::to_string(background->width) + "x" +
                               std::to_string(background->height) + ", frames are " +
                               std::to_string(frame.width) + "x" + std::to_string(frame.height));
    }
    const std::size_t n = static_cast<std::size_t>(frame.width) * frame.height;
    const std::uint8_t* p = frame.pixels.data();
    Image mask;
    if (masked)
      mask = ForegroundMask(frame, *background, options.foreground_threshold, options.open_radius);
    for (std::size_t i = 0; i < n; ++i, p += 3) {
      const std::size_t bin =
          (static_cast<std::size_t>(p[0] * B / 256) * B + p[1] * B / 256) * B + p[2] * B / 256;
      ++all_counts[bin];
      ++all_pixels;
      if (masked && mask.pixels[i] == 0) continue;
      ++counts[bin];
      ++object_pixels;
    }
  }
  ColorHistogramResult result;
  result.used_background = background != nullptr && object_pixels > 0;
  const auto& use = result.used_background || background == nullptr ? counts : all_counts;
  result.num_pixels = result.used_background || background == nullptr ? object_pixels : all_pixels;
  result.histogram.assign(use.size(), 0.0);
  if (result.num_pixels > 0) {
    for (std::size_t k = 0; k < use.size(); ++k)
      result.histogram[k] = static_cast<double>(use[k]) / result.num_pixels;
  }
  return result;
}

}  // namespace onral::extract
