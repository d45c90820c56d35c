// Cassandra .pomdp text (plan/cassandra_format.h): parse, and when it parses, write it back
// and parse that again, so the writer is fuzzed too.
#include <cstdint>
#include <exception>
#include <string>

#include "fuzz/fuzz_util.h"
#include "plan/cassandra_format.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::string text;
  try {
    text = onral::plan::FormatPomdp(
        onral::plan::ParsePomdp(onral::fuzz::AsText(data, size), "input.pomdp"));
  } catch (const std::exception&) {
    return 0;
  }
  try {
    onral::plan::ParsePomdp(text, "formatted.pomdp");
  } catch (const std::exception&) {
  }
  return 0;
}
