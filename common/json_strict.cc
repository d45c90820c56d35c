#include "common/json_strict.h"

#include <cstdint>
#include <limits>
#include <set>
#include <stdexcept>
#include <vector>

#include "common/csv.h"

namespace onral {
namespace {

using Json = nlohmann::json;

// The parser callback that throws on a key given twice in one object.
class DuplicateKeyCheck {
 public:
  explicit DuplicateKeyCheck(const std::string& name) : name_(name) {}

  bool operator()(int /*depth*/, Json::parse_event_t event, Json& parsed) {
    switch (event) {
      case Json::parse_event_t::object_start:
        frames_.push_back({true, {}, {}});
        break;
      case Json::parse_event_t::array_start:
        frames_.push_back({false, {}, {}});
        break;
      case Json::parse_event_t::object_end:
      case Json::parse_event_t::array_end:
        if (!frames_.empty()) frames_.pop_back();
        break;
      case Json::parse_event_t::key: {
        Frame& frame = frames_.back();
        frame.last_key = parsed.get<std::string>();
        if (!frame.keys.insert(frame.last_key).second) {
          throw InputError(name_ + ": key '" + Path() +
                           "' appears twice (JSON keeps only the last one)");
        }
        break;
      }
      case Json::parse_event_t::value:
        break;
    }
    return true;
  }

 private:
  struct Frame {
    bool is_object;
    std::set<std::string> keys;
    std::string last_key;
  };

  // Dotted path of the key just read ("solver.max_seconds"; "[]" for an array level).
  std::string Path() const {
    std::string path;
    for (const Frame& frame : frames_) {
      if (frame.is_object) {
        path += (path.empty() ? "" : ".") + frame.last_key;
      } else {
        path += "[]";
      }
    }
    return path;
  }

  const std::string& name_;
  std::vector<Frame> frames_;
};

}  // namespace

Json ParseJsonStrictly(const std::string& text, const std::string& name) {
  try {
    return Json::parse(text, DuplicateKeyCheck(name));
  } catch (const Json::parse_error& e) {
    // nlohmann: "[json.exception.parse_error.101] parse error at line 3, column 5: <what>";
    // the line and column are recomputed from the byte offset, which every parse error has.
    std::string what = e.what();
    const auto column = what.find("column ");
    const auto colon = column == std::string::npos ? std::string::npos : what.find(": ", column);
    if (colon != std::string::npos) what = what.substr(colon + 2);
    std::size_t line = 1, column_number = 1;
    for (std::size_t i = 0; i + 1 < e.byte && i < text.size(); ++i) {
      if (text[i] == '\n') {
        ++line;
        column_number = 1;
      } else {
        ++column_number;
      }
    }
    throw InputError(name + ":" + std::to_string(line) + ":" + std::to_string(column_number) +
                     ": not valid JSON: " + what);
  }
}

long long JsonInteger(const Json& value, const std::string& what, long long lo, long long hi) {
  if (!value.is_number_integer()) throw std::runtime_error(what + ": not an integer");
  if (value.is_number_unsigned()) {
    const auto u = value.get<std::uint64_t>();
    if (hi < 0 || u > static_cast<std::uint64_t>(hi))
      throw std::runtime_error(what + ": " + std::to_string(u) + " is not in [" +
                               std::to_string(lo) + ", " + std::to_string(hi) + "]");
    return static_cast<long long>(u);
  }
  const auto v = value.get<std::int64_t>();
  if (v < lo || v > hi)
    throw std::runtime_error(what + ": " + std::to_string(v) + " is not in [" + std::to_string(lo) +
                             ", " + std::to_string(hi) + "]");
  return v;
}

int JsonInt(const Json& value, const std::string& what) {
  return static_cast<int>(
      JsonInteger(value, what, std::numeric_limits<int>::min(), std::numeric_limits<int>::max()));
}

std::vector<int> JsonInts(const Json& value, const std::string& what) {
  if (!value.is_array()) throw std::runtime_error(what + ": not an array");
  std::vector<int> out;
  for (const auto& v : value) out.push_back(JsonInt(v, what));
  return out;
}

}  // namespace onral
