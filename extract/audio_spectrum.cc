#include "extract/audio_spectrum.h"

#include <fftw3.h>

#include <algorithm>
#include <cmath>
#include <mutex>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

namespace onral::extract {

namespace {
std::mutex& PlannerMutex() {
  static std::mutex mutex;
  return mutex;
}
}  // namespace

void AudioSpectrumOptions::Validate() const {
  auto fail = [](const char* what) {
    throw std::invalid_argument(std::string("AudioSpectrumOptions::") + what);
  };
  if (window_size < 16) fail("window_size must be >= 16");
  if (hop_size < 1) fail("hop_size must be >= 1");
  if (time_bins < 1) fail("time_bins must be >= 1");
  if (frequency_bins < 1) fail("frequency_bins must be >= 1");
}

std::vector<double> AudioSpectrum(const Signal& signal, const AudioSpectrumOptions& options) {
  options.Validate();
  const int n = static_cast<int>(signal.num_samples());
  if (n < 16)
    throw std::runtime_error("audio spectrum: signal has " + std::to_string(n) +
                             " samples, need >= 16");
  int window = options.window_size;
  int hop = options.hop_size;
  while (window > n) {
    window /= 2;
    hop = std::max(1, hop / 2);
  }
  const int num_frames = 1 + (n - window) / hop;
  const int half = window / 2 + 1;
  const int T = options.time_bins, F = options.frequency_bins;

  std::vector<double> hann(window);
  double window_sum = 0;
  for (int i = 0; i < window; ++i) {
    hann[i] = 0.5 - 0.5 * std::cos(2 * std::numbers::pi * i / window);  // periodic Hann
    window_sum += hann[i];
  }
  double* in = fftw_alloc_real(window);
  fftw_complex* out = fftw_alloc_complex(half);
  fftw_plan plan;
  {
    std::lock_guard<std::mutex> lock(PlannerMutex());  // FFTW's planner is not thread-safe
    plan = fftw_plan_dft_r2c_1d(window, in, out, FFTW_ESTIMATE);
  }
  std::vector<int> band(half);
  std::vector<int> band_size(F, 0);
  for (int k = 0; k < half; ++k) {
    band[k] = std::min(
        F - 1, static_cast<int>(static_cast<long long>(k) * F / (half - 1 > 0 ? half - 1 : 1)));
    ++band_size[band[k]];
  }
  std::vector<double> grid(static_cast<std::size_t>(T) * F, 0.0);
  std::vector<int> frames_in_bin(T, 0);
  std::vector<double> frame_bands(F);
  const double num_channels = static_cast<double>(signal.channels.size());
  std::vector<double> means;
  for (const auto& channel : signal.channels) {
    if (channel.size() != static_cast<std::size_t>(n))
      throw std::invalid_argument("audio spectrum: channels differ in length");
    double sum = 0;
    for (double v : channel) sum += v;
    means.push_back(sum / n);
  }
  for (int f = 0; f < num_frames; ++f) {
    std::fill(frame_bands.begin(), frame_bands.end(), 0.0);
    for (std::size_t c = 0; c < signal.channels.size(); ++c) {
      const double* x = signal.channels[c].data() + static_cast<std::size_t>(f) * hop;
      for (int i = 0; i < window; ++i) in[i] = (x[i] - means[c]) * hann[i];
      fftw_execute(plan);
      for (int k = 0; k < half; ++k) {
        frame_bands[band[k]] += std::hypot(out[k][0], out[k][1]) / (window_sum * num_channels);
      }
    }
    // Time bin of this frame (frames split evenly over the bins).
    const int t = std::min(T - 1, static_cast<int>(static_cast<long long>(f) * T / num_frames));
    ++frames_in_bin[t];
    for (int k = 0; k < F; ++k)
      grid[t * F + k] += band_size[k] > 0 ? frame_bands[k] / band_size[k] : 0.0;
  }
  {
    std::lock_guard<std::mutex> lock(PlannerMutex());
    fftw_destroy_plan(plan);
    fftw_free(in);
    fftw_free(out);
  }
  for (int t = 0; t < T; ++t) {
    if (frames_in_bin[t] > 0) {
      for (int k = 0; k < F; ++k)
        grid[t * F + k] = std::log(grid[t * F + k] / frames_in_bin[t] + 1e-6);
    }
  }
  // Fewer frames than time bins: fill empty bins from the nearest earlier filled one.
  for (int t = 0; t < T; ++t) {
    if (frames_in_bin[t] > 0) continue;
    int source = t;
    while (source >= 0 && frames_in_bin[source] == 0) --source;
    if (source < 0) {
      source = t;
      while (frames_in_bin[source] == 0) ++source;
    }
    std::copy_n(grid.begin() + source * F, F, grid.begin() + t * F);
  }
  return grid;
}

}  // namespace onral::extract
