// Feature tables and labels (extract/feature_table.h): the same bytes as a feature table and
// as labels.csv; a table that reads is also written and read back.
#include <cstdint>
#include <exception>

#include "extract/feature_table.h"
#include "fuzz/fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto path =
      onral::fuzz::WriteScratchFile("look_color.csv", onral::fuzz::AsText(data, size));
  try {
    const auto table = onral::extract::ReadFeatureTable(path);
    for (std::size_t i = 0; i < table.num_rows(); ++i) table.row(i);
    const auto copy = onral::fuzz::ScratchDir::Get() / "copy.csv";
    onral::extract::WriteFeatureTable(copy, table);
    onral::extract::ReadFeatureTable(copy);
  } catch (const std::exception&) {
  }
  try {
    onral::extract::ReadLabelTable(path);
  } catch (const std::exception&) {
  }
  return 0;
}
