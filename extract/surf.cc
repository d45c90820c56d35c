#include "extract/surf.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <opencv2/core.hpp>
#include <stdexcept>
#include <string>

#include "common/check.h"

// The Hessian row kernel is the hot loop: let GCC emit an AVX2 clone chosen at run time
// (as OpenCV dispatches its own SIMD), with the SSE2 baseline as fallback.
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__)
#define ONRAL_SURF_MULTIVERSION __attribute__((target_clones("avx2", "default")))
#else
#define ONRAL_SURF_MULTIVERSION
#endif

namespace onral::extract {

void SurfOptions::Validate() const {
  auto fail = [](const std::string& what) { throw std::invalid_argument("SurfOptions::" + what); };
  if (!(hessian_threshold >= 0)) fail("hessian_threshold must be >= 0");
  if (num_octaves < 1 || num_octaves > 8) fail("num_octaves must be in [1, 8]");
  if (num_intervals < 1 || num_intervals > 8) fail("num_intervals must be in [1, 8]");
  if (max_keypoints < 0) fail("max_keypoints must be >= 0");
  if (num_threads < 0) fail("num_threads must be >= 0");
}

namespace {

constexpr int kBaseSize = 9;       // smallest box filter (sigma 1.2)
constexpr int kSizeIncrement = 6;  // per interval in the first octave
constexpr int kPatch = 20;         // descriptor window: 20 s
constexpr float kDescriptorSigma = 3.3f;
constexpr float kOrientationSigma = 2.5f;
constexpr int kOrientationRadius = 6;

// Integral image, one row and column larger than the image. Unsigned so that box sums are
// exact by modular arithmetic even when the total would overflow.
struct Integral {
  int width = 0, height = 0, stride = 0;
  std::vector<std::uint32_t> sum;
  const std::uint32_t* row(int y) const {
    return sum.data() + static_cast<std::size_t>(y) * stride;
  }
  // Sum over pixels [x0, x1) x [y0, y1).
  std::int32_t Box(int x0, int y0, int x1, int y1) const {
    const std::uint32_t* a = row(y0);
    const std::uint32_t* b = row(y1);
    return static_cast<std::int32_t>(b[x1] - b[x0] - a[x1] + a[x0]);
  }
};

Integral ComputeIntegral(const Image& gray) {
  Integral integral;
  integral.width = gray.width;
  integral.height = gray.height;
  integral.stride = gray.width + 1;
  integral.sum.assign(static_cast<std::size_t>(gray.height + 1) * integral.stride, 0);
  for (int y = 0; y < gray.height; ++y) {
    const std::uint8_t* src = gray.pixels.data() + static_cast<std::size_t>(y) * gray.width;
    const std::uint32_t* above = integral.row(y);
    std::uint32_t* out = integral.sum.data() + static_cast<std::size_t>(y + 1) * integral.stride;
    std::uint32_t row_sum = 0;
    for (int x = 0; x < gray.width; ++x) {
      row_sum += src[x];
      out[x + 1] = above[x + 1] + row_sum;
    }
  }
  return integral;
}

// Box-filter approximation of the Gaussian second derivatives at one filter size, with the
// lobe geometry and area normalisation of OpenCV's SURF (so thresholds carry over).
struct Pattern {
  int size = 0;
  int third = 0;                       // lobe length L/3
  int a2 = 0, a7 = 0;                  // lobe extent across: [a2, a7)
  int b1 = 0, b4 = 0, b5 = 0, b8 = 0;  // Dxy quadrant bounds
  float w_xx = 0, w_xy[4] = {0, 0, 0, 0};
};

Pattern MakePattern(int size) {
  Pattern p;
  const float ratio = static_cast<float>(size) / kBaseSize;
  auto r = [&](int v) { return static_cast<int>(std::lrint(ratio * v)); };
  p.size = size;
  p.third = size / 3;
  p.a2 = r(2);
  p.a7 = r(7);
  p.b1 = r(1);
  p.b4 = r(4);
  p.b5 = r(5);
  p.b8 = r(8);
  p.w_xx = 1.0f / static_cast<float>(p.third * (p.a7 - p.a2));
  p.w_xy[0] = 1.0f / static_cast<float>((p.b4 - p.b1) * (p.b4 - p.b1));
  p.w_xy[1] = 1.0f / static_cast<float>((p.b8 - p.b5) * (p.b4 - p.b1));
  p.w_xy[2] = 1.0f / static_cast<float>((p.b4 - p.b1) * (p.b8 - p.b5));
  p.w_xy[3] = 1.0f / static_cast<float>((p.b8 - p.b5) * (p.b8 - p.b5));
  return p;
}

// det(H) for `count` filter positions along one row: box top-left corners at
// (x0 + j * step, y0). Written as plain contiguous loads so the step-1 case vectorises.
ONRAL_SURF_MULTIVERSION
void HessianRow(const std::uint32_t* sum, int stride, int x0, int y0, int count, int step,
                const Pattern& p, float* out) {
  const int L = p.size, t = p.third;
  auto rp = [&](int dy) { return sum + static_cast<std::size_t>(y0 + dy) * stride + x0; };
  const std::uint32_t* __restrict xa = rp(p.a2);
  const std::uint32_t* __restrict xb = rp(p.a7);
  const std::uint32_t* __restrict y_0 = rp(0);
  const std::uint32_t* __restrict y_1 = rp(t);
  const std::uint32_t* __restrict y_2 = rp(2 * t);
  const std::uint32_t* __restrict y_3 = rp(L);
  const std::uint32_t* __restrict q1 = rp(p.b1);
  const std::uint32_t* __restrict q4 = rp(p.b4);
  const std::uint32_t* __restrict q5 = rp(p.b5);
  const std::uint32_t* __restrict q8 = rp(p.b8);
  const int a2 = p.a2, a7 = p.a7, b1 = p.b1, b4 = p.b4, b5 = p.b5, b8 = p.b8;
  const float w = p.w_xx, w0 = p.w_xy[0], w1 = p.w_xy[1], w2 = p.w_xy[2], w3 = p.w_xy[3];
  auto kernel = [&](int i) {
    // Dxx: whole 3-lobe box minus 3x the middle lobe; Dyy the same transposed.
    const std::int32_t xx_all = static_cast<std::int32_t>(xb[i + L] - xb[i] - xa[i + L] + xa[i]);
    const std::int32_t xx_mid =
        static_cast<std::int32_t>(xb[i + 2 * t] - xb[i + t] - xa[i + 2 * t] + xa[i + t]);
    const std::int32_t yy_all =
        static_cast<std::int32_t>(y_3[i + a7] - y_3[i + a2] - y_0[i + a7] + y_0[i + a2]);
    const std::int32_t yy_mid =
        static_cast<std::int32_t>(y_2[i + a7] - y_2[i + a2] - y_1[i + a7] + y_1[i + a2]);
    const std::int32_t s0 =
        static_cast<std::int32_t>(q4[i + b4] - q4[i + b1] - q1[i + b4] + q1[i + b1]);
    const std::int32_t s1 =
        static_cast<std::int32_t>(q4[i + b8] - q4[i + b5] - q1[i + b8] + q1[i + b5]);
    const std::int32_t s2 =
        static_cast<std::int32_t>(q8[i + b4] - q8[i + b1] - q5[i + b4] + q5[i + b1]);
    const std::int32_t s3 =
        static_cast<std::int32_t>(q8[i + b8] - q8[i + b5] - q5[i + b8] + q5[i + b5]);
    const float dxx = w * static_cast<float>(xx_all - 3 * xx_mid);
    const float dyy = w * static_cast<float>(yy_all - 3 * yy_mid);
    const float dxy = w0 * static_cast<float>(s0) - w1 * static_cast<float>(s1) -
                      w2 * static_cast<float>(s2) + w3 * static_cast<float>(s3);
    return dxx * dyy - 0.81f * dxy * dxy;
  };
  if (step == 1) {
    for (int j = 0; j < count; ++j) out[j] = kernel(j);
  } else {
    for (int j = 0; j < count; ++j) out[j] = kernel(j * step);
  }
}

// Trace of the approximated Hessian at one position (sign = Laplacian).
float HessianTrace(const Integral& in, int x0, int y0, const Pattern& p) {
  const int L = p.size, t = p.third;
  const float dxx =
      p.w_xx * static_cast<float>(in.Box(x0, y0 + p.a2, x0 + L, y0 + p.a7) -
                                  3 * in.Box(x0 + t, y0 + p.a2, x0 + 2 * t, y0 + p.a7));
  const float dyy =
      p.w_xx * static_cast<float>(in.Box(x0 + p.a2, y0, x0 + p.a7, y0 + L) -
                                  3 * in.Box(x0 + p.a2, y0 + t, x0 + p.a7, y0 + 2 * t));
  return dxx + dyy;
}

// One scale of one octave: det(H) on the octave's grid. Grid cell (r, c) is the filter whose
// box starts at ((c - margin) * step, (r - margin) * step), centred near (c * step, r * step).
struct Layer {
  Pattern pattern;
  int step = 1, margin = 0, rows = 0, cols = 0;
  int first = 0, last_row = -1, last_col = -1;  // valid cells: [first, last]
  std::vector<float> det;
  float at(int r, int c) const { return det[static_cast<std::size_t>(r) * cols + c]; }
};

template <typename Body>
void ParallelFor(int count, int num_threads, const Body& body) {
  if (count <= 0) return;
  if (num_threads == 1 || count == 1) {
    body(0, count);
    return;
  }
  cv::parallel_for_(cv::Range(0, count),
                    [&](const cv::Range& range) { body(range.start, range.end); });
}

void ComputeLayer(const Integral& in, Layer& layer, int num_threads) {
  const int L = layer.pattern.size, step = layer.step;
  layer.det.assign(static_cast<std::size_t>(layer.rows) * layer.cols, 0.0f);
  layer.first = layer.margin;
  layer.last_row = (in.height - L) / step + layer.margin;
  layer.last_col = (in.width - L) / step + layer.margin;
  if (in.height < L || in.width < L) {
    layer.last_row = layer.last_col = -1;
    return;
  }
  const int count = layer.last_col - layer.first + 1;
  ParallelFor(layer.last_row - layer.first + 1, num_threads, [&](int begin, int end) {
    for (int k = begin; k < end; ++k) {
      const int r = layer.first + k;
      HessianRow(in.sum.data(), in.stride, 0, (r - layer.margin) * step, count, step, layer.pattern,
                 layer.det.data() + static_cast<std::size_t>(r) * layer.cols + layer.first);
    }
  });
}

// Solves A x = b for a 3x3 system by Cramer's rule; false if singular.
bool Solve3(const float A[3][3], const float b[3], float x[3]) {
  const double det = A[0][0] * (A[1][1] * A[2][2] - A[1][2] * A[2][1]) -
                     A[0][1] * (A[1][0] * A[2][2] - A[1][2] * A[2][0]) +
                     A[0][2] * (A[1][0] * A[2][1] - A[1][1] * A[2][0]);
  if (std::abs(det) < 1e-20) return false;
  for (int k = 0; k < 3; ++k) {
    float M[3][3];
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) M[i][j] = (j == k) ? b[i] : A[i][j];
    }
    const double dk = M[0][0] * (M[1][1] * M[2][2] - M[1][2] * M[2][1]) -
                      M[0][1] * (M[1][0] * M[2][2] - M[1][2] * M[2][0]) +
                      M[0][2] * (M[1][0] * M[2][1] - M[1][1] * M[2][0]);
    x[k] = static_cast<float>(dk / det);
  }
  return true;
}

