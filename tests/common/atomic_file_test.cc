#include "common/atomic_file.h"

#include <cstdlib>
#include <filesystem>
#include <stdexcept>
#include <string>

#include <gtest/gtest.h>

namespace onral {
namespace {

std::filesystem::path Scratch(const std::string& name) {
  const char* root = std::getenv("ONRAL_TEST_TMP");
  auto dir = std::filesystem::path(root ? root : "/tmp") / "atomic_file_test" / name;
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

TEST(AtomicFileWriterTest, UncommittedWriteKeepsOldFile) {
  auto dir = Scratch("uncommitted");
  WriteFileAtomically(dir / "a.txt", "old");
  {
    AtomicFileWriter writer(dir / "a.txt");
    writer.stream() << "new but abandoned";
  }
  EXPECT_EQ(ReadFile(dir / "a.txt"), "old");
  int entries = 0;
  for (auto& e : std::filesystem::directory_iterator(dir)) (void)e, ++entries;
  EXPECT_EQ(entries, 1) << "temporary file left behind";
}

TEST(AtomicFileWriterTest, CommitReplaces) {
  auto dir = Scratch("commit");
  WriteFileAtomically(dir / "sub" / "a.txt", "one");
  WriteFileAtomically(dir / "sub" / "a.txt", "two");
  EXPECT_EQ(ReadFile(dir / "sub" / "a.txt"), "two");
}

TEST(ReadFileTest, DirectoryAndMissingFileAreNamed) {
  auto dir = Scratch("read");
  try {
    ReadFile(dir);
    FAIL() << "a directory read as an empty file";
  } catch (const std::runtime_error& error) {
    EXPECT_EQ(std::string(error.what()), dir.string() + ": is a directory, expected a file");
  }
  try {
    ReadFile(dir / "absent.txt");
    FAIL() << "a missing file read";
  } catch (const std::runtime_error& error) {
    EXPECT_EQ(std::string(error.what()), (dir / "absent.txt").string() + ": cannot open for reading");
  }
  WriteFileAtomically(dir / "empty.txt", "");
  EXPECT_EQ(ReadFile(dir / "empty.txt"), "");
}

TEST(FormatDoubleTest, RoundTrips) {
  for (double v : {0.1, 1.0 / 3.0, -300.0, 1e-17, 123456789.123}) {
    EXPECT_EQ(std::stod(FormatDouble(v)), v);
  }
}

}  // namespace
}  // namespace onral
