// The only unit that includes PCL (its headers compile slowly).
#include "extract/fpfh_shape.h"

#include <pcl/console/print.h>
#include <pcl/features/fpfh.h>
#include <pcl/features/normal_3d.h>
#include <pcl/io/lzf.h>
#include <pcl/io/pcd_io.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numeric>
#include <optional>
#include <random>
#include <stdexcept>
#include <string>

#include "common/atomic_file.h"

namespace onral::extract {

void FpfhShapeOptions::Validate() const {
  auto fail = [](const char* what) {
    throw std::invalid_argument(std::string("FpfhShapeOptions::") + what);
  };
  if (normal_neighbors < 3) fail("normal_neighbors must be >= 3");
  if (feature_neighbors < 3) fail("feature_neighbors must be >= 3");
  if (max_points < 0) fail("max_points must be >= 0");
}

std::vector<double> FpfhShape(const std::vector<std::array<float, 3>>& points,
                              const FpfhShapeOptions& options) {
  options.Validate();
  std::vector<std::size_t> keep;
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (std::isfinite(points[i][0]) && std::isfinite(points[i][1]) && std::isfinite(points[i][2]))
      keep.push_back(i);
  }
  if (keep.size() < static_cast<std::size_t>(options.feature_neighbors) + 1) {
    throw std::runtime_error("shape: cloud has " + std::to_string(keep.size()) +
                             " finite points, need at least " +
                             std::to_string(options.feature_neighbors + 1));
  }
  if (options.max_points > 0 && keep.size() > static_cast<std::size_t>(options.max_points)) {
    std::mt19937_64 rng(options.seed);
    std::shuffle(keep.begin(), keep.end(), rng);
    keep.resize(options.max_points);
    std::sort(keep.begin(), keep.end());
  }
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>);
  cloud->reserve(keep.size());
  for (std::size_t i : keep)
    cloud->push_back(pcl::PointXYZ(points[i][0], points[i][1], points[i][2]));

  pcl::search::KdTree<pcl::PointXYZ>::Ptr tree(new pcl::search::KdTree<pcl::PointXYZ>);
  pcl::PointCloud<pcl::Normal>::Ptr normals(new pcl::PointCloud<pcl::Normal>);
  pcl::NormalEstimation<pcl::PointXYZ, pcl::Normal> normal_estimation;
  normal_estimation.setInputCloud(cloud);
  normal_estimation.setSearchMethod(tree);
  normal_estimation.setKSearch(options.normal_neighbors);
  normal_estimation.compute(*normals);

  pcl::PointCloud<pcl::FPFHSignature33> features;
  pcl::FPFHEstimation<pcl::PointXYZ, pcl::Normal, pcl::FPFHSignature33> fpfh;
  fpfh.setInputCloud(cloud);
  fpfh.setInputNormals(normals);
  fpfh.setSearchMethod(tree);
  fpfh.setKSearch(options.feature_neighbors);
  fpfh.compute(features);

  std::vector<double> pooled(33, 0.0);
  long used = 0;
  for (const auto& signature : features) {
    bool finite = true;
    for (float v : signature.histogram) finite = finite && std::isfinite(v);
    if (!finite) continue;  // a point whose normal could not be estimated
    for (int k = 0; k < 33; ++k) pooled[k] += signature.histogram[k];
    ++used;
  }
  if (used == 0) throw std::runtime_error("shape: no point has a finite FPFH (degenerate cloud)");
  for (int part = 0; part < 3; ++part) {
    const double total =
        std::accumulate(pooled.begin() + part * 11, pooled.begin() + part * 11 + 11, 0.0);
    for (int k = 0; k < 11; ++k)
      pooled[part * 11 + k] = total > 0 ? pooled[part * 11 + k] / total : 0.0;
  }
  return pooled;
}

