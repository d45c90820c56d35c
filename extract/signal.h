#pragma once

#include <filesystem>
#include <vector>

namespace onral::extract {

/// A sampled signal, one vector per channel (all of one length).
struct Signal {
  double sample_rate = 0;                     // Hz
  std::vector<std::vector<double>> channels;  // channels[c][i]
  std::size_t num_samples() const { return channels.empty() ? 0 : channels[0].size(); }
};

/// Reads a WAV (or any libsndfile format) or a CSV `t,c1..cC` (t in seconds, increasing,
/// evenly spaced; the rate is taken from the t column).
/// @throws std::runtime_error naming the file (and line for CSV): unreadable, truncated,
/// empty, wrong column count, non-finite values.
Signal ReadSignal(const std::filesystem::path& path);

/// Writes a mono 16-bit PCM WAV (values in [-1, 1]); for tests and fixtures.
void WriteWav(const std::filesystem::path& path, const std::vector<double>& samples,
              int sample_rate);

}  // namespace onral::extract
