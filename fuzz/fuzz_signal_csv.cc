// Signal CSV `t,c1..cC` (extract/signal.h ReadSignal on a .csv: the haptic and vibration
// recordings), then the audio spectrum of what was read.
#include <cstdint>
#include <exception>

#include "extract/audio_spectrum.h"
#include "extract/signal.h"
#include "fuzz/fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path = onral::fuzz::WriteScratchFile("vibration.csv", onral::fuzz::AsText(data, size));
  try {
    const auto signal = onral::extract::ReadSignal(path);
    onral::extract::AudioSpectrumOptions options;
    options.window_size = 64;
    options.hop_size = 32;
    onral::extract::AudioSpectrum(signal, options);
  } catch (const std::exception&) {
  }
  return 0;
}