namespace {

// One field of a PCD header (FIELDS, SIZE, TYPE, COUNT).
struct PcdField {
  std::string name;
  int size = 4;
  char type = 'F';
  int count = 1;
  std::size_t offset = 0;  // bytes into a binary point
};

std::vector<std::string> Words(const std::string& line) {
  std::vector<std::string> words;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t' || line[i] == '\r')) ++i;
    std::size_t j = i;
    while (j < line.size() && line[j] != ' ' && line[j] != '\t' && line[j] != '\r') ++j;
    if (j > i) words.push_back(line.substr(i, j - i));
    i = j;
  }
  return words;
}

// A whole non-negative decimal number below `limit`, or nullopt.
std::optional<std::uint64_t> Count(const std::string& word, std::uint64_t limit) {
  if (word.empty() || word.size() > 19) return std::nullopt;
  std::uint64_t value = 0;
  for (char c : word) {
    if (c < '0' || c > '9') return std::nullopt;
    value = value * 10 + static_cast<std::uint64_t>(c - '0');
  }
  if (value >= limit) return std::nullopt;
  return value;
}

float ReadBinaryFloat(const char* bytes, int size) {
  if (size == 8) {
    double value;
    std::memcpy(&value, bytes, 8);
    return static_cast<float>(value);
  }
  float value;
  std::memcpy(&value, bytes, 4);
  return value;
}

// A PCD file's bytes, read line by line; its errors name the file and the line.
struct PcdFile {
  std::string name;
  std::string bytes;
  std::size_t pos = 0;  // where the next line starts
  int line_number = 0;  // of the last line read

  bool AtEnd() const { return pos >= bytes.size(); }
  std::string NextLine() {
    std::size_t end = bytes.find('\n', pos);
    if (end == std::string::npos) end = bytes.size();
    std::string line = bytes.substr(pos, end - pos);
    pos = std::min(end + 1, bytes.size());
    ++line_number;
    return line;
  }
  std::runtime_error Fail(int line, const std::string& what) const {
    return std::runtime_error(name + ":" + std::to_string(line) + ": " + what);
  }
};

// The header's keyword lines (PCD v0.5-0.7) as declared, each checked against the others.
struct PcdHeader {
  std::vector<PcdField> fields;
  bool have_size = false, have_type = false;  // COUNT is optional (1 each)
  std::uint64_t width = 0, height = 1;
  std::optional<std::uint64_t> points_declared;
  int points_line = 0;
  std::string data_kind;  // ascii, binary or binary_compressed
  int data_line = 0;
};

// What the data hold according to the header: the point layout and the number of points.
struct PcdLayout {
  std::size_t step = 0;               // bytes of a binary point
  std::size_t values_per_point = 0;   // values of an ascii line
  PcdField xyz[3];                    // the fields x, y and z, with their offsets
  std::size_t column[3] = {0, 0, 0};  // index of x, y, z among an ascii line's values
  std::uint64_t num_points = 0;
};

constexpr std::uint64_t kMaxPoints = std::uint64_t{1} << 32;

// A SIZE, TYPE or COUNT line (`words`, keyword first): one entry per field of FIELDS.
void ReadFieldAttribute(const std::vector<std::string>& words, const PcdFile& file,
                        PcdHeader& header) {
  const int line_number = file.line_number;
  const std::string& key = words[0];
  const std::size_t n = words.size() - 1;
  std::vector<PcdField>& fields = header.fields;
  if (fields.empty()) throw file.Fail(line_number, key + " before FIELDS");
  if (n != fields.size()) {
    throw file.Fail(line_number, key + " has " + std::to_string(n) + " entries, FIELDS has " +
                                     std::to_string(fields.size()));
  }
  for (std::size_t k = 0; k < n; ++k) {
    const std::string& w = words[k + 1];
    if (key == "SIZE") {
      if (w != "1" && w != "2" && w != "4" && w != "8")
        throw file.Fail(line_number, "SIZE '" + w + "' is not 1, 2, 4 or 8");
      fields[k].size = w[0] - '0';
    } else if (key == "TYPE") {
      if (w != "F" && w != "I" && w != "U")
        throw file.Fail(line_number, "TYPE '" + w + "' is not F, I or U");
      fields[k].type = w[0];
    } else {
      const auto count = Count(w, 1 << 20);
      if (!count || *count == 0)
        throw file.Fail(line_number, "COUNT '" + w + "' is not a count from 1 to 2^20");
      fields[k].count = static_cast<int>(*count);
    }
  }
  if (key == "SIZE") header.have_size = true;
  if (key == "TYPE") header.have_type = true;
}

