#pragma once

#include <cstdlib>
#include <filesystem>
#include <string>

#include "common/atomic_file.h"
#include "tests/testing/scratch.h"

namespace onral::extract::testing {

inline std::filesystem::path Scratch(const std::string& name) {
  return onral::testing::ScratchDir(name);
}

inline void Write(const std::filesystem::path& path, const std::string& text) {
  WriteFileAtomically(path, text);
}

}  // namespace onral::extract::testing
