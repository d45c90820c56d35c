#pragma once

#include <vector>

#include "extract/signal.h"

namespace onral::extract {

/// Options of AudioSpectrum(): STFT with a Hann window, log magnitude pooled into a grid.
struct AudioSpectrumOptions {
  int window_size = 1024;  // samples per STFT frame (shrunk to a power of two for short signals)
  int hop_size = 512;
  int time_bins = 10;
  int frequency_bins = 10;
  /// @throws std::invalid_argument naming the field.
  void Validate() const;
};

/// time_bins x frequency_bins values, time-major (f[t * F + k]). Cell (t, k) is
/// ln(mean |X| + 1e-6), the mean over the STFT frames of time bin t (frames split evenly) and
/// the FFT bins of frequency band k (band k spans [k, k+1) * (sample_rate / 2) / F); |X| is
/// normalised by the window's sum, so a unit-amplitude sine has |X| = 0.5 at its bin. Pooling
/// magnitudes before the log keeps a narrow tone visible in a wide band. Each channel has its
/// mean removed (an accelerometer's gravity) and its own STFT; their magnitudes are averaged,
/// so no vibration axis cancels another.
/// @throws std::runtime_error if the signal has fewer than 16 samples.
std::vector<double> AudioSpectrum(const Signal& signal, const AudioSpectrumOptions& options = {});

}  // namespace onral::extract
