#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace onral {

/// Parses JSON text read from `name` (a file name, for messages), refusing what nlohmann
/// accepts silently: a key given twice in one object (it keeps the last).
/// @throws InputError "name:line:column: not valid JSON: <what>" or
/// "name: key 'a.b' appears twice (JSON keeps only the last one)" (the dotted path of the key;
/// "[]" stands for an array level).
nlohmann::json ParseJsonStrictly(const std::string& text, const std::string& name);

/// `value` as an integer in [lo, hi]: a JSON integer, not a float or an integer out of range
/// (which nlohmann's get<int>() would cast unchecked). @throws std::runtime_error
/// "<what>: not an integer" or "<what>: <v> is not in [lo, hi]".
long long JsonInteger(const nlohmann::json& value, const std::string& what, long long lo,
                      long long hi);

/// JsonInteger() within int's range.
int JsonInt(const nlohmann::json& value, const std::string& what);

/// An array of JsonInt()s. @throws std::runtime_error "<what>: not an array" and JsonInt()'s.
std::vector<int> JsonInts(const nlohmann::json& value, const std::string& what);

}  // namespace onral
