#include "common/atomic_file.h"

#include <cstdlib>
#include <filesystem>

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

TEST(FormatDoubleTest, RoundTrips) {
  for (double v : {0.1, 1.0 / 3.0, -300.0, 1e-17, 123456789.123}) {
    EXPECT_EQ(std::stod(FormatDouble(v)), v);
  }
}

}  // namespace
}  // namespace onral
