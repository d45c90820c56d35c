// Sound files (extract/signal.h ReadSignal on a .wav: libsndfile, which also takes the other
// formats it knows by their content), then the audio spectrum of what was read.
#include <cstdint>
#include <exception>

#include "extract/audio_spectrum.h"
#include "extract/signal.h"
#include "fuzz/fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path = onral::fuzz::WriteScratchFile("audio.wav", onral::fuzz::AsText(data, size));
  try {
    const auto signal = onral::extract::ReadSignal(path);
    onral::extract::AudioSpectrumOptions options;
    options.window_size = 64;  // small frames keep each run fast on long inputs
    options.hop_size = 32;
    onral::extract::AudioSpectrum(signal, options);
  } catch (const std::exception&) {
  }
  return 0;
}
