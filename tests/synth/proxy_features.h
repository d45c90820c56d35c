#pragma once
// Test-only stand-ins for the extract stage's features (STFT pooled 10 x 10, efforts pooled
// 7 joints x 10 time bins, 8x8x8 RGB histogram) and a leave-one-object-out k-NN, so the
// generator's tests can check that a property is learnable from the behavior that should
// carry it and not from the others.
#include <algorithm>
#include <cmath>
#include <complex>
#include <map>
#include <numbers>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "data/synth/proprioception.h"

namespace onral::synth::testing {

inline void Fft(std::vector<std::complex<double>>& a) {
  const std::size_t n = a.size();
  for (std::size_t i = 1, j = 0; i < n; ++i) {
    std::size_t bit = n >> 1;
    for (; j & bit; bit >>= 1) j ^= bit;
    j ^= bit;
    if (i < j) std::swap(a[i], a[j]);
  }
  for (std::size_t len = 2; len <= n; len <<= 1) {
    const double angle = -2.0 * std::numbers::pi / len;
    const std::complex<double> step(std::cos(angle), std::sin(angle));
    for (std::size_t i = 0; i < n; i += len) {
      std::complex<double> w(1.0);
      for (std::size_t k = 0; k < len / 2; ++k) {
        const auto u = a[i + k], v = a[i + k + len / 2] * w;
        a[i + k] = u + v;
        a[i + k + len / 2] = u - v;
        w *= step;
      }
    }
  }
}

/// Power spectrum of a Hann-windowed frame of length n (power of two) starting at `start`.
inline std::vector<double> PowerSpectrum(const std::vector<float>& x, std::size_t start,
                                         std::size_t n) {
  std::vector<std::complex<double>> a(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double w = 0.5 - 0.5 * std::cos(2.0 * std::numbers::pi * i / (n - 1));
    a[i] = start + i < x.size() ? w * x[start + i] : 0.0;
  }
  Fft(a);
  std::vector<double> power(n / 2);
  for (std::size_t k = 0; k < n / 2; ++k) power[k] = std::norm(a[k]);
  return power;
}

/// Log power pooled into `time_bins` x `frequency_bins` (linear frequency up to Nyquist).
inline std::vector<double> StftBins(const std::vector<float>& x, int time_bins = 10,
                                    int frequency_bins = 10) {
  constexpr std::size_t kFrame = 512, kHop = 256;
  std::vector<double> sum(time_bins * frequency_bins, 0.0), count(time_bins * frequency_bins, 0.0);
  const std::size_t frames = x.size() >= kFrame ? (x.size() - kFrame) / kHop + 1 : 1;
  for (std::size_t f = 0; f < frames; ++f) {
    const std::vector<double> power = PowerSpectrum(x, f * kHop, kFrame);
    const int t = std::min<int>(time_bins - 1, static_cast<int>(f * time_bins / frames));
    for (std::size_t k = 0; k < power.size(); ++k) {
      const int b =
          std::min<int>(frequency_bins - 1, static_cast<int>(k * frequency_bins / power.size()));
      sum[t * frequency_bins + b] += power[k];
      count[t * frequency_bins + b] += 1.0;
    }
  }
  for (std::size_t i = 0; i < sum.size(); ++i)
    sum[i] = std::log(1e-9 + sum[i] / std::max(1.0, count[i]));
  return sum;
}

/// Each column's mean over `time_bins` equal time bins: columns x time_bins values.
inline std::vector<double> SignalBins(const Signal& s, int time_bins = 10) {
  std::vector<double> out;
  const std::size_t rows = s.num_rows();
  for (int c = 0; c < s.columns; ++c) {
    for (int b = 0; b < time_bins; ++b) {
      const std::size_t r0 = rows * b / time_bins,
                        r1 = std::max(r0 + 1, rows * (b + 1) / time_bins);
      double sum = 0.0;
      for (std::size_t r = r0; r < r1 && r < rows; ++r) sum += s.at(r, c);
      out.push_back(sum / (r1 - r0));
    }
  }
  return out;
}

/// Normalised 8x8x8 RGB histogram over PNG frames.
inline std::vector<double> ColorHistogram(const std::vector<std::string>& pngs) {
  std::vector<double> h(512, 0.0);
  double total = 0.0;
  for (const std::string& png : pngs) {
    const cv::Mat image = cv::imdecode(
        cv::Mat(1, static_cast<int>(png.size()), CV_8UC1, const_cast<char*>(png.data())),
        cv::IMREAD_COLOR);
    for (int y = 0; y < image.rows; ++y) {
      for (int x = 0; x < image.cols; ++x) {
        const cv::Vec3b p = image.at<cv::Vec3b>(y, x);
        h[(p[2] / 32) * 64 + (p[1] / 32) * 8 + p[0] / 32] += 1.0;
        total += 1.0;
      }
    }
  }
  for (double& v : h) v /= total;
  return h;
}

struct Example {
  int object = 0;
  std::vector<double> features;
  bool label = false;
};

/// Cohen's kappa of leave-one-object-out k-NN predictions (features z-scored on the training
/// objects when `standardize`).
inline double LeaveOneObjectOutKappa(const std::vector<Example>& examples, bool standardize,
                                     int k = 5) {
  double tp = 0, fp = 0, fn = 0, tn = 0;
  std::map<int, int> objects;
  for (const Example& e : examples) objects[e.object]++;
  const std::size_t d = examples.front().features.size();
  for (const auto& [held_out, unused] : objects) {
    std::vector<double> mean(d, 0.0), sd(d, 1.0);
    if (standardize) {
      std::vector<double> sq(d, 0.0);
      double n = 0;
      for (const Example& e : examples) {
        if (e.object == held_out) continue;
        n += 1;
        for (std::size_t j = 0; j < d; ++j) {
          mean[j] += e.features[j];
          sq[j] += e.features[j] * e.features[j];
        }
      }
      for (std::size_t j = 0; j < d; ++j) {
        mean[j] /= n;
        sd[j] = std::sqrt(std::max(1e-12, sq[j] / n - mean[j] * mean[j]));
      }
    }
    for (const Example& q : examples) {
      if (q.object != held_out) continue;
      std::vector<std::pair<double, bool>> distances;
      for (const Example& e : examples) {
        if (e.object == held_out) continue;
        double dist = 0.0;
        for (std::size_t j = 0; j < d; ++j) {
          const double diff = (q.features[j] - e.features[j]) / sd[j];
          dist += diff * diff;
        }
        distances.emplace_back(dist, e.label);
      }
      std::partial_sort(distances.begin(), distances.begin() + k, distances.end());
      int votes = 0;
      for (int i = 0; i < k; ++i) votes += distances[i].second ? 1 : 0;
      const bool predicted = 2 * votes > k;
      if (predicted && q.label) ++tp;
      if (predicted && !q.label) ++fp;
      if (!predicted && q.label) ++fn;
      if (!predicted && !q.label) ++tn;
    }
  }
  const double n = tp + fp + fn + tn;
  const double observed = (tp + tn) / n;
  const double expected = ((tp + fp) * (tp + fn) + (fn + tn) * (fp + tn)) / (n * n);
  return expected >= 1.0 ? 0.0 : (observed - expected) / (1.0 - expected);
}

}  // namespace onral::synth::testing
