#pragma once

#include <string>
#include <string_view>

namespace onral {

/// Formats a double with the shortest decimal text that reads back to the same value.
std::string FormatDouble(double value);

/// A token from an input file as an error message shows it: printable ASCII as is, other
/// bytes as \xNN, cut after 32 characters, so that a binary file's bytes never reach the
/// terminal.
std::string ShownToken(std::string_view token);

}  // namespace onral
