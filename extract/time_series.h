#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace onral::extract {

/// A multichannel time series from a CSV `t,c1..cC` (haptics: joint efforts; fingers: positions).
struct TimeSeries {
  std::vector<std::string> channels;  // header names after t
  std::vector<double> times;          // seconds, increasing
  std::vector<double> values;         // num_samples() x channels.size(), row-major
  std::size_t num_samples() const { return times.size(); }
  double at(std::size_t sample, std::size_t channel) const {
    return values[sample * channels.size() + channel];
  }
};

/// @param expected_channels required channel count (0 = any).
/// @throws onral::InputError naming file, line and field: header, column count, numbers,
/// non-finite values, time not increasing, no rows.
TimeSeries ReadTimeSeries(const std::filesystem::path& path, int expected_channels = 0);

/// Haptics: each channel's mean over `time_bins` equal spans of [t_first, t_last]; a span
/// without samples takes the linear interpolation at its centre. Channel-major:
/// f[j * time_bins + b] (default 7 joints x 10 bins = 70).
std::vector<double> TemporalBins(const TimeSeries& series, int time_bins = 10);

/// Fingers: kFinal = each finger's final position (the grip on the object; 6 fingers -> 6
/// values, CY101's grasp_fingers width); kFull = per finger initial, final and minimum
/// position, finger-major.
enum class FingerSummaryKind { kFinal, kFull };
std::vector<double> FingerSummary(const TimeSeries& series,
                                  FingerSummaryKind kind = FingerSummaryKind::kFinal);

}  // namespace onral::extract
