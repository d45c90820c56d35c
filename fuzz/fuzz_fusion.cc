// A models/<attribute>/fusion.csv (learn/models.h LoadModels) next to one valid context model,
// look_color.svm; other contexts it names are missing files (an error). Then one prediction.
#include <cstdint>
#include <exception>
#include <span>
#include <vector>

#include "fuzz/fuzz_util.h"
#include "learn/models.h"

namespace {
constexpr const char* kModel =
    "svm_type c_svc\nkernel_type linear\nnr_class 2\ntotal_sv 2\nrho 0\nlabel 1 0\nnr_sv 1 1\nSV\n"
    "1 1:1 2:0.5\n-1 1:-1 2:-0.5\n";
constexpr const char* kScale = "# feature standardisation of look_color.svm\n0 1\n0 1\n";
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const bool written = [] {
    onral::fuzz::WriteScratchFile("models/red/look_color.svm", kModel);
    onral::fuzz::WriteScratchFile("models/red/look_color.svm.scale", kScale);
    return true;
  }();
  (void)written;
  onral::fuzz::WriteScratchFile("models/red/fusion.csv", onral::fuzz::AsText(data, size));
  try {
    const auto models = onral::learn::LoadModels(onral::fuzz::ScratchDir::Get() / "models");
    const std::vector<double> row(2, 0.5);
    for (const auto& per_attribute : models.fused) {
      for (const auto& fused : per_attribute) {
        std::vector<std::span<const double>> rows;
        for (const auto& context : fused.contexts) {
          rows.push_back(context && context->num_features() == row.size()
                             ? std::span<const double>(row)
                             : std::span<const double>());
        }
        fused.Predict(rows);
      }
    }
  } catch (const std::exception&) {
  }
  return 0;
}
