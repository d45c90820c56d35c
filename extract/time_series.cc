#include "extract/time_series.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "common/csv.h"

namespace onral::extract {

TimeSeries ReadTimeSeries(const std::filesystem::path& path, int expected_channels) {
  auto reader = CsvReader::FromFile(path);
  if (!reader.Next()) throw InputError(path.string() + ": empty file (expected header t,c1,...)");
  if (reader.size() < 2 || Trim(reader.field(0)) != "t")
    reader.Fail("expected header 't,c1,...' (time in seconds first)");
  TimeSeries series;
  for (std::size_t c = 1; c < reader.size(); ++c)
    series.channels.emplace_back(Trim(reader.field(c)));
  const std::size_t columns = reader.size();
  if (expected_channels > 0 &&
      series.channels.size() != static_cast<std::size_t>(expected_channels)) {
    reader.Fail("expected " + std::to_string(expected_channels) + " channels after t, header has " +
                std::to_string(series.channels.size()));
  }
  while (reader.Next()) {
    if (reader.size() != columns) {
      reader.Fail("expected " + std::to_string(columns) + " columns, got " +
                  std::to_string(reader.size()));
    }
    const double t = reader.Number(0, "t");
    if (!std::isfinite(t)) reader.Fail("field t (column 1): value is not finite");
    if (!series.times.empty() && !(t > series.times.back()))
      reader.Fail("field t (column 1): time does not increase");
    series.times.push_back(t);
    for (std::size_t c = 1; c < columns; ++c) {
      const std::string name = series.channels[c - 1];
      const double v = reader.Number(c, name);
      if (!std::isfinite(v)) {
        reader.Fail("field " + name + " (column " + std::to_string(c + 1) +
                    "): value is not finite");
      }
      series.values.push_back(v);
    }
  }
  if (series.times.empty()) throw InputError(path.string() + ": no samples after the header");
  return series;
}

std::vector<double> TemporalBins(const TimeSeries& series, int time_bins) {
  if (time_bins < 1) throw std::invalid_argument("TemporalBins: time_bins must be >= 1");
  const std::size_t J = series.channels.size(), n = series.num_samples();
  std::vector<double> out(J * time_bins, 0.0);
  if (n == 0) return out;
  // Times near +-DBL_MAX: t_last - t_first, or the span times the bin count, overflows (and
  // inf / inf would be a NaN bin index). The times are then scaled by a power of two, which
  // is exact and leaves every bin as it was; otherwise scale is 1.
  const double scale = std::isfinite((series.times.back() - series.times.front()) * time_bins)
                           ? 1.0
                           : std::ldexp(1.0, -(std::ilogb(time_bins) + 3));
  auto time = [&](std::size_t i) { return series.times[i] * scale; };
  const double t0 = time(0), t1 = time(n - 1);
  const double span = std::max(t1 - t0, 1e-12 * scale);
  std::vector<int> counts(time_bins, 0);
  for (std::size_t i = 0; i < n; ++i) {
    const int b = std::min(time_bins - 1, static_cast<int>((time(i) - t0) / span * time_bins));
    ++counts[b];
    for (std::size_t j = 0; j < J; ++j) out[j * time_bins + b] += series.at(i, j);
  }
  for (int b = 0; b < time_bins; ++b) {
    if (counts[b] > 0) {
      for (std::size_t j = 0; j < J; ++j) out[j * time_bins + b] /= counts[b];
      continue;
    }
    // Interpolate at the span's centre between the samples around it.
    const double centre = t0 + (b + 0.5) * span / time_bins;
    const auto upper = std::upper_bound(series.times.begin(), series.times.end(), centre / scale);
    const std::size_t hi = std::min<std::size_t>(n - 1, upper - series.times.begin());
    const std::size_t lo = hi == 0 ? 0 : hi - 1;
    const double dt = time(hi) - time(lo);
    const double a = dt > 0 ? (centre - time(lo)) / dt : 0.0;
    for (std::size_t j = 0; j < J; ++j) {
      out[j * time_bins + b] = (1 - a) * series.at(lo, j) + a * series.at(hi, j);
    }
  }
  return out;
}

std::vector<double> FingerSummary(const TimeSeries& series, FingerSummaryKind kind) {
  std::vector<double> out;
  const std::size_t n = series.num_samples();
  for (std::size_t j = 0; j < series.channels.size(); ++j) {
    double lowest = series.at(0, j);
    for (std::size_t i = 1; i < n; ++i) lowest = std::min(lowest, series.at(i, j));
    if (kind == FingerSummaryKind::kFinal) {
      out.push_back(series.at(n - 1, j));
      continue;
    }
    out.push_back(series.at(0, j));
    out.push_back(series.at(n - 1, j));
    out.push_back(lowest);
  }
  return out;
}

}  // namespace onral::extract