// Maxima of det(H) in 3x3x3 neighbourhoods, refined by fitting a 3D quadratic.
void FindMaxima(const Integral& in, const Layer& below, const Layer& mid, const Layer& above,
                int octave, float threshold, std::vector<SurfKeypoint>& out) {
  if (above.last_row < 0) return;
  const int r0 = above.first + 1, r1 = above.last_row - 1;
  const int c0 = above.first + 1, c1 = above.last_col - 1;
  const int step = mid.step;
  for (int r = r0; r <= r1; ++r) {
    const float* row = mid.det.data() + static_cast<std::size_t>(r) * mid.cols;
    for (int c = c0; c <= c1; ++c) {
      const float v = row[c];
      if (!(v > threshold)) continue;
      bool is_max = true;
      for (int dr = -1; dr <= 1 && is_max; ++dr) {
        for (int dc = -1; dc <= 1; ++dc) {
          if (below.at(r + dr, c + dc) >= v || above.at(r + dr, c + dc) >= v ||
              ((dr != 0 || dc != 0) && mid.at(r + dr, c + dc) >= v)) {
            is_max = false;
            break;
          }
        }
      }
      if (!is_max) continue;
      auto n = [&](const Layer& l, int dr, int dc) { return l.at(r + dr, c + dc); };
      const float b[3] = {-(n(mid, 0, 1) - n(mid, 0, -1)) / 2, -(n(mid, 1, 0) - n(mid, -1, 0)) / 2,
                          -(n(above, 0, 0) - n(below, 0, 0)) / 2};
      const float A[3][3] = {
          {n(mid, 0, -1) - 2 * v + n(mid, 0, 1),
           (n(mid, 1, 1) - n(mid, 1, -1) - n(mid, -1, 1) + n(mid, -1, -1)) / 4,
           (n(above, 0, 1) - n(above, 0, -1) - n(below, 0, 1) + n(below, 0, -1)) / 4},
          {0, n(mid, -1, 0) - 2 * v + n(mid, 1, 0),
           (n(above, 1, 0) - n(above, -1, 0) - n(below, 1, 0) + n(below, -1, 0)) / 4},
          {0, 0, n(below, 0, 0) - 2 * v + n(above, 0, 0)}};
      float Af[3][3];
      for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) Af[i][j] = (j >= i) ? A[i][j] : A[j][i];
      }
      float x[3];
      if (!Solve3(Af, b, x)) continue;
      if (!(std::abs(x[0]) <= 1 && std::abs(x[1]) <= 1 && std::abs(x[2]) <= 1)) continue;
      const Pattern& p = mid.pattern;
      const int bx = (c - mid.margin) * step, by = (r - mid.margin) * step;
      SurfKeypoint kp;
      kp.x = static_cast<float>(bx) + (p.size - 1) * 0.5f + x[0] * step;
      kp.y = static_cast<float>(by) + (p.size - 1) * 0.5f + x[1] * step;
      kp.size = static_cast<float>(p.size) + x[2] * static_cast<float>(p.size - below.pattern.size);
      kp.response = v;
      kp.octave = octave;
      const float trace = HessianTrace(in, bx, by, p);
      kp.laplacian = (trace > 0) - (trace < 0);
      out.push_back(kp);
    }
  }
}

