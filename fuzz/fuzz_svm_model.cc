// A libsvm model and its `.scale` file (learn/svm_classifier.h SvmClassifier::Load), then one
// decision. The input is the model text, a line `@scale`, then the scale text; without that
// line the whole input is the model and the scale is a fixed two-feature one.
#include <cstdint>
#include <exception>
#include <string>
#include <string_view>
#include <vector>

#include "fuzz/fuzz_util.h"
#include "learn/svm_classifier.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view input = onral::fuzz::AsText(data, size);
  constexpr std::string_view kMarker = "\n@scale\n";
  std::string_view model = input, scale = "0 1\n0 1\n";
  if (const auto at = input.find(kMarker); at != std::string_view::npos) {
    model = input.substr(0, at);
    scale = input.substr(at + kMarker.size());
  }
  const auto path = onral::fuzz::WriteScratchFile("look_color.svm", model);
  onral::fuzz::WriteScratchFile("look_color.svm.scale", scale);
  try {
    const auto classifier = onral::learn::SvmClassifier::Load(path);
    if (classifier.num_features() <= 4096) {
      const std::vector<double> row(classifier.num_features(), 1.0);
      classifier.Decision(row);
    }
  } catch (const std::exception&) {
  }
  return 0;
}
