#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "plan/pomdp.h"

namespace onral::plan {

/// Rows of T and O and the start distribution may sum to 1 within this absolute tolerance
/// (files written with 6 digits, like SARSOP's TagAvoid.pomdp, are off by 1e-6): a row off
/// by more than Pomdp::kTolerance but within this is divided by its sum, with a warning.
inline constexpr double kRowSumTolerance = 1e-5;
/// The most states, actions or observations a file may declare.
inline constexpr std::uint64_t kMaxCount = 1'000'000;
/// The most entries |S|*|A|*|S| (T) or |S|*|A|*|O| (O) a file may need: the parser holds both
/// dense, 8 bytes an entry (2 GB each at the limit; RockSample 5x7's T needs 1.2e8). Larger
/// models are rejected before anything of their size is allocated.
inline constexpr std::uint64_t kMaxTableEntries = 250'000'000;

/// Parses Cassandra's .pomdp format: discount, values (reward|cost), states/actions/
/// observations as counts or names, start (distribution, uniform, a state, include:,
/// exclude:), T/O/R entries with '*' wildcards, single entries, rows and matrices, the
/// uniform and identity keywords, later entries overriding earlier ones, '#' comments.
/// R(s, a) is the expectation over s' and z of the file's R(a, s, s', z); `cost` files are
/// negated into rewards. `name` stands for the file in messages. Rows renormalised within
/// kRowSumTolerance are reported in one line appended to `warnings` (when given).
/// @throws onral::InputError "<name>:<line>: ..." for malformed text, counts that are not
/// positive or exceed kMaxCount, sizes beyond kMaxTableEntries, probabilities outside [0, 1],
/// rewards that are not finite or exceed Pomdp::kMaxRewardMagnitude, rows that do not sum to 1 (the
/// line that last set the row), and (std::invalid_argument, from Pomdp) any other inconsistency.
Pomdp ParsePomdp(std::string_view text, const std::string& name,
                 std::vector<std::string>* warnings = nullptr);
Pomdp ReadPomdpFile(const std::filesystem::path& path,
                    std::vector<std::string>* warnings = nullptr);

/// Checks that `path` names a readable file. @throws onral::InputError "<path>: is a
/// directory" or "<path>: cannot open".
void CheckInputFile(const std::filesystem::path& path);
/// CheckInputFile(), then the whole file.
std::string ReadInputFile(const std::filesystem::path& path);

/// The model as .pomdp text with full float precision (reads back to the same model).
/// The legality mask is not representable and is dropped.
std::string FormatPomdp(const Pomdp& pomdp);
/// Writes FormatPomdp() atomically.
void WritePomdpFile(const std::filesystem::path& path, const Pomdp& pomdp);

}  // namespace onral::plan
