#include "extract/trial_cache.h"

#include <chrono>
#include <cstdio>
#include <sstream>

#include "common/atomic_file.h"
#include "common/csv.h"
#include "common/format.h"

namespace onral::extract {
namespace {

namespace fs = std::filesystem;

std::uint64_t Fnv1a(const std::string& text) {
  std::uint64_t hash = 1469598103934665603ull;
  for (unsigned char c : text) {
    hash ^= c;
    hash *= 1099511628211ull;
  }
  return hash;
}

}  // namespace

std::string Fingerprint(const std::vector<fs::path>& inputs, const std::string& extractor) {
  std::ostringstream text;
  text << extractor << '\n';
  for (const auto& path : inputs) {
    std::error_code error;
    const auto size = fs::file_size(path, error);
    const auto mtime = fs::last_write_time(path, error);
    text << path.filename().string() << ':' << (error ? 0 : size) << ':'
         << mtime.time_since_epoch().count() << '\n';
  }
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(Fnv1a(text.str())));
  return hex;
}

std::optional<CachedTrial> LoadCachedTrial(const fs::path& path, const std::string& fingerprint) {
  if (!fs::is_regular_file(path)) return std::nullopt;
  try {
    auto reader = CsvReader::FromFile(path);
    if (!reader.Next() || reader.size() != 2 || reader.field(0) != "fingerprint" ||
        reader.field(1) != fingerprint) {
      return std::nullopt;
    }
    if (!reader.Next() || reader.size() < 1) return std::nullopt;
    CachedTrial trial;
    if (reader.field(0) == "values") {
      for (std::size_t i = 1; i < reader.size(); ++i)
        trial.values.push_back(reader.Number(i, "value"));
      return trial;
    }
    if (reader.field(0) != "descriptors" || reader.size() != 3) return std::nullopt;
    const long rows = reader.Integer(1, "rows");
    trial.descriptors.width = static_cast<std::size_t>(reader.Integer(2, "width"));
    trial.has_descriptors = true;
    for (long r = 0; r < rows; ++r) {
      if (!reader.Next() || reader.size() != trial.descriptors.width) return std::nullopt;
      for (std::size_t i = 0; i < reader.size(); ++i) {
        trial.descriptors.values.push_back(static_cast<float>(reader.Number(i, "descriptor")));
      }
    }
    return trial;
  } catch (const std::exception&) {
    return std::nullopt;  // a damaged cache entry is recomputed
  }
}

void StoreCachedTrial(const fs::path& path, const std::string& fingerprint,
                      const CachedTrial& trial) {
  AtomicFileWriter writer(path);
  auto& out = writer.stream();
  out << "fingerprint," << fingerprint << '\n';
  if (trial.has_descriptors) {
    const auto& d = trial.descriptors;
    out << "descriptors," << d.num_rows() << ',' << d.width << '\n';
    for (std::size_t r = 0; r < d.num_rows(); ++r) {
      for (std::size_t k = 0; k < d.width; ++k) {
        char text[32];
        std::snprintf(text, sizeof text, "%.9g", d.values[r * d.width + k]);  // exact for float
        out << (k ? "," : "") << text;
      }
      out << '\n';
    }
  } else {
    out << "values";
    for (double v : trial.values) out << ',' << FormatDouble(v);
    out << '\n';
  }
  writer.Commit();
}

}  // namespace onral::extract
