#include "common/atomic_file.h"

#include <atomic>
#include <charconv>
#include <sstream>
#include <stdexcept>
#include <system_error>

#include <unistd.h>

#include "common/csv.h"

namespace onral {
namespace {
std::filesystem::path TemporaryPathFor(const std::filesystem::path& path) {
  static std::atomic<unsigned> counter{0};
  return path.parent_path() / ("." + path.filename().string() + ".tmp." +
                               std::to_string(::getpid()) + "." + std::to_string(counter++));
}
}  // namespace

AtomicFileWriter::AtomicFileWriter(const std::filesystem::path& path)
    : path_(path), temporary_path_(TemporaryPathFor(path)) {
  if (path.has_parent_path()) {
    std::error_code error;
    std::filesystem::create_directories(path.parent_path(), error);
    if (error) {
      throw std::runtime_error(path.parent_path().string() +
                               ": cannot create folder: " + error.message());
    }
  }
  stream_.open(temporary_path_, std::ios::binary | std::ios::trunc);
  if (!stream_) throw std::runtime_error(path.string() + ": cannot open for writing");
}

AtomicFileWriter::~AtomicFileWriter() {
  if (!committed_) {
    stream_.close();
    std::error_code ignored;
    std::filesystem::remove(temporary_path_, ignored);
  }
}

void AtomicFileWriter::Commit() {
  stream_.flush();
  if (!stream_) throw std::runtime_error(path_.string() + ": write failed");
  stream_.close();
  std::error_code error;
  std::filesystem::rename(temporary_path_, path_, error);
  if (error) throw std::runtime_error(path_.string() + ": cannot rename into place: " + error.message());
  committed_ = true;
}

void WriteFileAtomically(const std::filesystem::path& path, std::string_view content) {
  AtomicFileWriter writer(path);
  writer.stream().write(content.data(), static_cast<std::streamsize>(content.size()));
  writer.Commit();
}

std::string ReadFile(const std::filesystem::path& path) {
  std::error_code error;
  // An ifstream opens a directory without complaint and then reads nothing.
  if (std::filesystem::is_directory(path, error)) throw InputError(path.string() + ": is a directory, expected a file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path.string() + ": cannot open for reading");
  std::ostringstream buffer;
  buffer << in.rdbuf();
  if (in.bad()) throw InputError(path.string() + ": cannot read");
  return buffer.str();
}

std::string FormatDouble(double value) {
  char buffer[64];
  auto result = std::to_chars(buffer, buffer + sizeof(buffer), value);
  return std::string(buffer, result.ptr);
}

}  // namespace onral
