#include "common/format.h"

#include <charconv>
#include <cstdio>

namespace onral {

std::string FormatDouble(double value) {
  char buffer[64];
  auto result = std::to_chars(buffer, buffer + sizeof(buffer), value);
  return std::string(buffer, result.ptr);
}

std::string ShownToken(std::string_view token) {
  std::string out;
  for (unsigned char c : token) {
    if (c >= 0x20 && c < 0x7f) {
      out += static_cast<char>(c);
    } else {
      char hex[8];
      std::snprintf(hex, sizeof hex, "\\x%02x", c);
      out += hex;
    }
  }
  return out.size() <= 32 ? out : out.substr(0, 32) + "...";
}

}  // namespace onral