// atan2 in degrees [0, 360), about 0.3 degree accurate (cf. cv::fastAtan2).
float FastAtan2Degrees(float y, float x) {
  const float ax = std::abs(x), ay = std::abs(y);
  float a;
  if (ax >= ay) {
    const float c = ay / (ax + 1e-10f), c2 = c * c;
    a = (((-2.5397f * c2 + 8.9140f) * c2 - 18.6674f) * c2 + 57.2836f) * c;  // minimax fit
  } else {
    const float c = ax / (ay + 1e-10f), c2 = c * c;
    a = 90.0f - (((-2.5397f * c2 + 8.9140f) * c2 - 18.6674f) * c2 + 57.2836f) * c;
  }
  if (x < 0) a = 180.0f - a;
  if (y < 0) a = 360.0f - a;
  return a >= 360.0f ? a - 360.0f : a;
}

struct OrientationSample {
  int i, j;
  float weight;
};

std::vector<OrientationSample> MakeOrientationSamples() {
  std::vector<OrientationSample> samples;
  for (int i = -kOrientationRadius; i <= kOrientationRadius; ++i) {
    for (int j = -kOrientationRadius; j <= kOrientationRadius; ++j) {
      if (i * i + j * j > kOrientationRadius * kOrientationRadius) continue;
      samples.push_back(
          {i, j, std::exp(-(i * i + j * j) / (2 * kOrientationSigma * kOrientationSigma))});
    }
  }
  return samples;
}

