// onral-curve-fit: fits each mean learning curve to acc(h) = a - (a - a0) exp(-h / tau) (Ceres).
#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <sstream>
#include <utility>
#include <vector>

#include "common/atomic_file.h"
#include "common/csv.h"
#include "common/format.h"
#include "common/tool.h"
#include "plan/experiment/curve_fit.h"

int main(int argc, char** argv) {
  return onral::RunTool("onral-curve-fit", [&] {
    using namespace onral;
    CLI::App app{
        "onral-curve-fit: fits every (panel, strategy) curve of a mean_curves.csv "
        "(panel,strategy,hours,accuracy) to a saturating model and writes fits.csv "
        "(panel,strategy,asymptote,initial,tau_hours,hours_to_95,rms,num_points,converged)"};
    std::string curves_path, out_path;
    app.add_option("--curves", curves_path, "mean curves (aggregate.py's mean_curves.csv)")
        ->required();
    app.add_option("--out", out_path, "fits.csv to write")->required();
    ParseCommandLine(app, argc, argv);
    {
      namespace fs = std::filesystem;
      std::error_code error;
      if (!fs::exists(curves_path, error))
        throw UsageError("--curves " + curves_path + ": no such file");
      if (fs::is_directory(curves_path, error))
        throw UsageError("--curves " + curves_path + ": is a directory");
      if (out_path.empty()) throw UsageError("--out: expected a file name, got ''");
      if (fs::is_directory(out_path, error))
        throw UsageError("--out " + out_path + ": is a directory");
      const fs::path parent = fs::absolute(out_path, error).parent_path();
      if (fs::exists(parent, error) && !fs::is_directory(parent, error)) {
        throw UsageError("--out " + out_path + ": " + parent.string() + " is not a folder");
      }
    }
    auto reader = CsvReader::FromFile(curves_path);
    if (!reader.Next())
      throw InputError(curves_path +
                       ": empty file (expected header 'panel,strategy,hours,accuracy')");
    if (reader.size() != 4 || reader.field(0) != "panel" || reader.field(1) != "strategy" ||
        reader.field(2) != "hours" || reader.field(3) != "accuracy") {
      reader.Fail("expected header 'panel,strategy,hours,accuracy'");
    }
    std::vector<std::pair<std::string, std::string>> order;
    std::map<std::pair<std::string, std::string>,
             std::pair<std::vector<double>, std::vector<double>>>
        curves;
    while (reader.Next()) {
      if (reader.size() == 1 && Trim(reader.field(0)).empty()) continue;
      if (reader.size() != 4) reader.Fail("expected 4 fields");
      const std::pair<std::string, std::string> key{std::string(reader.field(0)),
                                                    std::string(reader.field(1))};
      if (!curves.count(key)) order.push_back(key);
      const double hours = reader.Number(2, "hours"), accuracy = reader.Number(3, "accuracy");
      if (!std::isfinite(hours) || hours < 0) reader.Fail("field hours: expected a number >= 0");
      if (!std::isfinite(accuracy)) reader.Fail("field accuracy: expected a finite number");
      curves[key].first.push_back(hours);
      curves[key].second.push_back(accuracy);
    }
    for (const auto& key : order) {
      const std::size_t points = curves.at(key).first.size();
      if (points < 3) {
        throw InputError(curves_path + ": curve " + key.first + "," + key.second + " has " +
                         std::to_string(points) + " point" + (points == 1 ? "" : "s") +
                         ", a fit needs at least 3");
      }
    }
    std::ostringstream out;
    out << "panel,strategy,asymptote,initial,tau_hours,hours_to_95,rms,num_points,converged\n";
    for (const auto& key : order) {
      const auto& [x, y] = curves.at(key);
      // Accuracies: asymptote and start in [0, 1].
      const plan::SaturatingFit fit =
          plan::FitSaturatingCurve(x, y, {.min_value = 0, .max_value = 1});
      out << key.first << ',' << key.second << ',' << FormatDouble(fit.asymptote) << ','
          << FormatDouble(fit.initial) << ',' << FormatDouble(fit.tau) << ','
          << FormatDouble(fit.x_to_95) << ',' << FormatDouble(fit.rms) << ',' << fit.num_points
          << ',' << (fit.converged ? 1 : 0) << '\n';
      std::fprintf(stderr,
                   "onral-curve-fit: %s %s: a %.4f a0 %.4f tau %.3f h, 95%% at %.3f h, rms %.4f\n",
                   key.first.c_str(), key.second.c_str(), fit.asymptote, fit.initial, fit.tau,
                   fit.x_to_95, fit.rms);
    }
    WriteFileAtomically(out_path, out.str());
    return 0;
  });
}
