#pragma once

#include <cstdlib>
#include <filesystem>
#include <string>

#include "common/atomic_file.h"

namespace onral::extract::testing {

inline std::filesystem::path Scratch(const std::string& name) {
  const char* root = std::getenv("ONRAL_TEST_TMP");
  auto dir = std::filesystem::path(root ? root : "/tmp/onral_test") / name;
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

inline void Write(const std::filesystem::path& path, const std::string& text) {
  WriteFileAtomically(path, text);
}

}  // namespace onral::extract::testing
