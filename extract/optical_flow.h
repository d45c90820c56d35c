#pragma once

#include <vector>

#include "extract/image.h"

namespace onral::extract {

/// Options of OpticalFlowSummary(): OpenCV's dense Farneback flow between consecutive frames.
struct OpticalFlowOptions {
  int num_directions = 8;  // direction histogram bins; width = num_directions + 2
  int max_width = 320;     // frames wider than this are downscaled first (0 = never)
  double pyramid_scale = 0.5;
  int levels = 3;
  int window_size = 15;
  int iterations = 3;
  /// @throws std::invalid_argument naming the field.
  void Validate() const;
};

/// Fixed-width summary of the motion in a frame sequence (default 10 values):
///   f0..f(D-1)  magnitude-weighted direction histogram, sums to 1 (all 0 without motion);
///               bin k is centred on k * 360/D degrees, image axes (0 = +x right, 90 = +y down)
///   fD          mean flow magnitude, pixels of the original frame per frame step
///   fD+1        standard deviation of the flow magnitude (same unit)
/// @throws std::runtime_error with fewer than 2 frames or frames of different sizes.
std::vector<double> OpticalFlowSummary(const std::vector<Image>& frames,
                                       const OpticalFlowOptions& options = {});

}  // namespace onral::extract
