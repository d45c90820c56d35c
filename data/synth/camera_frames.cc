#include "data/synth/camera_frames.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

namespace onral::synth {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr int kShift = 4;  // sub-pixel bits for OpenCV drawing
constexpr double kSubPixel = 1 << kShift;

struct Lighting {
  double gain = 1.0;
  double tint[3] = {1.0, 1.0, 1.0};  // B, G, R
  double direction = 0.0;            // light from the left (<0) or right (>0)
};

// OpenCV stores B, G, R: convert an RGB albedo (0..1) under lighting to a pixel value.
cv::Scalar Shade(const std::array<double, 3>& rgb, double shade, const Lighting& light,
                 bool color) {
  if (!color) {
    const double v = std::clamp(255.0 * rgb[0] * shade * light.gain, 0.0, 255.0);
    return cv::Scalar(v, v, v);
  }
  cv::Scalar s;
  for (int c = 0; c < 3; ++c) {
    s[c] = std::clamp(255.0 * rgb[2 - c] * shade * light.gain * light.tint[c], 0.0, 255.0);
  }
  return s;
}

cv::Point ToPixel(double x, double y) {
  return cv::Point(static_cast<int>(std::lround(x * kSubPixel)),
                   static_cast<int>(std::lround(y * kSubPixel)));
}

// Object-frame point (u across, v up, meters) to pixels: tilt about the bottom center, then
// place the bottom center at (cx, cy).
struct Placement {
  double cx, cy, scale, tilt;
  cv::Point operator()(double u, double v) const {
    const double c = std::cos(tilt), s = std::sin(tilt);
    const double x = u * c - v * s, y = u * s + v * c;
    return ToPixel(cx + x * scale, cy - y * scale);
  }
};

void FillQuad(cv::Mat& image, const Placement& p, double u0, double v0, double u1, double v1,
              const cv::Scalar& color) {
  const cv::Point points[4] = {p(u0, v0), p(u1, v0), p(u1, v1), p(u0, v1)};
  cv::fillConvexPoly(image, points, 4, color, cv::LINE_AA, kShift);
}

void DrawObject(cv::Mat& image, const ObjectProperties& o, const MotionSample& s,
                const Lighting& light, bool color, double scale, double table_y) {
  const std::array<double, 3> albedo =
      color ? o.rgb : std::array<double, 3>{o.gray_albedo, o.gray_albedo, o.gray_albedo};
  const double width = o.size_m * (1.0 + 0.5 * s.squash);
  const double height = o.height_m * (1.0 - s.squash);
  const double cx = image.cols / 2.0 + s.object_x * scale;
  const double cy = table_y - s.object_z * scale;
  const Placement place{cx, cy, scale, o.shape == Shape::kSphere ? 0.0 : s.object_tilt};
  const double side = 0.5 + 0.5 * light.direction;  // which half is lit

  // Shadow on the table, smaller and fainter the higher the object is.
  const double shadow_scale = 1.0 / (1.0 + 4.0 * s.object_z);
  cv::ellipse(image, ToPixel(cx + 0.15 * light.direction * scale * o.size_m * -1.0, table_y + 1.0),
              cv::Size(static_cast<int>(0.55 * width * scale * shadow_scale * kSubPixel),
                       static_cast<int>(0.12 * width * scale * shadow_scale * kSubPixel)),
              0.0, 0.0, 360.0, Shade({0.25, 0.25, 0.25}, 1.0, light, false), cv::FILLED,
              cv::LINE_AA, kShift);

  const double r = width / 2.0;
  switch (o.shape) {
    case Shape::kSphere: {
      // Radial shading: nested discs shifted toward the light.
      constexpr int kRings = 5;
      for (int k = 0; k < kRings; ++k) {
        const double f = 1.0 - k / static_cast<double>(kRings);
        const double shade = 0.6 + 0.4 * k / (kRings - 1.0);
        const double offset = (1.0 - f) * r * 0.5 * light.direction;
        const cv::Point center = place(offset, height / 2.0 + (1.0 - f) * r * 0.3);
        cv::circle(image, center, static_cast<int>(f * r * scale * kSubPixel),
                   Shade(albedo, shade, light, color), cv::FILLED, cv::LINE_AA, kShift);
      }
      // The label band turns with the ball (rolling).
      const double angle = s.object_tilt + 2.0 * kPi * o.texture_phase;
      const double c = std::cos(angle), sn = std::sin(angle);
      const cv::Point a = place(-r * 0.9 * c, height / 2.0 - r * 0.9 * sn);
      const cv::Point b = place(r * 0.9 * c, height / 2.0 + r * 0.9 * sn);
      cv::line(image, a, b, Shade(albedo, 0.45, light, color),
               std::max(1, static_cast<int>(0.12 * width * scale)), cv::LINE_AA, kShift);
      break;
    }
    case Shape::kCylinder:
    case Shape::kBox: {
      const bool cylinder = o.shape == Shape::kCylinder;
      constexpr int kBands = 6;
      for (int k = 0; k < kBands; ++k) {
        const double u0 = -r + 2.0 * r * k / kBands, u1 = -r + 2.0 * r * (k + 1) / kBands;
        double shade;
        if (cylinder) {
          const double normal = (u0 + u1) / (2.0 * r);  // -1 .. 1 across the face
          shade = 0.65 + 0.35 * std::clamp(1.0 - std::abs(normal - (side - 0.5)), 0.0, 1.0);
        } else {
          shade = 0.75 + 0.15 * light.direction * ((u0 + u1) / (2.0 * r));
        }
        FillQuad(image, place, u0, 0.0, u1 + 0.001, height, Shade(albedo, shade, light, color));
      }
      // Top face.
      if (cylinder) {
        cv::ellipse(image, place(0.0, height),
                    cv::Size(static_cast<int>(r * scale * kSubPixel),
                             static_cast<int>(0.25 * r * scale * kSubPixel)),
                    place.tilt * -180.0 / kPi, 0.0, 360.0, Shade(albedo, 1.05, light, color),
                    cv::FILLED, cv::LINE_AA, kShift);
      } else {
        FillQuad(image, place, -r, height, r, height + 0.2 * r, Shade(albedo, 1.1, light, color));
      }
      // Label stripe.
      const double v0 = height * (0.2 + 0.5 * o.texture_phase);
      FillQuad(image, place, -r, v0, r, v0 + 0.12 * height, Shade(albedo, 0.5, light, color));
      break;
    }
  }
}

void DrawFingers(cv::Mat& image, const ObjectProperties& o, const MotionSample& s, double scale,
                 double table_y, const Lighting& light) {
  if (!s.in_view) return;
  const cv::Scalar dark = Shade({0.15, 0.15, 0.15}, 1.0, light, false);
  const double cx = image.cols / 2.0;
  const double finger = 0.015 * scale;
  auto rect = [&](double x0, double y0, double x1, double y1) {
    const cv::Point points[4] = {ToPixel(x0, y0), ToPixel(x1, y0), ToPixel(x1, y1),
                                 ToPixel(x0, y1)};
    cv::fillConvexPoly(image, points, 4, dark, cv::LINE_AA, kShift);
  };
  const double hx = cx + s.hand_x * scale;
  const double hy = table_y - s.hand_z * scale;
  switch (s.held || s.grip_command > 0.0 ? 0 : 1) {
    case 0: {  // two fingers around the object at the grasp height
      const double half = (0.07 - (0.07 - o.size_m / 2.0) * std::min(1.0, s.grip_command)) * scale;
      rect(hx - half - finger, hy - 0.05 * scale, hx - half, hy + 0.01 * scale);
      rect(hx + half, hy - 0.05 * scale, hx + half + finger, hy + 0.01 * scale);
      rect(hx - half - finger, hy - 0.07 * scale, hx + half + finger, hy - 0.05 * scale);
      break;
    }
    default: {  // one finger reaching from above (tap, press) or the side (push, poke)
      if (s.hand_x < -o.size_m / 2.0 - 0.001 || std::abs(s.hand_x) > o.size_m) {
        rect(hx - 0.06 * scale, hy - finger / 2.0, hx, hy + finger / 2.0);
      } else {
        rect(hx - finger / 2.0, hy - 0.08 * scale, hx + finger / 2.0, hy);
      }
      break;
    }
  }
}

// Wall and table with a gradient across the light direction.
cv::Mat EmptyScene(const CameraOptions& options, const Lighting& light, bool color,
                   double table_y) {
  cv::Mat image(options.height, options.width, CV_8UC3);
  const int table_row = static_cast<int>(table_y);
  for (int y = 0; y < options.height; ++y) {
    cv::Vec3b* row = image.ptr<cv::Vec3b>(y);
    // Wall and table gray levels sit mid-bin of an 8-level histogram, so lighting changes
    // move the object's colors rather than the whole background between bins.
    const double base = y < table_row ? 0.565 : 0.44;
    for (int x = 0; x < options.width; ++x) {
      const double across = (x / static_cast<double>(options.width) - 0.5) * light.direction;
      const cv::Scalar v = Shade({base, base, base * 0.97}, 1.0 + 0.1 * across, light, color);
      row[x] =
          cv::Vec3b(static_cast<uchar>(v[0]), static_cast<uchar>(v[1]), static_cast<uchar>(v[2]));
    }
  }
  return image;
}

std::string EncodePng(const cv::Mat& image, bool color, int compression) {
  cv::Mat out = image;
  if (!color) cv::extractChannel(image, out, 0);
  std::vector<uchar> buffer;
  if (!cv::imencode(".png", out, buffer, {cv::IMWRITE_PNG_COMPRESSION, compression})) {
    throw std::runtime_error("OpenCV: cannot encode a PNG frame");
  }
  return std::string(buffer.begin(), buffer.end());
}

// Table line of the look close-up and of the workspace camera.
double TableRow(const CameraOptions& options, bool look) {
  return (look ? 0.85 : 0.8) * options.height;
}

}  // namespace

