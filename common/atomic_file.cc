#include "common/atomic_file.h"

#include <sys/types.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <charconv>
#include <csignal>
#include <sstream>
#include <stdexcept>
#include <system_error>
#include <vector>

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
  // A device or pipe (e.g. /dev/null, a FIFO a reader waits on) is written in place: a rename
  // would replace the device itself by a regular file.
  std::error_code status_error;
  const auto status = std::filesystem::status(path, status_error);
  if (!status_error && std::filesystem::exists(status) &&
      !std::filesystem::is_regular_file(status) && !std::filesystem::is_directory(status)) {
    in_place_ = true;
    stream_.open(path, std::ios::binary);
    if (!stream_) throw std::runtime_error(path.string() + ": cannot open for writing");
    return;
  }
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
  if (!committed_ && !in_place_) {
    stream_.close();
    std::error_code ignored;
    std::filesystem::remove(temporary_path_, ignored);
  }
}

void AtomicFileWriter::Commit() {
  stream_.flush();
  if (!stream_) throw std::runtime_error(path_.string() + ": write failed");
  stream_.close();
  if (in_place_) {
    committed_ = true;
    return;
  }
  std::error_code error;
  std::filesystem::rename(temporary_path_, path_, error);
  if (error)
    throw std::runtime_error(path_.string() + ": cannot rename into place: " + error.message());
  committed_ = true;
}

namespace {
// The writer's pid when `name` is a temporary name TemporaryPathFor() makes, else -1.
long TemporaryWriterPid(const std::string& name) {
  if (name.size() < 2 || name[0] != '.') return -1;
  const auto last_dot = name.rfind('.');
  if (last_dot == std::string::npos || last_dot == 0) return -1;
  const auto pid_dot = name.rfind('.', last_dot - 1);
  if (pid_dot == std::string::npos || pid_dot < 5 || name.compare(pid_dot - 4, 4, ".tmp") != 0)
    return -1;
  long pid = -1;
  unsigned counter = 0;
  const char* begin = name.data();
  const auto [pid_end, pid_error] = std::from_chars(begin + pid_dot + 1, begin + last_dot, pid);
  const auto [n_end, n_error] = std::from_chars(begin + last_dot + 1, begin + name.size(), counter);
  if (pid_error != std::errc() || pid_end != begin + last_dot || n_error != std::errc() ||
      n_end != begin + name.size() || pid <= 0) {
    return -1;
  }
  return pid;
}

bool ProcessRuns(long pid) { return ::kill(static_cast<pid_t>(pid), 0) == 0 || errno != ESRCH; }
}  // namespace

int RemoveStaleTemporaryFiles(const std::filesystem::path& folder, bool recursive) {
  std::error_code error;
  if (!std::filesystem::is_directory(folder, error)) return 0;
  std::vector<std::filesystem::path> stale;
  auto consider = [&](const std::filesystem::directory_entry& entry) {
    std::error_code ignored;
    if (!entry.is_regular_file(ignored)) return;
    const long pid = TemporaryWriterPid(entry.path().filename().string());
    if (pid > 0 && pid != ::getpid() && !ProcessRuns(pid)) stale.push_back(entry.path());
  };
  const auto options = std::filesystem::directory_options::skip_permission_denied;
  if (recursive) {
    for (auto it = std::filesystem::recursive_directory_iterator(folder, options, error);
         !error && it != std::filesystem::recursive_directory_iterator(); it.increment(error)) {
      consider(*it);
    }
  } else {
    for (auto it = std::filesystem::directory_iterator(folder, options, error);
         !error && it != std::filesystem::directory_iterator(); it.increment(error)) {
      consider(*it);
    }
  }
  int removed = 0;
  for (const auto& path : stale) removed += std::filesystem::remove(path, error);
  return removed;
}

void CheckWritableFolder(const std::filesystem::path& folder, const std::string& what) {
  try {
    AtomicFileWriter probe(folder / ".onral-write-probe");  // removed again, never committed
    probe.stream() << '\n' << std::flush;
    if (!probe.stream()) throw std::runtime_error("write failed");
  } catch (const std::exception& e) {
    throw InputError(what + " " + folder.string() + ": cannot write there (" + e.what() + ")");
  }
}

void WriteFileAtomically(const std::filesystem::path& path, std::string_view content) {
  AtomicFileWriter writer(path);
  writer.stream().write(content.data(), static_cast<std::streamsize>(content.size()));
  writer.Commit();
}

std::string ReadFile(const std::filesystem::path& path) {
  std::error_code error;
  // An ifstream opens a directory without complaint and then reads nothing.
  if (std::filesystem::is_directory(path, error))
    throw InputError(path.string() + ": is a directory, expected a file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path.string() + ": cannot open for reading");
  std::ostringstream buffer;
  buffer << in.rdbuf();
  if (in.bad()) throw InputError(path.string() + ": cannot read");
  return buffer.str();
}

}  // namespace onral
