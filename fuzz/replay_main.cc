// Runs fuzz targets on files without libFuzzer, so that `make test` (GCC, no sanitizers
// needed) replays every seed and every saved crash: fuzz_replay TARGET FILE_OR_FOLDER...
// Each target's LLVMFuzzerTestOneInput is compiled under the name OnralFuzz_<target>.
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <string>
#include <vector>

#define ONRAL_FUZZ_TARGET(name) \
  extern "C" int OnralFuzz_##name(const std::uint8_t* data, std::size_t size);
#include "fuzz_replay_targets.inc"
#undef ONRAL_FUZZ_TARGET

int main(int argc, char** argv) {
  using Target = int (*)(const std::uint8_t*, std::size_t);
  const std::map<std::string, Target> targets = {
#define ONRAL_FUZZ_TARGET(name) {#name, &OnralFuzz_##name},
#include "fuzz_replay_targets.inc"
#undef ONRAL_FUZZ_TARGET
  };
  if (argc < 3 || !targets.contains(argv[1])) {
    std::fprintf(stderr, "usage: fuzz_replay TARGET FILE_OR_FOLDER...\n");
    return 2;
  }
  std::vector<std::filesystem::path> files;
  for (int i = 2; i < argc; ++i) {
    if (std::filesystem::is_directory(argv[i])) {
      for (const auto& entry : std::filesystem::directory_iterator(argv[i])) {
        if (entry.is_regular_file()) files.push_back(entry.path());
      }
    } else {
      files.push_back(argv[i]);
    }
  }
  std::sort(files.begin(), files.end());
  for (const auto& file : files) {
    std::ifstream in(file, std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    targets.at(argv[1])(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size());
  }
  std::printf("fuzz_replay %s: %zu inputs, no crash\n", argv[1], files.size());
  return 0;
}