// The keyword lines up to and including DATA; `file` is left at the first byte of data.
PcdHeader ReadPcdHeader(PcdFile& file) {
  PcdHeader header;
  while (header.data_kind.empty()) {
    if (file.AtEnd()) throw file.Fail(file.line_number, "header has no DATA line");
    const std::string line = file.NextLine();
    const int line_number = file.line_number;
    if (line.find('\0') != std::string::npos)
      throw file.Fail(line_number, "not a PCD header (NUL byte)");
    const std::vector<std::string> words = Words(line);
    if (words.empty() || words[0][0] == '#') continue;
    const std::string& key = words[0];
    const std::size_t n = words.size() - 1;
    if (key == "VERSION" || key == "VIEWPOINT") continue;
    if (key == "FIELDS" || key == "COLUMNS") {
      if (!header.fields.empty()) throw file.Fail(line_number, "FIELDS given twice");
      if (n == 0) throw file.Fail(line_number, "FIELDS names no field");
      for (std::size_t k = 1; k < words.size(); ++k) header.fields.push_back({words[k]});
    } else if (key == "SIZE" || key == "TYPE" || key == "COUNT") {
      ReadFieldAttribute(words, file, header);
    } else if (key == "WIDTH" || key == "HEIGHT" || key == "POINTS") {
      const auto value = n == 1 ? Count(words[1], kMaxPoints) : std::nullopt;
      if (!value) throw file.Fail(line_number, key + " is not a count below 2^32");
      if (key == "WIDTH") {
        header.width = *value;
      } else if (key == "HEIGHT") {
        header.height = *value;
      } else {
        header.points_declared = *value;
        header.points_line = line_number;
      }
    } else if (key == "DATA") {
      if (n != 1 ||
          (words[1] != "ascii" && words[1] != "binary" && words[1] != "binary_compressed")) {
        throw file.Fail(line_number, "DATA must be ascii, binary or binary_compressed");
      }
      header.data_kind = words[1];
    } else {
      throw file.Fail(line_number,
                      "not a PCD header line (unknown keyword '" + key.substr(0, 40) + "')");
    }
  }
  header.data_line = file.line_number;
  return header;
}

// The first fields named x, y and z, each of which must be one float.
void FindXyz(const std::vector<PcdField>& fields, const PcdFile& file, int data_line,
             PcdLayout& layout) {
  bool found[3] = {false, false, false};
  std::size_t value_index = 0;
  for (const PcdField& field : fields) {
    for (int axis = 0; axis < 3; ++axis) {
      if (field.name == std::string(1, "xyz"[axis]) && !found[axis]) {
        if (field.type != 'F' || field.count != 1)
          throw file.Fail(data_line,
                          std::string(1, "xyz"[axis]) + " must be one float (TYPE F, COUNT 1)");
        found[axis] = true;
        layout.xyz[axis] = field;
        layout.column[axis] = value_index;
      }
    }
    value_index += field.count;
  }
  for (int axis = 0; axis < 3; ++axis) {
    if (!found[axis])
      throw file.Fail(data_line,
                      std::string("FIELDS has no ") + "xyz"[axis] + " (no x y z point data)");
  }
}

