#include "common/atomic_file.h"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <stdexcept>
#include <string>

#include "common/format.h"
#include "tests/testing/scratch.h"

namespace onral {
namespace {

std::filesystem::path Scratch(const std::string& name) {
  return onral::testing::ScratchDir("atomic_file_test/" + name);
}

// Number of files in `dir` (and below).
int CountFiles(const std::filesystem::path& dir) {
  int n = 0;
  for (auto& e : std::filesystem::recursive_directory_iterator(dir)) n += e.is_regular_file();
  return n;
}

// A writer killed before Commit() leaves its temporary file; the cleanup removes it, and only
// it: not a running writer's, not names that merely look alike, not finished files.
TEST(AtomicFileWriterTest, StaleTemporaryFilesOfKilledWritersAreRemoved) {
  auto dir = Scratch("stale");
  std::filesystem::create_directories(dir / "sub");
  WriteFileAtomically(dir / "a.txt", "kept");
  for (const char* name : {".a.txt.tmp.x.1", "b.tmp.1.2", ".c.tmp.99999999999999999999.0"}) {
    WriteFileAtomically(dir / name, "look-alike");
  }
  // Killed writers: one in dir, one in dir/sub.
  for (const auto& target : {dir / "a.txt", dir / "sub" / "b.txt"}) {
    const pid_t child = fork();
    ASSERT_GE(child, 0);
    if (child == 0) {
      AtomicFileWriter writer(target);
      writer.stream() << "half" << std::flush;
      ::kill(::getpid(), SIGKILL);
    }
    int status = 0;
    ASSERT_EQ(::waitpid(child, &status, 0), child);
    ASSERT_TRUE(WIFSIGNALED(status));
  }
  // A running writer in another process, waiting on a pipe.
  int ready[2], release[2];
  ASSERT_EQ(::pipe(ready), 0);
  ASSERT_EQ(::pipe(release), 0);
  const pid_t running = fork();
  ASSERT_GE(running, 0);
  if (running == 0) {
    AtomicFileWriter writer(dir / "live.txt");
    writer.stream() << "in progress" << std::flush;
    char c = 1;
    (void)!::write(ready[1], &c, 1);
    (void)!::read(release[0], &c, 1);
    ::_exit(0);
  }
  char c = 0;
  ASSERT_EQ(::read(ready[0], &c, 1), 1);
  AtomicFileWriter own(dir / "own.txt");  // this process's own, open writer
  own.stream() << "mine" << std::flush;
  const int before = CountFiles(dir);
  EXPECT_EQ(RemoveStaleTemporaryFiles(dir), 1) << "only the killed writer in dir itself";
  EXPECT_EQ(RemoveStaleTemporaryFiles(dir, true), 1) << "then the one below";
  EXPECT_EQ(CountFiles(dir), before - 2);
  EXPECT_EQ(ReadFile(dir / "a.txt"), "kept");
  for (const char* name : {".a.txt.tmp.x.1", "b.tmp.1.2", ".c.tmp.99999999999999999999.0"}) {
    EXPECT_TRUE(std::filesystem::exists(dir / name)) << name;
  }
  (void)!::write(release[1], &c, 1);
  int status = 0;
  ASSERT_EQ(::waitpid(running, &status, 0), running);
  own.Commit();
  EXPECT_EQ(ReadFile(dir / "own.txt"), "mine");
  EXPECT_EQ(RemoveStaleTemporaryFiles(dir / "missing"), 0);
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

// A pipe (like /dev/null, not a regular file) is written in place: the reader gets the text
// and the path stays a pipe, where a rename would have replaced it by a regular file.
TEST(AtomicFileWriterTest, PipeIsWrittenInPlaceNotReplaced) {
  const auto dir = Scratch("pipe");
  const auto fifo = dir / "out.fifo";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  // The reading end first (non-blocking, so no thread): the write then fits the pipe's buffer.
  const int reader = ::open(fifo.c_str(), O_RDONLY | O_NONBLOCK);
  ASSERT_GE(reader, 0);
  WriteFileAtomically(fifo, "through the pipe\n");
  char buffer[64] = {};
  const ssize_t got = ::read(reader, buffer, sizeof buffer);
  ::close(reader);
  EXPECT_EQ(std::string(buffer, got > 0 ? got : 0), "through the pipe\n");
  EXPECT_TRUE(std::filesystem::is_fifo(fifo));
  EXPECT_EQ(CountFiles(dir), 0);  // no temporary file left beside it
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
    EXPECT_EQ(std::string(error.what()),
              (dir / "absent.txt").string() + ": cannot open for reading");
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
