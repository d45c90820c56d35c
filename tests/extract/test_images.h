#pragma once

// Images the extract tests draw themselves (no dataset needed).
#include <cmath>
#include <cstdint>
#include <random>

#include "extract/image.h"

namespace onral::extract::testing {

/// Gray image, dark background with a bright disk (anti-aliased by 4x4 supersampling).
inline Image Disk(int width, int height, double cx, double cy, double radius, int inside = 230,
                  int outside = 20) {
  Image image(width, height, 1);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      int hits = 0;
      for (int sy = 0; sy < 4; ++sy) {
        for (int sx = 0; sx < 4; ++sx) {
          const double dx = x - cx + (sx - 1.5) / 4, dy = y - cy + (sy - 1.5) / 4;
          hits += dx * dx + dy * dy <= radius * radius;
        }
      }
      image.at(x, y) = static_cast<std::uint8_t>(outside + (inside - outside) * hits / 16);
    }
  }
  return image;
}

/// RGB texture: random smooth blobs of random colours, seeded.
inline Image Texture(int width, int height, std::uint64_t seed, int num_blobs = 120,
                     double max_radius = 18) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> ux(0, width), uy(0, height),
      ur(std::min(3.0, max_radius / 2), max_radius), uc(0, 255);
  std::vector<double> acc(static_cast<std::size_t>(width) * height * 3, 100.0);
  for (int b = 0; b < num_blobs; ++b) {
    const double cx = ux(rng), cy = uy(rng), r = ur(rng);
    const double color[3] = {uc(rng) - 128, uc(rng) - 128, uc(rng) - 128};
    for (int y = std::max(0, static_cast<int>(cy - 3 * r));
         y < std::min(height, static_cast<int>(cy + 3 * r)); ++y) {
      for (int x = std::max(0, static_cast<int>(cx - 3 * r));
           x < std::min(width, static_cast<int>(cx + 3 * r)); ++x) {
        const double w = std::exp(-((x - cx) * (x - cx) + (y - cy) * (y - cy)) / (2 * r * r));
        for (int c = 0; c < 3; ++c)
          acc[(static_cast<std::size_t>(y) * width + x) * 3 + c] += w * color[c];
      }
    }
  }
  Image image(width, height, 3);
  for (std::size_t i = 0; i < acc.size(); ++i)
    image.pixels[i] = static_cast<std::uint8_t>(std::clamp(acc[i], 0.0, 255.0));
  return image;
}

}  // namespace onral::extract::testing
