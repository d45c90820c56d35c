#pragma once

#include <filesystem>
#include <string>
#include <string_view>

#include "plan/pomdp.h"

namespace onral::plan {

/// Parses Cassandra's .pomdp format: discount, values (reward|cost), states/actions/
/// observations as counts or names, start (distribution, uniform, a state, include:,
/// exclude:), T/O/R entries with '*' wildcards, single entries, rows and matrices, the
/// uniform and identity keywords, later entries overriding earlier ones, '#' comments.
/// R(s, a) is the expectation over s' and z of the file's R(a, s, s', z); `cost` files are
/// negated into rewards. `name` stands for the file in messages.
/// @throws onral::InputError "<name>:<line>: ..." for malformed text, std::invalid_argument
/// (from Pomdp) for rows that do not sum to 1.
Pomdp ParsePomdp(std::string_view text, const std::string& name);
Pomdp ReadPomdpFile(const std::filesystem::path& path);

/// The model as .pomdp text with full float precision (reads back to the same model).
/// The legality mask is not representable and is dropped.
std::string FormatPomdp(const Pomdp& pomdp);
/// Writes FormatPomdp() atomically.
void WritePomdpFile(const std::filesystem::path& path, const Pomdp& pomdp);

}  // namespace onral::plan