// The header checked as a whole (errors at its DATA line): field types, the point size,
// x y z, and POINTS against WIDTH x HEIGHT. Sets each field's offset.
PcdLayout CheckPcdHeader(PcdHeader& header, const PcdFile& file) {
  const int data_line = header.data_line;
  if (header.fields.empty()) throw file.Fail(data_line, "header has no FIELDS line");
  if (!header.have_size || !header.have_type)
    throw file.Fail(data_line, "header lacks SIZE or TYPE");
  PcdLayout layout;
  for (PcdField& field : header.fields) {
    if (field.type == 'F' && field.size != 4 && field.size != 8)
      throw file.Fail(data_line, "field " + field.name + ": TYPE F needs SIZE 4 or 8");
    field.offset = layout.step;
    layout.step += static_cast<std::size_t>(field.size) * field.count;
    layout.values_per_point += field.count;
  }
  if (layout.step > (std::size_t{1} << 24))
    throw file.Fail(data_line, "a point is larger than 16 MB");
  FindXyz(header.fields, file, data_line, layout);
  const std::uint64_t width = header.width, height = header.height;
  if (width == 0 && !header.points_declared)
    throw file.Fail(data_line, "header has neither WIDTH nor POINTS");
  layout.num_points = header.points_declared.value_or(width * height);
  if (width != 0 && width * height != layout.num_points) {
    throw file.Fail(header.points_line,
                    "POINTS " + std::to_string(layout.num_points) +
                        " is not WIDTH x HEIGHT = " + std::to_string(width * height));
  }
  return layout;
}

using Points = std::vector<std::array<float, 3>>;

void KeepFinite(float x, float y, float z, Points& points) {
  if (std::isfinite(x) && std::isfinite(y) && std::isfinite(z)) points.push_back({x, y, z});
}

// DATA ascii: a point a line (blank lines skipped), then nothing but white space.
Points ReadAsciiData(PcdFile& file, const PcdLayout& layout) {
  const std::uint64_t num_points = layout.num_points;
  Points points;
  // Each point is a line of its own: a count the lines cannot hold is refused before reserving.
  const std::size_t data_bytes = file.bytes.size() - file.pos;
  points.reserve(static_cast<std::size_t>(std::min<std::uint64_t>(num_points, data_bytes / 2 + 1)));
  std::uint64_t read = 0;
  while (read < num_points) {
    if (file.AtEnd()) {
      throw file.Fail(file.line_number + 1, "POINTS says " + std::to_string(num_points) +
                                                ", the file ends after " + std::to_string(read));
    }
    const std::vector<std::string> words = Words(file.NextLine());
    if (words.empty()) continue;
    if (words.size() != layout.values_per_point) {
      throw file.Fail(file.line_number, "expected " + std::to_string(layout.values_per_point) +
                                            " values, got " + std::to_string(words.size()));
    }
    float value[3];
    for (int axis = 0; axis < 3; ++axis) {
      const std::string& w = words[layout.column[axis]];
      char* stop = nullptr;
      value[axis] = std::strtof(w.c_str(), &stop);
      if (stop != w.c_str() + w.size())
        throw file.Fail(file.line_number, "'" + w.substr(0, 40) + "' is not a number");
    }
    KeepFinite(value[0], value[1], value[2], points);
    ++read;
  }
  for (std::size_t pos = file.pos; pos < file.bytes.size(); ++pos) {
    const char c = file.bytes[pos];
    if (c != ' ' && c != '\t' && c != '\r' && c != '\n')
      throw file.Fail(file.line_number + 1, "more data than POINTS " + std::to_string(num_points));
  }
  return points;
}

// DATA binary: exactly POINTS x point size bytes, checked before reading.
Points ReadBinaryData(const PcdFile& file, const PcdLayout& layout, int data_line) {
  const std::uint64_t num_points = layout.num_points;
  const std::size_t step = layout.step;
  const std::size_t data_bytes = file.bytes.size() - file.pos;
  if (num_points * step != data_bytes) {
    throw file.Fail(data_line, "POINTS " + std::to_string(num_points) + " of " +
                                   std::to_string(step) + " bytes need " +
                                   std::to_string(num_points * step) +
                                   " bytes of data, the file has " + std::to_string(data_bytes));
  }
  Points points;
  points.reserve(num_points);
  const PcdField* xyz = layout.xyz;
  for (std::uint64_t i = 0; i < num_points; ++i) {
    const char* point = file.bytes.data() + file.pos + i * step;
    KeepFinite(ReadBinaryFloat(point + xyz[0].offset, xyz[0].size),
               ReadBinaryFloat(point + xyz[1].offset, xyz[1].size),
               ReadBinaryFloat(point + xyz[2].offset, xyz[2].size), points);
  }
  return points;
}

