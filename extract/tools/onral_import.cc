// onral-import: converts a published dataset (CY101, ISPY32) into the canonical feature
// tables, labels and costs of docs/design.md, reporting every quirk it met on stderr.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <filesystem>

#include "common/atomic_file.h"
#include "common/csv.h"
#include "common/tool.h"
#include "extract/dataset_import.h"

int main(int argc, char** argv) {
  return onral::RunTool("onral-import", [&] {
    namespace fs = std::filesystem;
    CLI::App app{"Convert a published dataset into out/<dataset>/{features/,labels.csv,costs.csv}"};
    std::string dataset, source, out;
    app.add_option("dataset", dataset, "cy101 or ispy32")->required();
    app.add_option("--source", source,
                   "folder of the published files (default $DATA_DIR/<dataset>)");
    app.add_option("--out", out, "output folder (default $OUT_DIR/<dataset>)");
    onral::ParseCommandLine(app, argc, argv);
    onral::extract::ImportOptions options;
    try {
      options.dataset = onral::extract::PublishedDatasetFromString(dataset);
    } catch (const std::invalid_argument& e) {
      throw onral::UsageError(std::string("dataset: ") + e.what());
    }
    const bool source_flag = app.count("--source") > 0, out_flag = app.count("--out") > 0;
    if (source_flag && source.empty())
      throw onral::UsageError("--source: expected a folder, got ''");
    if (out_flag && out.empty()) throw onral::UsageError("--out: expected a folder, got ''");
    options.source_dir =
        source_flag ? source : onral::EnvOr("DATA_DIR", "data/datasets") + "/" + dataset;
    options.out_dir = out_flag ? out : onral::EnvOr("OUT_DIR", "out") + "/" + dataset;
    // Checked before the import writes anything; a flag's mistake is a usage error.
    std::error_code error;
    if (!fs::is_directory(options.source_dir, error)) {
      const std::string what =
          options.source_dir.string() +
          (fs::exists(options.source_dir, error) ? ": is not a folder" : ": no such folder");
      if (source_flag) throw onral::UsageError("--source " + what);
      throw onral::InputError(what + " (the default --source, $DATA_DIR/<dataset>)");
    }
    if (fs::exists(options.out_dir, error) && !fs::is_directory(options.out_dir, error)) {
      const std::string what = options.out_dir.string() + ": is not a folder";
      if (out_flag) throw onral::UsageError("--out " + what);
      throw onral::InputError(what + " (the default --out, $OUT_DIR/<dataset>)");
    }
    onral::CheckWritableFolder(options.out_dir,
                               out_flag ? "--out" : "the default --out ($OUT_DIR/<dataset>)");
    onral::RemoveStaleTemporaryFiles(options.out_dir, true);  // left by an import that was killed
    auto report = onral::extract::ImportDataset(options);
    for (const auto& line : report.summary)
      std::fprintf(stderr, "onral-import: %s\n", line.c_str());
    std::fprintf(stderr, "onral-import: %s: %d objects, %d contexts, %d attributes -> %s\n",
                 dataset.c_str(), report.num_objects, report.num_contexts, report.num_attributes,
                 options.out_dir.string().c_str());
    return 0;
  });
}
