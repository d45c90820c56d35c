#pragma once

#include <cstddef>
#include <span>
#include <vector>

#include "extract/image.h"

namespace onral::extract {

/// Options of DetectAndDescribeSurf(): SURF (Bay et al., CVIU 2008). Defaults match
/// OpenCV-contrib's cv::xfeatures2d::SURF(400, 4, 3, extended=true, upright=false), so
/// "hessian 400" means the same response scale (box-filter responses of 0..255 intensities).
struct SurfOptions {
  double hessian_threshold = 400;  // minimum det(H) of a keypoint
  int num_octaves = 4;             // filter sizes double per octave
  int num_intervals = 3;           // scales per octave where maxima are searched
  bool extended = true;            // 128-d descriptor (sign-split sums) instead of 64-d
  bool upright = false;            // skip orientation (angle 0): U-SURF
  int max_keypoints = 0;           // keep the strongest ones (0 = all)
  int num_threads = 0;             // 0 = OpenCV's default pool, 1 = this thread only
  /// @throws std::invalid_argument naming the field.
  void Validate() const;
};

struct SurfKeypoint {
  float x = 0, y = 0;  // image pixels (0,0 = centre of the top-left pixel)
  float size = 0;      // box-filter side in pixels (scale s = 1.2 * size / 9)
  float angle = 0;     // dominant orientation, degrees in [0, 360), image axes (y down)
  float response = 0;  // det of the approximated Hessian
  int octave = 0;
  int laplacian = 0;  // sign of the trace: +1 dark blob, -1 bright blob
};

struct SurfFeatures {
  std::vector<SurfKeypoint> keypoints;
  std::size_t descriptor_size = 0;  // 64 or 128
  std::vector<float> descriptors;   // row i = keypoint i, unit length
  std::span<const float> descriptor(std::size_t i) const {
    return {descriptors.data() + i * descriptor_size, descriptor_size};
  }
};

/// Fast-Hessian detection on the integral image, Haar-wavelet orientation and descriptors.
/// Accepts gray or RGB images. Keypoints sorted by decreasing response. With a `mask` (gray,
/// same size), only keypoints centred on a nonzero mask pixel are kept.
SurfFeatures DetectAndDescribeSurf(const Image& image, const SurfOptions& options = {},
                                   const Image* mask = nullptr);

}  // namespace onral::extract
