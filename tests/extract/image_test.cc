#include "extract/image.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "common/atomic_file.h"
#include "tests/testing/scratch.h"

namespace onral::extract {
namespace {

namespace fs = std::filesystem;

// Extraction opens videos from several threads. Probing every OpenCV backend (gPhoto2's
// among them) for a file it cannot open crashed the process when two threads did it at once.
TEST(ImageTest, BrokenVideoOpensFromManyThreadsAtOnce) {
  const fs::path dir = onral::testing::ScratchRoot() / "extract_image";
  fs::create_directories(dir);
  const fs::path video = dir / "video.avi";
  WriteFileAtomically(video, std::string("RIFF\x10\0\0\0AVI junk", 16));
  std::vector<std::thread> threads;
  std::vector<int> errors(4, 0);
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&, t] {
      for (int i = 0; i < 50; ++i) {
        try {
          ReadFrames(video);
        } catch (const std::runtime_error& error) {
          if (std::string(error.what()) == video.string() + ": cannot open video") ++errors[t];
        }
      }
    });
  }
  for (std::thread& thread : threads) thread.join();
  for (int t = 0; t < 4; ++t) EXPECT_EQ(errors[t], 50) << "thread " << t;
}

}  // namespace
}  // namespace onral::extract
