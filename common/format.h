#pragma once

#include <string>

namespace onral {

/// Formats a double with the shortest decimal text that reads back to the same value.
std::string FormatDouble(double value);

}  // namespace onral
