#include "data/synth/synth_config.h"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "common/atomic_file.h"
#include "common/json_strict.h"

namespace onral::synth {
namespace {

// Bump when a physical model changes the bytes for the same seed and options.
constexpr int kModelVersion =
    3;  // 2: hidden ballast, shells, backgrounds; 3: 0.3 l vessel, containers of any material

using Json = nlohmann::json;

// A value as typed, shortened for one-line messages.
std::string Shown(const Json& value) {
  std::string text = value.dump();
  if (text.size() > 40) text = text.substr(0, 37) + "...";
  return text;
}

[[noreturn]] void Fail(const std::string& where, const std::string& key, const std::string& what) {
  throw std::runtime_error(where + ": key '" + key + "': " + what);
}

void CheckKeys(const Json& object, std::initializer_list<const char*> known,
               const std::string& where, const std::string& prefix) {
  for (const auto& [key, value] : object.items()) {
    bool found = false;
    for (const char* k : known) found = found || key == k;
    if (!found) throw std::runtime_error(where + ": unknown key '" + prefix + key + "'");
  }
}

// Strict reads: nlohmann's get<int>() truncates 2.5, reads true as 1 and wraps -1 into a huge
// unsigned, each a silent surprise in a config. `prefix` is the key's parent ("render.").
void ReadInt(const Json& object, const char* key, long long min, long long max, int& field,
             const std::string& where, const std::string& prefix = "") {
  if (!object.contains(key)) return;
  const Json& v = object.at(key);
  const bool whole =
      v.is_number_integer() || (v.is_number_float() && std::isfinite(v.get<double>()) &&
                                v.get<double>() == std::floor(v.get<double>()));
  const double value = v.is_number() ? v.get<double>() : 0.0;
  if (!whole || value < static_cast<double>(min) || value > static_cast<double>(max)) {
    Fail(where, prefix + key,
         "expected a whole number in [" + std::to_string(min) + ", " + std::to_string(max) +
             "], got " + Shown(v));
  }
  field = static_cast<int>(value);
}

void ReadDouble(const Json& object, const char* key, double min, double max, bool min_open,
                double& field, const std::string& where, const std::string& prefix = "") {
  if (!object.contains(key)) return;
  const Json& v = object.at(key);
  const double value = v.is_number() ? v.get<double>() : std::nan("");
  if (!std::isfinite(value) || value < min || (min_open && value == min) || value > max) {
    std::ostringstream range;
    range << "expected a number in " << (min_open ? "(" : "[") << min << ", " << max << "], got "
          << Shown(v);
    Fail(where, prefix + key, range.str());
  }
  field = value;
}

void ReadBool(const Json& object, const char* key, bool& field, const std::string& where) {
  if (!object.contains(key)) return;
  const Json& v = object.at(key);
  if (!v.is_boolean()) Fail(where, key, "expected true or false, got " + Shown(v));
  field = v.get<bool>();
}

std::string ReadString(const Json& object, const char* key, const std::string& where) {
  const Json& v = object.at(key);
  if (!v.is_string()) Fail(where, key, "expected a string, got " + Shown(v));
  return v.get<std::string>();
}

const Json& ReadObject(const Json& root, const char* key, const std::string& where) {
  const Json& v = root.at(key);
  if (!v.is_object()) Fail(where, key, "expected an object, got " + Shown(v));
  return v;
}

ObjectProperties ReadExtraObject(const Json& entry, const GeneratorOptions& options,
                                 const std::string& where) {
  if (!entry.is_object() || !entry.contains("name") || !entry.at("name").is_string()) {
    throw std::runtime_error(where + ": every extra_objects entry needs a \"name\" string");
  }
  const std::string name = entry.at("name").get<std::string>();
  const std::string here = where + ": extra object '" + name + "'";
  CheckKeys(entry,
            {"name", "color", "shape", "size_m", "height_m", "material", "hardness", "container",
             "fill", "contents", "solid_fraction", "ballast_kg"},
            here, "");
  ObjectProperties o = SampleObject(options.seed, name);
  try {
    if (entry.contains("color")) {
      o.color = ReadString(entry, "color", here);
      o.rgb = ColorRgb(o.color);
    }
    if (entry.contains("shape")) o.shape = ShapeFromString(ReadString(entry, "shape", here));
    if (entry.contains("material"))
      o.material = MaterialFromString(ReadString(entry, "material", here));
    if (entry.contains("fill")) o.fill = FillFromString(ReadString(entry, "fill", here));
    if (entry.contains("contents"))
      o.contents = ContentsKindFromString(ReadString(entry, "contents", here));
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(here + ": " + e.what());
  }
  ReadDouble(entry, "size_m", 0.01, 0.14, true, o.size_m, here);
  if (!entry.contains("height_m") && o.shape == Shape::kSphere) o.height_m = o.size_m;
  ReadDouble(entry, "height_m", 0.01, 0.3, true, o.height_m, here);
  ReadDouble(entry, "hardness", 0.0, 1.0, false, o.hardness, here);
  ReadBool(entry, "container", o.container, here);
  ReadDouble(entry, "solid_fraction", 0.0, 1.0, false, o.solid_fraction, here);
  ReadDouble(entry, "ballast_kg", 0.0, 1.5, false, o.ballast_kg, here);
  if (o.size_m <= 0.01 || o.size_m > 0.14)
    throw std::runtime_error(here + ": size_m must be in (0.01, 0.14]");
  if (o.height_m <= 0.01 || o.height_m > 0.3)
    throw std::runtime_error(here + ": height_m must be in (0.01, 0.3]");
  if (!o.container) o.fill = Fill::kEmpty;
  UpdateMasses(o);
  return o;
}

}  // namespace

void ApplyConfigText(const std::string& text, const std::string& source,
                     GeneratorOptions& options) {
  const Json root = ParseJsonStrictly(text, source);
  if (!root.is_object()) throw std::runtime_error(source + ": expected a JSON object");
  CheckKeys(
      root,
      {"objects", "trials", "seed", "behaviors", "threads", "render", "rules", "extra_objects"},
      source, "");
  ReadInt(root, "objects", 0, 999, options.num_objects, source);
  ReadInt(root, "trials", 1, 9999, options.num_trials, source);
  if (root.contains("seed")) {
    const Json& seed = root.at("seed");
    if (!seed.is_number_unsigned() &&
        !(seed.is_number_integer() && seed.get<std::int64_t>() >= 0)) {
      Fail(source, "seed",
           "expected a whole number in [0, 18446744073709551615], got " + Shown(seed));
    }
    options.seed = seed.get<std::uint64_t>();
  }
  ReadInt(root, "threads", 1, 256, options.threads, source);
  if (root.contains("behaviors")) {
    const Json& names = root.at("behaviors");
    if (!names.is_array() || names.empty()) {
      Fail(source, "behaviors",
           "expected a non-empty array of behavior names, got " + Shown(names));
    }
    options.behaviors.clear();
    for (const Json& name : names) {
      if (!name.is_string())
        Fail(source, "behaviors", "expected behavior names, got " + Shown(name));
      Behavior behavior;
      try {
        behavior = BehaviorFromString(name.get<std::string>());
      } catch (const std::exception& e) {
        throw std::runtime_error(source + ": behaviors: " + e.what());
      }
      if (std::find(options.behaviors.begin(), options.behaviors.end(), behavior) !=
          options.behaviors.end()) {
        Fail(source, "behaviors", "'" + name.get<std::string>() + "' appears twice");
      }
      options.behaviors.push_back(behavior);
    }
  }
  if (root.contains("render")) {
    const Json& render = ReadObject(root, "render", source);
    CheckKeys(render,
              {"width", "height", "frames", "look_frames", "png_compression", "audio_rate_hz",
               "vibro_rate_hz", "cloud_points"},
              source, "render.");
    const std::string p = "render.";
    ReadInt(render, "width", 16, 4096, options.render.camera.width, source, p);
    ReadInt(render, "height", 16, 4096, options.render.camera.height, source, p);
    ReadInt(render, "frames", 2, 9999, options.render.camera.frames, source, p);
    ReadInt(render, "look_frames", 1, 9999, options.render.camera.look_frames, source, p);
    ReadInt(render, "png_compression", 0, 9, options.render.camera.png_compression, source, p);
    ReadInt(render, "audio_rate_hz", 8000, 96000, options.render.audio_rate_hz, source, p);
    ReadDouble(render, "vibro_rate_hz", 100, 10000, false, options.render.vibro_rate_hz, source, p);
    ReadInt(render, "cloud_points", 10, 1000000, options.render.cloud_points, source, p);
  }
  if (root.contains("rules")) {
    const Json& rules = ReadObject(root, "rules", source);
    CheckKeys(rules,
              {"heavy_min_kg", "light_max_kg", "soft_max_hardness", "hard_min_hardness",
               "big_min_size_m", "small_max_size_m"},
              source, "rules.");
    const std::string p = "rules.";
    AttributeRules& r = options.rules;
    ReadDouble(rules, "heavy_min_kg", 0, 100, false, r.heavy_min_kg, source, p);
    ReadDouble(rules, "light_max_kg", 0, 100, false, r.light_max_kg, source, p);
    ReadDouble(rules, "soft_max_hardness", 0, 1, false, r.soft_max_hardness, source, p);
    ReadDouble(rules, "hard_min_hardness", 0, 1, false, r.hard_min_hardness, source, p);
    ReadDouble(rules, "big_min_size_m", 0, 1, false, r.big_min_size_m, source, p);
    ReadDouble(rules, "small_max_size_m", 0, 1, false, r.small_max_size_m, source, p);
    // The opposite attributes of a pair must not both hold for one object.
    const auto ordered = [&](const char* low, double low_value, const char* high,
                             double high_value) {
      if (low_value < high_value) return;
      std::ostringstream what;
      what << source << ": key 'rules': " << low << " (" << low_value << ") must be below " << high
           << " (" << high_value << ")";
      throw std::runtime_error(what.str());
    };
    ordered("light_max_kg", r.light_max_kg, "heavy_min_kg", r.heavy_min_kg);
    ordered("soft_max_hardness", r.soft_max_hardness, "hard_min_hardness", r.hard_min_hardness);
    ordered("small_max_size_m", r.small_max_size_m, "big_min_size_m", r.big_min_size_m);
  }
  if (root.contains("extra_objects")) {
    const Json& extras = root.at("extra_objects");
    if (!extras.is_array()) throw std::runtime_error(source + ": extra_objects must be an array");
    options.extra_objects.clear();
    for (const Json& entry : extras)
      options.extra_objects.push_back(ReadExtraObject(entry, options, source));
  }
}

void ApplyConfigFile(const std::filesystem::path& path, GeneratorOptions& options) {
  std::error_code error;
  if (!std::filesystem::exists(path, error))
    throw std::runtime_error(path.string() + ": no such file");
  if (std::filesystem::is_directory(path, error))
    throw std::runtime_error(path.string() + ": is a directory");
  ApplyConfigText(ReadFile(path), path.string(), options);
}

std::string GenerationSignature(const GeneratorOptions& options) {
  Json render = {{"width", options.render.camera.width},
                 {"height", options.render.camera.height},
                 {"frames", options.render.camera.frames},
                 {"look_frames", options.render.camera.look_frames},
                 {"png_compression", options.render.camera.png_compression},
                 {"audio_rate_hz", options.render.audio_rate_hz},
                 {"vibro_rate_hz", options.render.vibro_rate_hz},
                 {"cloud_points", options.render.cloud_points}};
  Json rules = {{"heavy_min_kg", options.rules.heavy_min_kg},
                {"light_max_kg", options.rules.light_max_kg},
                {"soft_max_hardness", options.rules.soft_max_hardness},
                {"hard_min_hardness", options.rules.hard_min_hardness},
                {"big_min_size_m", options.rules.big_min_size_m},
                {"small_max_size_m", options.rules.small_max_size_m}};
  Json root = {{"generator", "onral-synth"},
               {"model_version", kModelVersion},
               {"seed", options.seed},
               {"render", render},
               {"rules", rules}};
  return root.dump(2) + "\n";
}

}  // namespace onral::synth
