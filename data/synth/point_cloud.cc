#include "data/synth/point_cloud.h"

#include <cmath>
#include <cstdio>
#include <numbers>

namespace onral::synth {
namespace {

constexpr double kPi = std::numbers::pi;

// The camera looks from -y and above: a surface point is visible when its normal has a
// component toward the camera (-y) or up (+z).
bool Visible(double nx, double ny, double nz) { return -0.8 * ny + 0.6 * nz > 0.05; }

}  // namespace

std::vector<std::array<float, 3>> SampleVisibleSurface(const ObjectProperties& o, Random& random,
                                                       int num_points, double noise_m) {
  std::vector<std::array<float, 3>> points;
  points.reserve(num_points);
  const double r = o.size_m / 2.0;
  const double h = o.height_m;
  int attempts = 0;
  while (static_cast<int>(points.size()) < num_points && attempts < 100 * num_points) {
    ++attempts;
    double x = 0, y = 0, z = 0, nx = 0, ny = 0, nz = 0;
    switch (o.shape) {
      case Shape::kSphere: {
        const double cz = 2.0 * random.Uniform() - 1.0;
        const double phi = 2.0 * kPi * random.Uniform();
        const double s = std::sqrt(1.0 - cz * cz);
        nx = s * std::cos(phi);
        ny = s * std::sin(phi);
        nz = cz;
        x = r * nx;
        y = r * ny;
        z = r + r * nz;
        break;
      }
      case Shape::kCylinder: {
        const double side = 2.0 * kPi * r * h, cap = kPi * r * r;
        if (random.Uniform() * (side + cap) < side) {
          const double phi = 2.0 * kPi * random.Uniform();
          nx = std::cos(phi);
          ny = std::sin(phi);
          x = r * nx;
          y = r * ny;
          z = h * random.Uniform();
        } else {
          const double rho = r * std::sqrt(random.Uniform());
          const double phi = 2.0 * kPi * random.Uniform();
          x = rho * std::cos(phi);
          y = rho * std::sin(phi);
          z = h;
          nz = 1.0;
        }
        break;
      }
      case Shape::kBox: {
        const double side = 2.0 * r * h, top = 4.0 * r * r;
        const double pick = random.Uniform() * (4.0 * side + top);
        const double a = 2.0 * random.Uniform() - 1.0, b = random.Uniform();
        if (pick < top) {
          x = r * a;
          y = r * (2.0 * random.Uniform() - 1.0);
          z = h;
          nz = 1.0;
        } else {
          const int face = static_cast<int>((pick - top) / side);
          z = h * b;
          switch (face) {
            case 0:
              x = r * a;
              y = -r;
              ny = -1.0;
              break;
            case 1:
              x = r * a;
              y = r;
              ny = 1.0;
              break;
            case 2:
              x = -r;
              y = r * a;
              nx = -1.0;
              break;
            default:
              x = r;
              y = r * a;
              nx = 1.0;
              break;
          }
        }
        break;
      }
    }
    if (!Visible(nx, ny, nz)) continue;
    // Depth noise along the viewing ray (mostly y).
    const double noise = random.Normal(0.0, noise_m);
    points.push_back({static_cast<float>(x + 0.1 * noise), static_cast<float>(y + noise),
                      static_cast<float>(z + 0.3 * noise)});
  }
  return points;
}

std::string FormatPcd(const std::vector<std::array<float, 3>>& points) {
  std::string out;
  out += "# .PCD v0.7 - Point Cloud Data file format\n";
  out += "VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n";
  out += "WIDTH " + std::to_string(points.size()) + "\nHEIGHT 1\n";
  out += "VIEWPOINT 0 -0.6 0.45 1 0 0 0\n";  // the depth camera, in front and above
  out += "POINTS " + std::to_string(points.size()) + "\nDATA ascii\n";
  char buffer[96];
  for (const auto& p : points) {
    std::snprintf(buffer, sizeof buffer, "%.5f %.5f %.5f\n", p[0], p[1], p[2]);
    out += buffer;
  }
  return out;
}

}  // namespace onral::synth
