#pragma once

#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>

namespace onral {

/// Writes a file under a temporary name beside its final path and renames it into place on
/// Commit(), so an interrupted or failed write never leaves a half-written artefact. Without
/// Commit() the destructor removes the temporary file and the old file (if any) stays intact.
/// An existing path that is neither a regular file nor a folder (/dev/null, a FIFO) is written
/// in place instead, so that it stays what it is.
class AtomicFileWriter {
 public:
  /// Creates parent folders as needed. @throws std::runtime_error if the file cannot be opened.
  explicit AtomicFileWriter(const std::filesystem::path& path);
  ~AtomicFileWriter();
  AtomicFileWriter(const AtomicFileWriter&) = delete;
  AtomicFileWriter& operator=(const AtomicFileWriter&) = delete;

  std::ostream& stream() { return stream_; }
  /// Flushes, checks the stream, renames into place. @throws std::runtime_error on I/O errors.
  void Commit();

 private:
  std::filesystem::path path_;
  std::filesystem::path temporary_path_;
  std::ofstream stream_;
  bool committed_ = false;
  bool in_place_ = false;  // a device or pipe: no temporary file, no rename
};

/// Removes the temporary files AtomicFileWriter leaves when its process is killed before
/// Commit() (`.<name>.tmp.<pid>.<n>`) in `folder` (and below it when `recursive`), only those
/// whose process no longer runs; returns how many. A missing folder removes nothing.
int RemoveStaleTemporaryFiles(const std::filesystem::path& folder, bool recursive = false);

/// Checks, before any work, that files can be written in `folder` (creating it if missing):
/// a read-only or impossible output folder then fails at once, not after hours of work.
/// @throws InputError "<what> <folder>: cannot write there (<reason>)".
void CheckWritableFolder(const std::filesystem::path& folder, const std::string& what);

/// Writes `content` to `path` atomically (see AtomicFileWriter).
void WriteFileAtomically(const std::filesystem::path& path, std::string_view content);

/// Reads a whole file. @throws std::runtime_error naming the path if it cannot be read.
std::string ReadFile(const std::filesystem::path& path);

}  // namespace onral