// DATA binary_compressed: two 32-bit sizes, then LZF data that expands to each field's
// values for all points in turn (PCL's layout). Both sizes are checked before decompressing.
Points ReadCompressedData(const PcdFile& file, const PcdLayout& layout, int data_line) {
  const std::uint64_t num_points = layout.num_points;
  const std::size_t data_bytes = file.bytes.size() - file.pos;
  const char* data = file.bytes.data() + file.pos;
  std::uint32_t compressed = 0, uncompressed = 0;
  if (data_bytes < 8)
    throw file.Fail(data_line, "binary_compressed data is shorter than its 8-byte size header");
  std::memcpy(&compressed, data, 4);
  std::memcpy(&uncompressed, data + 4, 4);
  if (compressed > data_bytes - 8) {
    throw file.Fail(data_line, "compressed size " + std::to_string(compressed) + " exceeds the " +
                                   std::to_string(data_bytes - 8) + " bytes of data");
  }
  if (uncompressed != num_points * layout.step) {
    throw file.Fail(
        data_line, "uncompressed size " + std::to_string(uncompressed) +
                       " is not POINTS x point size = " + std::to_string(num_points * layout.step));
  }
  std::vector<char> raw(uncompressed);
  if (uncompressed > 0 &&
      pcl::lzfDecompress(data + 8, compressed, raw.data(), uncompressed) != uncompressed) {
    throw file.Fail(data_line, "binary_compressed data does not decompress to " +
                                   std::to_string(uncompressed) + " bytes");
  }
  Points points;
  points.reserve(num_points);
  for (std::uint64_t i = 0; i < num_points; ++i) {
    float value[3];
    for (int axis = 0; axis < 3; ++axis) {
      const PcdField& field = layout.xyz[axis];
      value[axis] =
          ReadBinaryFloat(raw.data() + field.offset * num_points + i * field.size, field.size);
    }
    KeepFinite(value[0], value[1], value[2], points);
  }
  return points;
}

}  // namespace

std::vector<std::array<float, 3>> ReadPointCloud(const std::filesystem::path& path) {
  PcdFile file;
  file.name = path.string();
  std::error_code error;
  if (std::filesystem::is_directory(path, error))
    throw std::runtime_error(file.name + ": is a directory");
  file.bytes = ReadFile(path);
  if (file.bytes.empty()) throw std::runtime_error(file.name + ": is empty, not a PCD file");
  // The header is checked against itself and its point count against the bytes that follow
  // before anything is allocated.
  PcdHeader header = ReadPcdHeader(file);
  const PcdLayout layout = CheckPcdHeader(header, file);
  Points points;
  if (header.data_kind == "ascii")
    points = ReadAsciiData(file, layout);
  else if (header.data_kind == "binary")
    points = ReadBinaryData(file, layout, header.data_line);
  else
    points = ReadCompressedData(file, layout, header.data_line);
  if (points.empty()) throw std::runtime_error(file.name + ": PCD file has no finite x y z points");
  return points;
}

void WritePointCloud(const std::filesystem::path& path,
                     const std::vector<std::array<float, 3>>& points, PcdData data) {
  pcl::PointCloud<pcl::PointXYZ> cloud;
  for (const auto& p : points) cloud.push_back(pcl::PointXYZ(p[0], p[1], p[2]));
  const int status = data == PcdData::kAscii ? pcl::io::savePCDFileASCII(path.string(), cloud)
                     : data == PcdData::kBinary
                         ? pcl::io::savePCDFileBinary(path.string(), cloud)
                         : pcl::io::savePCDFileBinaryCompressed(path.string(), cloud);
  if (status < 0) throw std::runtime_error(path.string() + ": cannot write PCD");
}

}  // namespace onral::extract
