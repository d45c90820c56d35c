#pragma once

#include <nlohmann/json.hpp>
#include <string>

namespace onral {

/// Parses JSON text read from `name` (a file name, for messages), refusing what nlohmann
/// accepts silently: a key given twice in one object (it keeps the last).
/// @throws InputError "name:line:column: not valid JSON: <what>" or
/// "name: key 'a.b' appears twice (JSON keeps only the last one)" (the dotted path of the key;
/// "[]" stands for an array level).
nlohmann::json ParseJsonStrictly(const std::string& text, const std::string& name);

}  // namespace onral
