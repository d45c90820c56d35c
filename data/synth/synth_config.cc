#include "data/synth/synth_config.h"

#include <stdexcept>

#include <nlohmann/json.hpp>

#include "common/atomic_file.h"

namespace onral::synth {
namespace {

// Bump when a physical model changes the bytes for the same seed and options.
constexpr int kModelVersion = 3;  // 2: hidden ballast, shells, backgrounds; 3: 0.3 l vessel, containers of any material

using Json = nlohmann::json;

template <typename T>
void Read(const Json& object, const char* key, T& field, const std::string& where) {
  if (!object.contains(key)) return;
  try {
    field = object.at(key).get<T>();
  } catch (const Json::exception& e) {
    throw std::runtime_error(where + ": key '" + key + "': " + e.what());
  }
}

ObjectProperties ReadExtraObject(const Json& entry, const GeneratorOptions& options,
                                 const std::string& where) {
  if (!entry.is_object() || !entry.contains("name") || !entry.at("name").is_string()) {
    throw std::runtime_error(where + ": every extra_objects entry needs a \"name\" string");
  }
  const std::string name = entry.at("name").get<std::string>();
  const std::string here = where + ": extra object '" + name + "'";
  ObjectProperties o = SampleObject(options.seed, name);
  std::string text;
  try {
    if (entry.contains("color")) {
      o.color = entry.at("color").get<std::string>();
      o.rgb = ColorRgb(o.color);
    }
    if (entry.contains("shape")) o.shape = ShapeFromString(entry.at("shape").get<std::string>());
    if (entry.contains("material")) {
      o.material = MaterialFromString(entry.at("material").get<std::string>());
    }
    if (entry.contains("fill")) o.fill = FillFromString(entry.at("fill").get<std::string>());
    if (entry.contains("contents")) {
      o.contents = ContentsKindFromString(entry.at("contents").get<std::string>());
    }
  } catch (const std::exception& e) {
    throw std::runtime_error(here + ": " + e.what());
  }
  Read(entry, "size_m", o.size_m, here);
  if (!entry.contains("height_m") && o.shape == Shape::kSphere) o.height_m = o.size_m;
  Read(entry, "height_m", o.height_m, here);
  Read(entry, "hardness", o.hardness, here);
  Read(entry, "container", o.container, here);
  Read(entry, "solid_fraction", o.solid_fraction, here);
  Read(entry, "ballast_kg", o.ballast_kg, here);
  if (o.ballast_kg < 0.0 || o.ballast_kg > 1.5) throw std::runtime_error(here + ": ballast_kg must be in [0, 1.5]");
  if (o.size_m <= 0.01 || o.size_m > 0.14) throw std::runtime_error(here + ": size_m must be in (0.01, 0.14]");
  if (o.height_m <= 0.01 || o.height_m > 0.3) throw std::runtime_error(here + ": height_m must be in (0.01, 0.3]");
  if (o.hardness < 0.0 || o.hardness > 1.0) throw std::runtime_error(here + ": hardness must be in [0, 1]");
  if (!o.container) o.fill = Fill::kEmpty;
  UpdateMasses(o);
  return o;
}

}  // namespace

void ApplyConfigText(const std::string& text, const std::string& source, GeneratorOptions& options) {
  Json root;
  try {
    root = Json::parse(text);
  } catch (const Json::parse_error& e) {
    throw std::runtime_error(source + ": not valid JSON: " + e.what());
  }
  if (!root.is_object()) throw std::runtime_error(source + ": expected a JSON object");
  static const char* kKeys[] = {"objects", "trials", "seed", "behaviors", "threads",
                                "render", "rules", "extra_objects"};
  for (const auto& [key, value] : root.items()) {
    bool known = false;
    for (const char* k : kKeys) known = known || key == k;
    if (!known) throw std::runtime_error(source + ": unknown key '" + key + "'");
  }
  Read(root, "objects", options.num_objects, source);
  Read(root, "trials", options.num_trials, source);
  Read(root, "seed", options.seed, source);
  Read(root, "threads", options.threads, source);
  if (root.contains("behaviors")) {
    std::vector<std::string> names;
    Read(root, "behaviors", names, source);
    options.behaviors.clear();
    try {
      for (const std::string& name : names) options.behaviors.push_back(BehaviorFromString(name));
    } catch (const std::exception& e) {
      throw std::runtime_error(source + ": behaviors: " + e.what());
    }
  }
  if (root.contains("render")) {
    const Json& render = root.at("render");
    const std::string where = source + ": render";
    Read(render, "width", options.render.camera.width, where);
    Read(render, "height", options.render.camera.height, where);
    Read(render, "frames", options.render.camera.frames, where);
    Read(render, "look_frames", options.render.camera.look_frames, where);
    Read(render, "png_compression", options.render.camera.png_compression, where);
    Read(render, "audio_rate_hz", options.render.audio_rate_hz, where);
    Read(render, "vibro_rate_hz", options.render.vibro_rate_hz, where);
    Read(render, "cloud_points", options.render.cloud_points, where);
  }
  if (root.contains("rules")) {
    const Json& rules = root.at("rules");
    const std::string where = source + ": rules";
    Read(rules, "heavy_min_kg", options.rules.heavy_min_kg, where);
    Read(rules, "light_max_kg", options.rules.light_max_kg, where);
    Read(rules, "soft_max_hardness", options.rules.soft_max_hardness, where);
    Read(rules, "hard_min_hardness", options.rules.hard_min_hardness, where);
    Read(rules, "big_min_size_m", options.rules.big_min_size_m, where);
    Read(rules, "small_max_size_m", options.rules.small_max_size_m, where);
  }
  if (root.contains("extra_objects")) {
    const Json& extras = root.at("extra_objects");
    if (!extras.is_array()) throw std::runtime_error(source + ": extra_objects must be an array");
    options.extra_objects.clear();
    for (const Json& entry : extras) options.extra_objects.push_back(ReadExtraObject(entry, options, source));
  }
}

void ApplyConfigFile(const std::filesystem::path& path, GeneratorOptions& options) {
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
