#include "extract/visual_words.h"

#include <algorithm>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>

namespace onral::extract {
namespace {

float SquaredDistance(const float* a, const float* b, std::size_t n) {
  float d = 0;
  for (std::size_t k = 0; k < n; ++k) {
    const float t = a[k] - b[k];
    d += t * t;
  }
  return d;
}

std::size_t Nearest(const float* row, const DescriptorSet& codebook, float* distance = nullptr) {
  std::size_t best = 0;
  float best_d = std::numeric_limits<float>::max();
  for (std::size_t w = 0; w < codebook.num_rows(); ++w) {
    const float d =
        SquaredDistance(row, codebook.values.data() + w * codebook.width, codebook.width);
    if (d < best_d) {
      best_d = d;
      best = w;
    }
  }
  if (distance != nullptr) *distance = best_d;
  return best;
}

}  // namespace

void CodebookOptions::Validate() const {
  if (num_words < 1) throw std::invalid_argument("CodebookOptions::num_words must be >= 1");
  if (max_iterations < 1)
    throw std::invalid_argument("CodebookOptions::max_iterations must be >= 1");
  if (max_samples < 1) throw std::invalid_argument("CodebookOptions::max_samples must be >= 1");
}

std::vector<double> MeanDescriptor(const DescriptorSet& set) {
  std::vector<double> mean(set.width, 0.0);
  const std::size_t n = set.num_rows();
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t k = 0; k < set.width; ++k) mean[k] += set.values[i * set.width + k];
  }
  if (n > 0) {
    for (double& v : mean) v /= static_cast<double>(n);
  }
  return mean;
}

DescriptorSet FitCodebook(const std::vector<DescriptorSet>& training,
                          const CodebookOptions& options) {
  options.Validate();
  std::size_t width = 0;
  std::vector<const float*> rows;
  for (const auto& set : training) {
    if (set.num_rows() == 0) continue;
    if (width == 0) width = set.width;
    if (set.width != width) throw std::invalid_argument("FitCodebook: descriptor widths differ");
    for (std::size_t i = 0; i < set.num_rows(); ++i) rows.push_back(set.values.data() + i * width);
  }
  if (rows.empty()) throw std::invalid_argument("FitCodebook: no training descriptors");
  std::mt19937_64 rng(options.seed);
  if (rows.size() > options.max_samples) {
    std::shuffle(rows.begin(), rows.end(), rng);
    rows.resize(options.max_samples);
  }
  const std::size_t n = rows.size();
  // k-means++ seeding.
  DescriptorSet codebook;
  codebook.width = width;
  std::vector<float> nearest(n, std::numeric_limits<float>::max());
  std::size_t pick = std::uniform_int_distribution<std::size_t>(0, n - 1)(rng);
  for (int w = 0; w < options.num_words; ++w) {
    codebook.values.insert(codebook.values.end(), rows[pick], rows[pick] + width);
    const float* centre = codebook.values.data() + w * width;
    double total = 0;
    for (std::size_t i = 0; i < n; ++i) {
      nearest[i] = std::min(nearest[i], SquaredDistance(rows[i], centre, width));
      total += nearest[i];
    }
    if (w + 1 == options.num_words) break;
    if (total <= 0) {
      throw std::invalid_argument("FitCodebook: only " + std::to_string(w + 1) +
                                  " distinct descriptors for " + std::to_string(options.num_words) +
                                  " words");
    }
    double target = std::uniform_real_distribution<double>(0, total)(rng);
    pick = n - 1;
    for (std::size_t i = 0; i < n; ++i) {
      target -= nearest[i];
      if (target < 0) {
        pick = i;
        break;
      }
    }
  }
  // Lloyd iterations; an empty cluster keeps its word.
  const std::size_t k = codebook.num_rows();
  std::vector<std::size_t> assignment(n, k);
  for (int iteration = 0; iteration < options.max_iterations; ++iteration) {
    bool changed = false;
    for (std::size_t i = 0; i < n; ++i) {
      const std::size_t w = Nearest(rows[i], codebook);
      if (w != assignment[i]) changed = true;
      assignment[i] = w;
    }
    if (!changed) break;
    std::vector<double> sums(k * width, 0.0);
    std::vector<std::size_t> counts(k, 0);
    for (std::size_t i = 0; i < n; ++i) {
      ++counts[assignment[i]];
      for (std::size_t d = 0; d < width; ++d) sums[assignment[i] * width + d] += rows[i][d];
    }
    for (std::size_t w = 0; w < k; ++w) {
      if (counts[w] == 0) continue;
      for (std::size_t d = 0; d < width; ++d) {
        codebook.values[w * width + d] = static_cast<float>(sums[w * width + d] / counts[w]);
      }
    }
  }
  return codebook;
}

std::vector<double> BagOfWords(const DescriptorSet& set, const DescriptorSet& codebook) {
  std::vector<double> histogram(codebook.num_rows(), 0.0);
  const std::size_t n = set.num_rows();
  if (n == 0) return histogram;
  if (set.width != codebook.width)
    throw std::invalid_argument("BagOfWords: descriptor width differs from the codebook's");
  for (std::size_t i = 0; i < n; ++i)
    histogram[Nearest(set.values.data() + i * set.width, codebook)] += 1.0;
  for (double& v : histogram) v /= static_cast<double>(n);
  return histogram;
}

}  // namespace onral::extract
