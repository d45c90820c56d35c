#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace onral::extract {

/// A set of descriptors of equal width, row-major (e.g. all SURF descriptors of one trial).
struct DescriptorSet {
  std::size_t width = 0;
  std::vector<float> values;  // num_rows() x width
  std::size_t num_rows() const { return width == 0 ? 0 : values.size() / width; }
};

/// Mean of the rows (zeros when there are none): SURF's default per-trial vector.
std::vector<double> MeanDescriptor(const DescriptorSet& set);

/// Options of FitCodebook(): k-means++ seeding then Lloyd iterations, all from `seed`.
struct CodebookOptions {
  int num_words = 50;
  int max_iterations = 30;
  std::size_t max_samples = 20000;  // rows drawn (seeded) from the training descriptors
  std::uint64_t seed = 1;
  /// @throws std::invalid_argument naming the field.
  void Validate() const;
};

/// Fits a visual-word codebook (num_words x width rows, so feature widths stay fixed).
/// @throws std::invalid_argument if `training` has fewer distinct rows than num_words.
DescriptorSet FitCodebook(const std::vector<DescriptorSet>& training,
                          const CodebookOptions& options = {});

/// Normalised histogram (sums to 1; zeros if `set` is empty) of each row's nearest word.
std::vector<double> BagOfWords(const DescriptorSet& set, const DescriptorSet& codebook);

}  // namespace onral::extract
