// CsvReader (common/csv.h) on arbitrary text: every record, every field as a number and an
// integer, with ',' and with ' ' (the .scale files) as delimiter.
#include <cstdint>
#include <exception>
#include <string>

#include "common/csv.h"
#include "fuzz/fuzz_util.h"

namespace {
void ReadAll(std::string text, char delimiter) {
  auto reader = onral::CsvReader::FromString(std::move(text), "input.csv", delimiter);
  while (reader.Next()) {
    for (std::size_t i = 0; i <= reader.size(); ++i) {  // one past the end: the "missing" error
      try {
        reader.Number(i, "f");
      } catch (const onral::InputError&) {
      }
      try {
        reader.Integer(i, "f");
      } catch (const onral::InputError&) {
      }
    }
    for (auto field : reader.fields()) onral::CsvEscape(field);
  }
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(onral::fuzz::AsText(data, size));
  for (char delimiter : {',', ' '}) {
    try {
      ReadAll(text, delimiter);
    } catch (const std::exception&) {
    }
  }
  return 0;
}
