// Shared by the fuzz targets: a scratch folder per process for the readers that take a path.
#pragma once

#include <stdlib.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <string_view>
#include <system_error>

namespace onral::fuzz {

// Made once under $TMPDIR (or /tmp) and removed at a normal exit; each process has its own,
// so fuzzers running side by side never share a file.
class ScratchDir {
 public:
  static const std::filesystem::path& Get() {
    static ScratchDir dir;
    return dir.path_;
  }

 private:
  ScratchDir() {
    std::string pattern = (std::filesystem::temp_directory_path() / "onral-fuzz-XXXXXX").string();
    if (mkdtemp(pattern.data()) == nullptr) {
      std::perror("fuzz: mkdtemp");
      std::abort();
    }
    path_ = pattern;
  }
  ~ScratchDir() {
    std::error_code ignored;
    std::filesystem::remove_all(path_, ignored);
  }
  std::filesystem::path path_;
};

// Writes bytes to <scratch>/relative (replacing it, making folders) and returns its path.
inline std::filesystem::path WriteScratchFile(const std::string& relative, std::string_view bytes) {
  const std::filesystem::path path = ScratchDir::Get() / relative;
  std::filesystem::create_directories(path.parent_path());
  std::FILE* file = std::fopen(path.c_str(), "wb");
  if (file == nullptr || std::fwrite(bytes.data(), 1, bytes.size(), file) != bytes.size()) {
    std::perror("fuzz: writing the input file");
    std::abort();
  }
  std::fclose(file);
  return path;
}

inline std::string_view AsText(const std::uint8_t* data, std::size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}

}  // namespace onral::fuzz
