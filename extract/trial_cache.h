#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "extract/visual_words.h"

namespace onral::extract {

/// Fingerprint of a trial's inputs for one extractor: a hash over each input file's name,
/// size and modification time plus a text describing the extractor and its options. Any change
/// to an input or an option changes it, so a cached result is reused only when still valid.
std::string Fingerprint(const std::vector<std::filesystem::path>& inputs,
                        const std::string& extractor);

/// One cached per-trial result: `fingerprint,<hex>` then `values,v0,...` (a feature vector)
/// or `descriptors,<rows>,<width>` plus rows (SURF descriptors for a bag of words).
struct CachedTrial {
  std::vector<double> values;
  DescriptorSet descriptors;
  bool has_descriptors = false;
};

/// The cached result at `path` if its fingerprint matches; nullopt if absent, stale or unreadable.
std::optional<CachedTrial> LoadCachedTrial(const std::filesystem::path& path,
                                           const std::string& fingerprint);
/// Stores atomically. @throws std::runtime_error on I/O errors.
void StoreCachedTrial(const std::filesystem::path& path, const std::string& fingerprint,
                      const CachedTrial& trial);

}  // namespace onral::extract
