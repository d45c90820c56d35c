#pragma once

// Scratch folders of the tests: under ONRAL_TEST_TMP (ctest sets it to the build tree's
// test_tmp/), else /tmp/onral_test when a test binary is run by hand.

#include <cstdlib>
#include <filesystem>
#include <string>

namespace onral::testing {

/// The scratch root, created.
inline std::filesystem::path ScratchRoot() {
  const char* root = std::getenv("ONRAL_TEST_TMP");
  const std::filesystem::path dir = root != nullptr && *root != '\0' ? root : "/tmp/onral_test";
  std::filesystem::create_directories(dir);
  return dir;
}

/// ScratchRoot() / name, emptied and created.
inline std::filesystem::path ScratchDir(const std::string& name) {
  const std::filesystem::path dir = ScratchRoot() / name;
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

}  // namespace onral::testing
