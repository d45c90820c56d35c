#pragma once

#include <functional>
#include <stdexcept>
#include <string>

namespace onral {

/// Bad command-line usage: RunTool() exits with status 2 instead of 1.
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Thrown by ParseCommandLine() after --help has been printed (status 0); RunTool() returns
/// the status.
struct ExitRequest {
  int status = 0;
};

}  // namespace onral

namespace CLI {
class App;
}

namespace onral {

/// Parses argv into `app`. --help prints the help and ends the tool through ExitRequest
/// (status 0); a bad command line throws CLI11's ParseError, which RunTool() reports as
/// "<tool>: usage error: <what> (see --help)" with status 2.
void ParseCommandLine(CLI::App& app, int argc, char** argv);

/// The one catch site of every binary: runs `body`, prints "<tool>: error: <what>" on stderr
/// and returns 1 for errors (2 for UsageError and CLI11 parse errors). `body` returns the
/// exit status.
int RunTool(const char* tool_name, const std::function<int()>& body);

/// The value of environment variable `name`, or `fallback` when unset or empty. Only tools
/// read the environment; libraries take everything through their options.
std::string EnvOr(const char* name, const std::string& fallback);

/// True when stderr is a terminal (progress bars) rather than a file or pipe (plain lines).
bool StderrIsTerminal();

}  // namespace onral
