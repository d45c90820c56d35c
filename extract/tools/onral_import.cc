// onral-import: converts a published dataset (CY101, ISPY32) into the canonical feature
// tables, labels and costs of DESIGN.md, reporting every quirk it met on stderr.
#include <cstdio>

#include <CLI/CLI.hpp>

#include "common/tool.h"
#include "extract/dataset_import.h"

int main(int argc, char** argv) {
  return onral::RunTool("onral-import", [&] {
    CLI::App app{"Convert a published dataset into out/<dataset>/{features/,labels.csv,costs.csv}"};
    std::string dataset, source, out;
    app.add_option("dataset", dataset, "cy101 or ispy32")->required();
    app.add_option("--source", source, "folder of the published files (default $DATA_DIR/<dataset>)");
    app.add_option("--out", out, "output folder (default $OUT_DIR/<dataset>)");
    onral::ParseCommandLine(app, argc, argv);
    onral::extract::ImportOptions options;
    options.dataset = onral::extract::PublishedDatasetFromString(dataset);
    options.source_dir = source.empty() ? onral::EnvOr("DATA_DIR", "data/datasets") + "/" + dataset : source;
    options.out_dir = out.empty() ? onral::EnvOr("OUT_DIR", "out") + "/" + dataset : out;
    auto report = onral::extract::ImportDataset(options);
    for (const auto& line : report.summary) std::fprintf(stderr, "onral-import: %s\n", line.c_str());
    std::fprintf(stderr, "onral-import: %s: %d objects, %d contexts, %d attributes -> %s\n",
                 dataset.c_str(), report.num_objects, report.num_contexts, report.num_attributes,
                 options.out_dir.string().c_str());
    return 0;
  });
}