// Dominant orientation: Gaussian-weighted Haar responses (side 4 s) at radius 6 s, summed in
// a sliding pi/3 window over 5-degree bins; the window with the longest vector wins.
float Orientation(const Integral& in, const SurfKeypoint& kp,
                  const std::vector<OrientationSample>& samples) {
  const float s = kp.size * 1.2f / 9.0f;
  const int wav = std::max(2, 2 * static_cast<int>(std::lrint(2 * s)));
  const int half = wav / 2;
  if (in.width < wav || in.height < wav) return 0;
  constexpr int kBins = 72;
  float bin_x[kBins] = {}, bin_y[kBins] = {};
  for (const auto& sample : samples) {
    const int x = static_cast<int>(std::lrint(kp.x + sample.j * s - (wav - 1) * 0.5f));
    const int y = static_cast<int>(std::lrint(kp.y + sample.i * s - (wav - 1) * 0.5f));
    if (x < 0 || y < 0 || x + wav > in.width || y + wav > in.height) continue;
    const std::uint32_t* top = in.row(y);
    const std::uint32_t* middle = in.row(y + half);
    const std::uint32_t* bottom = in.row(y + wav);
    const auto left =
        static_cast<std::int32_t>(bottom[x + half] - bottom[x] - top[x + half] + top[x]);
    const auto right = static_cast<std::int32_t>(bottom[x + wav] - bottom[x + half] - top[x + wav] +
                                                 top[x + half]);
    const auto upper =
        static_cast<std::int32_t>(middle[x + wav] - middle[x] - top[x + wav] + top[x]);
    const auto lower =
        static_cast<std::int32_t>(bottom[x + wav] - bottom[x] - middle[x + wav] + middle[x]);
    const float vx = sample.weight * static_cast<float>(right - left);
    const float vy = sample.weight * static_cast<float>(lower - upper);
    if (vx == 0 && vy == 0) continue;
    const int bin = static_cast<int>(FastAtan2Degrees(vy, vx) / 5.0f + 0.5f) % kBins;
    bin_x[bin] += vx;
    bin_y[bin] += vy;
  }
  float best = -1, best_x = 0, best_y = 0;
  for (int k = 0; k < kBins; ++k) {
    // Window of 60 degrees: 11 full bins and half of the two at its edges.
    float sx = 0.5f * (bin_x[(k + kBins - 6) % kBins] + bin_x[(k + 6) % kBins]);
    float sy = 0.5f * (bin_y[(k + kBins - 6) % kBins] + bin_y[(k + 6) % kBins]);
    for (int d = -5; d <= 5; ++d) {
      sx += bin_x[(k + kBins + d) % kBins];
      sy += bin_y[(k + kBins + d) % kBins];
    }
    const float m = sx * sx + sy * sy;
    if (m > best) {
      best = m;
      best_x = sx;
      best_y = sy;
    }
  }
  if (best <= 0) return 0;
  float angle = std::atan2(best_y, best_x) * static_cast<float>(180.0 / std::numbers::pi);
  if (angle < 0) angle += 360.0f;
  return angle >= 360.0f ? 0.0f : angle;
}

