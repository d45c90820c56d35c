#include "extract/optical_flow.h"

#include <cmath>
#include <numbers>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>
#include <stdexcept>

namespace onral::extract {

void OpticalFlowOptions::Validate() const {
  auto fail = [](const char* what) {
    throw std::invalid_argument(std::string("OpticalFlowOptions::") + what);
  };
  if (num_directions < 1) fail("num_directions must be >= 1");
  if (max_width < 0) fail("max_width must be >= 0");
  if (!(pyramid_scale > 0 && pyramid_scale < 1)) fail("pyramid_scale must be in (0, 1)");
  if (levels < 1) fail("levels must be >= 1");
  if (window_size < 3) fail("window_size must be >= 3");
  if (iterations < 1) fail("iterations must be >= 1");
}

std::vector<double> OpticalFlowSummary(const std::vector<Image>& frames,
                                       const OpticalFlowOptions& options) {
  options.Validate();
  if (frames.size() < 2)
    throw std::runtime_error("optical flow needs at least 2 frames, got " +
                             std::to_string(frames.size()));
  const int width = frames[0].width, height = frames[0].height;
  double scale = 1.0;
  if (options.max_width > 0 && width > options.max_width)
    scale = static_cast<double>(options.max_width) / width;
  auto prepare = [&](const Image& frame) {
    if (frame.width != width || frame.height != height) {
      throw std::runtime_error("optical flow: frames differ in size (" +
                               std::to_string(frame.width) + "x" + std::to_string(frame.height) +
                               " vs " + std::to_string(width) + "x" + std::to_string(height) + ")");
    }
    const Image gray = ToGray(frame);
    cv::Mat mat(gray.height, gray.width, CV_8UC1, const_cast<std::uint8_t*>(gray.pixels.data()));
    cv::Mat out;
    if (scale < 1.0)
      cv::resize(mat, out, cv::Size(), scale, scale, cv::INTER_AREA);
    else
      out = mat.clone();
    return out;
  };
  const int D = options.num_directions;
  std::vector<double> direction(D, 0.0);
  double sum = 0, sum_sq = 0, total_weight = 0;
  long count = 0;
  cv::Mat previous = prepare(frames[0]), flow;
  for (std::size_t f = 1; f < frames.size(); ++f) {
    cv::Mat current = prepare(frames[f]);
    cv::calcOpticalFlowFarneback(previous, current, flow, options.pyramid_scale, options.levels,
                                 options.window_size, options.iterations, 5, 1.1, 0);
    for (int y = 0; y < flow.rows; ++y) {
      const cv::Point2f* row = flow.ptr<cv::Point2f>(y);
      for (int x = 0; x < flow.cols; ++x) {
        const double dx = row[x].x / scale, dy = row[x].y / scale;
        const double magnitude = std::sqrt(dx * dx + dy * dy);
        sum += magnitude;
        sum_sq += magnitude * magnitude;
        ++count;
        if (magnitude <= 1e-6) continue;
        double angle = std::atan2(dy, dx) * 180.0 / std::numbers::pi;
        if (angle < 0) angle += 360.0;
        const int bin = static_cast<int>(std::floor(angle * D / 360.0 + 0.5)) % D;
        direction[bin] += magnitude;
        total_weight += magnitude;
      }
    }
    previous = current;
  }
  std::vector<double> summary(direction);
  if (total_weight > 0) {
    for (double& v : summary) v /= total_weight;
  }
  const double mean = sum / count;
  summary.push_back(mean);
  summary.push_back(std::sqrt(std::max(0.0, sum_sq / count - mean * mean)));
  return summary;
}

}  // namespace onral::extract
