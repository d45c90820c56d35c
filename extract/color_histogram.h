#pragma once

#include <vector>

#include "extract/image.h"

namespace onral::extract {

/// Options of ColorHistogram().
struct ColorHistogramOptions {
  int bins_per_channel = 8;       // 8 -> 512 bins (CY101), 4 -> 64 (ISPY32)
  int foreground_threshold = 40;  // object pixel: sum of |frame - background| over RGB above this
  int open_radius = 2;            // then a morphological opening (see ForegroundMask)
  /// @throws std::invalid_argument naming the field.
  void Validate() const;
};

/// Normalised RGB histogram (sums to 1) of the object's pixels over all frames. Bin of a pixel:
/// (r * B + g) * B + b with each channel quantised to B levels. With a background image (same
/// size), only object pixels count (ForegroundMask); without, every pixel counts.
/// A frame set without any object pixel gives the histogram of all pixels (and
/// `used_background` false). @throws std::runtime_error if sizes differ or a frame is not RGB.
struct ColorHistogramResult {
  std::vector<double> histogram;
  long num_pixels = 0;  // pixels counted
  bool used_background = false;
};
ColorHistogramResult ColorHistogram(const std::vector<Image>& frames, const Image* background,
                                    const ColorHistogramOptions& options = {});

}  // namespace onral::extract
