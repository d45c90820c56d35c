#include "common/tool.h"

#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <cstdlib>
#include <exception>

namespace onral {

void ParseCommandLine(CLI::App& app, int argc, char** argv) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::Success& request) {  // --help, --help-all: print and exit 0
    throw ExitRequest{app.exit(request)};
  }
  // Any other CLI::ParseError reaches RunTool(): one "<tool>: usage error: ..." line, status 2.
}

int RunTool(const char* tool_name, const std::function<int()>& body) {
  try {
    return body();
  } catch (const ExitRequest& request) {
    return request.status;
  } catch (const CLI::ParseError& error) {
    std::fprintf(stderr, "%s: usage error: %s (see --help)\n", tool_name, error.what());
    return 2;
  } catch (const UsageError& error) {
    std::fprintf(stderr, "%s: usage error: %s (see --help)\n", tool_name, error.what());
    return 2;
  } catch (const std::exception& error) {
    std::fprintf(stderr, "%s: error: %s\n", tool_name, error.what());
    return 1;
  }
}

std::string EnvOr(const char* name, const std::string& fallback) {
  const char* value = std::getenv(name);
  return (value != nullptr && *value != '\0') ? std::string(value) : fallback;
}

bool StderrIsTerminal() { return ::isatty(STDERR_FILENO) == 1; }

}  // namespace onral