// Descriptor: a (kPatch+1)^2 grid of samples spaced s along the keypoint's axes, each the mean
// over an s x s box (integral image, so the cost does not grow with scale; bilinear at the
// finest scale), gradients between neighbouring samples (Haar of side 2 s), Gaussian
// weighted, summed over 4x4 subregions.
void Describe(const Image& gray, const Integral& in, const SurfKeypoint& kp, bool extended,
              const std::array<float, kPatch * kPatch>& weights, float* out) {
  constexpr int N = kPatch + 1;
  float patch[N][N];
  const float s = kp.size * 1.2f / 9.0f;
  const float theta = kp.angle * static_cast<float>(std::numbers::pi / 180.0);
  const float cs = std::cos(theta) * s, sn = std::sin(theta) * s;
  const int box = std::max(1, static_cast<int>(std::lrint(s)));
  const int W = in.width, H = in.height;
  for (int v = 0; v < N; ++v) {
    for (int u = 0; u < N; ++u) {
      const float du = static_cast<float>(u - kPatch / 2), dv = static_cast<float>(v - kPatch / 2);
      const float x = kp.x + du * cs - dv * sn;
      const float y = kp.y + du * sn + dv * cs;
      if (box == 1) {
        const float fx = std::clamp(x, 0.0f, static_cast<float>(W - 1));
        const float fy = std::clamp(y, 0.0f, static_cast<float>(H - 1));
        const int x0 = std::min(static_cast<int>(fx), W - 2 < 0 ? 0 : W - 2);
        const int y0 = std::min(static_cast<int>(fy), H - 2 < 0 ? 0 : H - 2);
        const int x1 = std::min(x0 + 1, W - 1), y1 = std::min(y0 + 1, H - 1);
        const float ax = fx - x0, ay = fy - y0;
        const std::uint8_t* r0 = gray.pixels.data() + static_cast<std::size_t>(y0) * W;
        const std::uint8_t* r1 = gray.pixels.data() + static_cast<std::size_t>(y1) * W;
        patch[v][u] =
            (1 - ay) * ((1 - ax) * r0[x0] + ax * r0[x1]) + ay * ((1 - ax) * r1[x0] + ax * r1[x1]);
      } else {
        const int bw = std::min(box, W), bh = std::min(box, H);
        const int x0 = std::clamp(static_cast<int>(std::lrint(x - (bw - 1) * 0.5f)), 0, W - bw);
        const int y0 = std::clamp(static_cast<int>(std::lrint(y - (bh - 1) * 0.5f)), 0, H - bh);
        patch[v][u] =
            static_cast<float>(in.Box(x0, y0, x0 + bw, y0 + bh)) / static_cast<float>(bw * bh);
      }
    }
  }
  const int dims = extended ? 128 : 64;
  std::fill(out, out + dims, 0.0f);
  for (int v = 0; v < kPatch; ++v) {
    for (int u = 0; u < kPatch; ++u) {
      const float w = weights[v * kPatch + u];
      const float dx = w * (patch[v][u + 1] - patch[v][u] + patch[v + 1][u + 1] - patch[v + 1][u]);
      const float dy = w * (patch[v + 1][u] - patch[v][u] + patch[v + 1][u + 1] - patch[v][u + 1]);
      const int region = (v / 5) * 4 + (u / 5);
      if (extended) {
        float* vec = out + region * 8;
        if (dy >= 0) {
          vec[0] += dx;
          vec[1] += std::abs(dx);
        } else {
          vec[2] += dx;
          vec[3] += std::abs(dx);
        }
        if (dx >= 0) {
          vec[4] += dy;
          vec[5] += std::abs(dy);
        } else {
          vec[6] += dy;
          vec[7] += std::abs(dy);
        }
      } else {
        float* vec = out + region * 4;
        vec[0] += dx;
        vec[1] += dy;
        vec[2] += std::abs(dx);
        vec[3] += std::abs(dy);
      }
    }
  }
  double norm = 0;
  for (int k = 0; k < dims; ++k) norm += static_cast<double>(out[k]) * out[k];
  const float scale = norm > 0 ? static_cast<float>(1.0 / std::sqrt(norm)) : 0.0f;
  for (int k = 0; k < dims; ++k) out[k] *= scale;
}

}  // namespace

