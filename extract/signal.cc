#include "extract/signal.h"

#include <sndfile.h>

#include <cmath>
#include <cstdint>
#include <fstream>
#include <stdexcept>
#include <string>

#include "common/csv.h"

namespace onral::extract {
namespace {

namespace fs = std::filesystem;

// Bytes the RIFF/WAVE header promises for its data chunk, or -1 if not a plain RIFF WAV. Used
// to tell a truncated file from a short one: libsndfile quietly reads what is there.
long long DeclaredWavDataBytes(const fs::path& path, long long* data_offset) {
  std::ifstream in(path, std::ios::binary);
  char riff[12];
  if (!in.read(riff, 12) || std::string(riff, 4) != "RIFF" || std::string(riff + 8, 4) != "WAVE")
    return -1;
  char chunk[8];
  while (in.read(chunk, 8)) {
    const std::uint32_t size =
        static_cast<std::uint8_t>(chunk[4]) | (static_cast<std::uint8_t>(chunk[5]) << 8) |
        (static_cast<std::uint8_t>(chunk[6]) << 16) |
        (static_cast<std::uint32_t>(static_cast<std::uint8_t>(chunk[7])) << 24);
    if (std::string(chunk, 4) == "data") {
      *data_offset = static_cast<long long>(in.tellg());
      return size;
    }
    in.seekg(size + (size & 1), std::ios::cur);
  }
  return -1;
}

std::vector<std::vector<double>> Deinterleave(const std::vector<double>& interleaved,
                                              std::size_t channels) {
  const std::size_t n = interleaved.size() / channels;
  std::vector<std::vector<double>> out(channels, std::vector<double>(n));
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t c = 0; c < channels; ++c) out[c][i] = interleaved[i * channels + c];
  }
  return out;
}

Signal ReadSoundFile(const fs::path& path) {
  SF_INFO info{};
  SNDFILE* file = sf_open(path.c_str(), SFM_READ, &info);
  if (file == nullptr) {
    throw std::runtime_error(path.string() + ": cannot read sound file (" + sf_strerror(nullptr) +
                             ")");
  }
  Signal signal;
  signal.sample_rate = info.samplerate;
  std::vector<double> interleaved(static_cast<std::size_t>(info.frames) * info.channels);
  const sf_count_t read = sf_readf_double(file, interleaved.data(), info.frames);
  sf_close(file);
  if (info.frames <= 0 || read <= 0)
    throw std::runtime_error(path.string() + ": sound file has no samples");
  long long data_offset = 0;
  const long long declared = DeclaredWavDataBytes(path, &data_offset);
  if (declared >= 0 && declared != 0xFFFFFFFFll) {
    const long long present = static_cast<long long>(fs::file_size(path)) - data_offset;
    if (present < declared) {
      throw std::runtime_error(path.string() + ": truncated WAV (header declares " +
                               std::to_string(declared) + " data bytes, file holds " +
                               std::to_string(present) + ")");
    }
  }
  if (read < info.frames) {
    throw std::runtime_error(path.string() + ": truncated (read " + std::to_string(read) + " of " +
                             std::to_string(info.frames) + " frames)");
  }
  interleaved.resize(static_cast<std::size_t>(read) * info.channels);
  for (std::size_t i = 0; i < interleaved.size(); ++i) {
    if (!std::isfinite(interleaved[i])) {
      throw std::runtime_error(path.string() + ": non-finite sample " +
                               std::to_string(i / info.channels));
    }
  }
  signal.channels = Deinterleave(interleaved, info.channels);
  return signal;
}

Signal ReadCsvSignal(const fs::path& path) {
  auto reader = CsvReader::FromFile(path);
  if (!reader.Next()) throw InputError(path.string() + ": empty file (expected header t,c1,...)");
  if (reader.size() < 2 || Trim(reader.field(0)) != "t")
    reader.Fail("expected header 't,c1,...' (time in seconds, then channels)");
  const std::size_t columns = reader.size();
  Signal signal;
  double first_t = 0, last_t = 0;
  std::vector<double> interleaved;
  std::size_t num_samples = 0;
  while (reader.Next()) {
    if (reader.size() != columns) {
      reader.Fail("expected " + std::to_string(columns) + " columns, got " +
                  std::to_string(reader.size()));
    }
    const double t = reader.Number(0, "t");
    for (std::size_t c = 1; c < columns; ++c) {
      const double v = reader.Number(c, "c" + std::to_string(c));
      if (!std::isfinite(v))
        reader.Fail("field c" + std::to_string(c) + " (column " + std::to_string(c + 1) +
                    "): value is not finite");
      interleaved.push_back(v);
    }
    if (!std::isfinite(t)) reader.Fail("field t (column 1): value is not finite");
    if (num_samples > 0 && !(t > last_t)) reader.Fail("field t (column 1): time does not increase");
    if (num_samples == 0) first_t = t;
    last_t = t;
    ++num_samples;
  }
  if (num_samples < 2) throw InputError(path.string() + ": fewer than 2 samples");
  signal.channels = Deinterleave(interleaved, columns - 1);
  signal.sample_rate = static_cast<double>(num_samples - 1) / (last_t - first_t);
  return signal;
}

}  // namespace

Signal ReadSignal(const fs::path& path) {
  if (path.extension() == ".csv") return ReadCsvSignal(path);
  return ReadSoundFile(path);
}

void WriteWav(const fs::path& path, const std::vector<double>& samples, int sample_rate) {
  SF_INFO info{};
  info.samplerate = sample_rate;
  info.channels = 1;
  info.format = SF_FORMAT_WAV | SF_FORMAT_PCM_16;
  SNDFILE* file = sf_open(path.c_str(), SFM_WRITE, &info);
  if (file == nullptr)
    throw std::runtime_error(path.string() + ": cannot write WAV (" + sf_strerror(nullptr) + ")");
  const sf_count_t written =
      sf_writef_double(file, samples.data(), static_cast<sf_count_t>(samples.size()));
  sf_close(file);
  if (written != static_cast<sf_count_t>(samples.size()))
    throw std::runtime_error(path.string() + ": short write");
}

}  // namespace onral::extract
