#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace onral::extract {

/// Which published dataset ImportDataset() reads (../shared/datasets/README.md).
enum class PublishedDataset { kCy101, kIspy32 };

/// "cy101" / "ispy32" <-> enum. @throws std::invalid_argument naming the accepted values.
PublishedDataset PublishedDatasetFromString(const std::string& name);
std::string ToString(PublishedDataset dataset);

struct ImportOptions {
  PublishedDataset dataset = PublishedDataset::kCy101;
  std::filesystem::path source_dir;  // e.g. <DATA_DIR>/cy101
  std::filesystem::path out_dir;     // e.g. out/cy101: receives features/, labels.csv, costs.csv
};

/// What the import did: one line per quirk met (rows skipped, keys remapped, trials missing,
/// unknown labels, duplicate files), so nothing is guessed silently.
struct ImportReport {
  std::vector<std::string> summary;
  int num_objects = 0;
  int num_contexts = 0;
  int num_attributes = 0;
};

/// Converts a published dataset into the canonical form of docs/design.md: features/<behavior>_
/// <modality>.csv (behaviors renamed to the paper's: lift_slow->lift, low_drop->drop,
/// crush->press), labels.csv (object,attribute,value) and costs.csv (behavior,cost in s).
/// Every file is written atomically. @throws onral::InputError naming file, line and field
/// for malformed input (short rows, non-numbers, empty files, unknown object ids).
ImportReport ImportDataset(const ImportOptions& options);

/// CY101 keys: "<object>_t<trial>" split at the last "_t"; the haptics/fingers alias
/// "<family>_t1_<k>" means object "<family>_1", trial k. False if the key has neither form.
bool ParseCy101Key(const std::string& key, std::string* object, int* trial, bool* was_alias);

}  // namespace onral::extract
