// Time series CSV `t,c1..cC` (extract/time_series.h ReadTimeSeries: haptic efforts, finger
// positions), then the features made from it: temporal bins and the finger summaries.
#include <cstdint>
#include <exception>

#include "extract/time_series.h"
#include "fuzz/fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path = onral::fuzz::WriteScratchFile("haptics.csv", onral::fuzz::AsText(data, size));
  try {
    const auto series = onral::extract::ReadTimeSeries(path);
    onral::extract::TemporalBins(series, 10);
    onral::extract::FingerSummary(series, onral::extract::FingerSummaryKind::kFinal);
    onral::extract::FingerSummary(series, onral::extract::FingerSummaryKind::kFull);
  } catch (const std::exception&) {
  }
  return 0;
}
