#pragma once

#include <filesystem>
#include <string>

#include "data/synth/recording_generator.h"

namespace onral::synth {

/// Applies a JSON config to `options` (Drake's LoadScenario order: defaults, then the file,
/// then command-line flags). Keys, all optional: objects, trials, seed, behaviors [names],
/// threads, render {width, height, frames, look_frames, png_compression, audio_rate_hz,
/// vibro_rate_hz, cloud_points}, rules {heavy_min_kg, light_max_kg, soft_max_hardness,
/// hard_min_hardness, big_min_size_m, small_max_size_m}, extra_objects [{name, and any of
/// color, shape, size_m, height_m, material, hardness, container, fill, contents,
/// solid_fraction}] (unset properties are sampled from the seed and the name).
/// Values are checked as read (whole numbers, ranges of GeneratorOptions::Validate()); a key
/// given twice or unknown at any level is an error.
/// @throws std::runtime_error naming the file and the key.
void ApplyConfigFile(const std::filesystem::path& path, GeneratorOptions& options);
/// The same from JSON text; `source` names it in errors.
void ApplyConfigText(const std::string& text, const std::string& source, GeneratorOptions& options);

/// The generation signature: everything that decides a trial's bytes except the object and
/// trial lists (seed, render options, attribute rules, model version), as sorted JSON.
std::string GenerationSignature(const GeneratorOptions& options);

}  // namespace onral::synth