std::vector<std::string> RenderFrames(const Motion& motion, const ObjectProperties& o,
                                      Random& random, const CameraOptions& options, bool color) {
  if (options.width < 16 || options.height < 16) {
    throw std::invalid_argument("CameraOptions: frames must be at least 16x16 pixels");
  }
  Lighting light;
  light.gain = random.Uniform(0.92, 1.08);
  for (double& t : light.tint) t = 1.0 + random.Normal(0.0, 0.02);
  light.direction = random.Uniform(-0.6, 0.6);
  // Look fixates the object and zooms until it fills about two thirds of the frame (its
  // metric size is in the point cloud); the manipulation camera sees the whole workspace.
  const bool look = motion.behavior == Behavior::kLook;
  const double scale =
      look ? std::min(0.75 * options.height / o.height_m, 0.7 * options.width / o.size_m)
           : options.width / 0.75;  // pixels per meter
  const double table_y = TableRow(options, look);
  const int count = look ? options.look_frames : options.frames;
  std::vector<std::string> frames;
  for (int k = 0; k < count; ++k) {
    const double t = (k + 0.5) / count * motion.duration_s;
    const MotionSample s = motion.At(t);
    Lighting frame_light = light;
    frame_light.gain *= 1.0 + random.Normal(0.0, 0.01);  // flicker
    cv::Mat image = EmptyScene(options, frame_light, color, table_y);
    DrawObject(image, o, s, frame_light, color, scale, table_y);
    if (!color) DrawFingers(image, o, s, scale, table_y, frame_light);
    frames.push_back(EncodePng(image, color, options.png_compression));
  }
  return frames;
}

std::string RenderBackground(const CameraOptions& options, bool look) {
  if (options.width < 16 || options.height < 16) {
    throw std::invalid_argument("CameraOptions: frames must be at least 16x16 pixels");
  }
  const Lighting neutral;  // gain 1, no tint, light from the front
  return EncodePng(EmptyScene(options, neutral, look, TableRow(options, look)), look,
                   options.png_compression);
}

}  // namespace onral::synth