SurfFeatures DetectAndDescribeSurf(const Image& image, const SurfOptions& options,
                                   const Image* mask) {
  options.Validate();
  if (mask != nullptr &&
      (mask->width != image.width || mask->height != image.height || mask->channels != 1)) {
    throw std::invalid_argument(
        "DetectAndDescribeSurf: mask must be a gray image of the image's size");
  }
  SurfFeatures result;
  result.descriptor_size = options.extended ? 128 : 64;
  if (image.empty()) return result;
  const Image gray = ToGray(image);
  const Integral integral = ComputeIntegral(gray);

  // All layers: octave o, scale l in [0, num_intervals + 1], size (9 + 6 l) * 2^o, step 2^o.
  const int per_octave = options.num_intervals + 2;
  std::vector<Layer> layers(static_cast<std::size_t>(options.num_octaves) * per_octave);
  for (int o = 0; o < options.num_octaves; ++o) {
    for (int l = 0; l < per_octave; ++l) {
      Layer& layer = layers[o * per_octave + l];
      layer.pattern = MakePattern((kBaseSize + kSizeIncrement * l) << o);
      layer.step = 1 << o;
      layer.margin = (layer.pattern.size / 2) / layer.step;
      layer.rows = std::max(1, gray.height >> o);
      layer.cols = std::max(1, gray.width >> o);
    }
  }
  for (Layer& layer : layers) ComputeLayer(integral, layer, options.num_threads);

  const float threshold = static_cast<float>(options.hessian_threshold);
  std::vector<std::vector<SurfKeypoint>> found(static_cast<std::size_t>(options.num_octaves) *
                                               options.num_intervals);
  ParallelFor(static_cast<int>(found.size()), options.num_threads, [&](int begin, int end) {
    for (int k = begin; k < end; ++k) {
      const int o = k / options.num_intervals, l = 1 + k % options.num_intervals;
      const Layer* base = &layers[o * per_octave];
      FindMaxima(integral, base[l - 1], base[l], base[l + 1], o, threshold, found[k]);
    }
  });
  for (auto& list : found) {
    for (const SurfKeypoint& kp : list) {
      if (mask != nullptr) {
        const int x = std::clamp(static_cast<int>(std::lrint(kp.x)), 0, image.width - 1);
        const int y = std::clamp(static_cast<int>(std::lrint(kp.y)), 0, image.height - 1);
        if (mask->at(x, y) == 0) continue;
      }
      result.keypoints.push_back(kp);
    }
  }
  std::stable_sort(
      result.keypoints.begin(), result.keypoints.end(),
      [](const SurfKeypoint& a, const SurfKeypoint& b) { return a.response > b.response; });
  if (options.max_keypoints > 0 &&
      result.keypoints.size() > static_cast<std::size_t>(options.max_keypoints)) {
    result.keypoints.resize(options.max_keypoints);
  }

  static const std::vector<OrientationSample> samples = MakeOrientationSamples();
  std::array<float, kPatch * kPatch> weights;
  for (int v = 0; v < kPatch; ++v) {
    for (int u = 0; u < kPatch; ++u) {
      const float dv = v - (kPatch - 1) * 0.5f, du = u - (kPatch - 1) * 0.5f;
      weights[v * kPatch + u] =
          std::exp(-(du * du + dv * dv) / (2 * kDescriptorSigma * kDescriptorSigma));
    }
  }
  const std::size_t dims = result.descriptor_size;
  result.descriptors.assign(result.keypoints.size() * dims, 0.0f);
  ParallelFor(static_cast<int>(result.keypoints.size()), options.num_threads,
              [&](int begin, int end) {
                for (int k = begin; k < end; ++k) {
                  SurfKeypoint& kp = result.keypoints[k];
                  kp.angle = options.upright ? 0.0f : Orientation(integral, kp, samples);
                  Describe(gray, integral, kp, options.extended, weights,
                           result.descriptors.data() + k * dims);
                }
              });
  return result;
}

}  // namespace onral::extract
