#pragma once
// Runs a real binary of the build (bin/<tool>) and captures its exit status and output, for
// the tests of the tools' command lines.

#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "tests/testing/scratch.h"

namespace onral::testing {

struct ToolRun {
  int status = -1;     // exit status (-1: did not exit normally)
  std::string output;  // stdout and stderr
};

/// A scratch folder for `name`, emptied.
inline std::filesystem::path ToolScratch(const std::string& name) {
  return onral::testing::ScratchDir(name);
}

/// Runs `<build>/bin/<tool> <args>` in `dir` (args as a shell would split them).
inline ToolRun RunToolBinary(const std::string& tool, const std::string& args,
                             const std::filesystem::path& dir) {
  const auto log = dir / (tool + ".log");
  const std::string command = "cd '" + dir.string() + "' && '" +
                              (std::filesystem::path(ONRAL_BINARY_DIR) / "bin" / tool).string() +
                              "' " + args + " > '" + log.string() + "' 2>&1";
  const int status = std::system(command.c_str());
  ToolRun run;
  run.status = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  std::ifstream in(log);
  std::stringstream text;
  text << in.rdbuf();
  run.output = text.str();
  return run;
}

}  // namespace onral::testing
