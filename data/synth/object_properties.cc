#include "data/synth/object_properties.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <stdexcept>

#include "data/synth/random.h"

namespace onral::synth {
namespace {

constexpr double kPi = std::numbers::pi;

struct MaterialInfo {
  Material material;
  const char* name;
  double density;  // kg/m^3 of the solid material
  double wall_m;   // container wall thickness at solid_fraction 0.5
  double hardness_low, hardness_high;
  double container_probability;
  double share;  // how often it is sampled
};

constexpr MaterialInfo kMaterials[] = {
    // Container probability is the same for every material (model version 3): with 0.75 for
    // metal and 0 for foam, tap and press (which sense material) classified full with kappa
    // 0.3-0.42 on some seeds. A foam container is a foam case with a cavity.
    {Material::kMetal, "metal", 2700.0, 0.0008, 0.90, 1.00, 0.6, 0.25},
    {Material::kPlastic, "plastic", 1000.0, 0.0020, 0.35, 0.80, 0.6, 0.30},
    {Material::kWood, "wood", 650.0, 0.0060, 0.70, 0.85, 0.6, 0.15},
    {Material::kFoam, "foam", 60.0, 0.0100, 0.05, 0.25, 0.6, 0.15},
    {Material::kFabric, "fabric", 300.0, 0.0020, 0.02, 0.15, 0.6, 0.15},
};

const MaterialInfo& Info(Material material) {
  for (const MaterialInfo& info : kMaterials) {
    if (info.material == material) return info;
  }
  throw std::logic_error("unknown material");
}

struct ColorInfo {
  const char* name;
  std::array<double, 3> rgb;
};
constexpr ColorInfo kColors[] = {
    {"red", {0.80, 0.12, 0.10}},    {"green", {0.15, 0.65, 0.20}}, {"blue", {0.12, 0.22, 0.80}},
    {"yellow", {0.88, 0.80, 0.15}}, {"white", {0.88, 0.88, 0.86}},
};

double SurfaceArea(const ObjectProperties& o) {
  const double r = o.size_m / 2.0;
  switch (o.shape) {
    case Shape::kSphere:
      return 4.0 * kPi * r * r;
    case Shape::kCylinder:
      return 2.0 * kPi * r * o.height_m + 2.0 * kPi * r * r;
    case Shape::kBox:
      return 4.0 * o.size_m * o.height_m + 2.0 * o.size_m * o.size_m;
  }
  return 0.0;
}

std::string Fixed(double value, int digits) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.*f", digits, value);
  return buffer;
}

}  // namespace

const std::vector<std::string>& AttributeNames() {
  static const std::vector<std::string> names = {
      "red",  "green", "blue",   "yellow", "white",     "heavy",   "light", "soft",
      "hard", "empty", "half",   "full",   "container", "rattles", "metal", "plastic",
      "wood", "foam",  "fabric", "big",    "small",     "round",   "box",   "cylinder"};
  return names;
}

std::vector<std::pair<std::string, bool>> AttributesOf(const ObjectProperties& o,
                                                       const AttributeRules& rules) {
  const double mass = o.mass_kg();
  std::vector<std::pair<std::string, bool>> result;
  for (const std::string& name : AttributeNames()) {
    bool value = false;
    if (name == "red" || name == "green" || name == "blue" || name == "yellow" || name == "white") {
      value = o.color == name;
    } else if (name == "heavy") {
      value = mass >= rules.heavy_min_kg;
    } else if (name == "light") {
      value = mass <= rules.light_max_kg;
    } else if (name == "soft") {
      value = o.hardness <= rules.soft_max_hardness;
    } else if (name == "hard") {
      value = o.hardness >= rules.hard_min_hardness;
    } else if (name == "empty") {
      value = o.container && o.fill == Fill::kEmpty;
    } else if (name == "half") {
      value = o.container && o.fill == Fill::kHalf;
    } else if (name == "full") {
      value = o.container && o.fill == Fill::kFull;
    } else if (name == "container") {
      value = o.container;
    } else if (name == "rattles") {
      value = o.rattles();
    } else if (name == "metal" || name == "plastic" || name == "wood" || name == "foam" ||
               name == "fabric") {
      value = ToString(o.material) == name;
    } else if (name == "big") {
      value = o.size_m >= rules.big_min_size_m;
    } else if (name == "small") {
      value = o.size_m <= rules.small_max_size_m;
    } else if (name == "round") {
      value = o.shape == Shape::kSphere;
    } else if (name == "box") {
      value = o.shape == Shape::kBox;
    } else if (name == "cylinder") {
      value = o.shape == Shape::kCylinder;
    }
    result.emplace_back(name, value);
  }
  return result;
}

double Volume(const ObjectProperties& o) {
  const double r = o.size_m / 2.0;
  switch (o.shape) {
    case Shape::kSphere:
      return 4.0 / 3.0 * kPi * r * r * r;
    case Shape::kCylinder:
      return kPi * r * r * o.height_m;
    case Shape::kBox:
      return o.size_m * o.size_m * o.height_m;
  }
  return 0.0;
}

constexpr double kVessel_m3 = 0.0003;  // 0.3 l inner vessel of every container

void UpdateMasses(ObjectProperties& o) {
  const MaterialInfo& info = Info(o.material);
  // Shells of every material weigh little next to the ballast and the contents, so weight is
  // not a function of size, shape or material (which look, grasp, tap and press perceive).
  const double wall = info.wall_m * (0.5 + o.solid_fraction);
  o.body_mass_kg = info.density * SurfaceArea(o) * wall + o.ballast_kg;
  if (o.container) {
    const double contents_density = o.contents == ContentsKind::kGrains ? 750.0 : 1000.0;
    // The contents sit in an inner vessel of one capacity (0.3 l), whatever the outer size:
    // with a cavity of 0.85 x the volume, small containers were never heavy and the fingers'
    // closure (size) classified heavy with kappa 0.5 on some seeds.
    o.contents_mass_kg = o.fill_fraction() * kVessel_m3 * contents_density;
  } else {
    o.contents_mass_kg = 0.0;
  }
  o.body_mass_kg = std::clamp(o.body_mass_kg, 0.02, 2.0);
}

ObjectProperties SampleObject(std::uint64_t master_seed, const std::string& name) {
  Random random(DeriveSeed(master_seed, {"object", name}));
  ObjectProperties o;
  o.name = name;
  const ColorInfo& color = kColors[random.Index(std::size(kColors))];
  o.color = color.name;
  for (int c = 0; c < 3; ++c) {
    o.rgb[c] = std::clamp(color.rgb[c] + random.Normal(0.0, 0.04), 0.02, 0.98);
  }
  o.gray_albedo = random.Uniform(0.35, 0.85);
  o.shape = static_cast<Shape>(random.Index(3));
  o.size_m = random.Uniform(0.05, 0.11);
  switch (o.shape) {
    case Shape::kSphere:
      o.height_m = o.size_m;
      break;
    case Shape::kCylinder:
      o.height_m = o.size_m * random.Uniform(0.9, 1.8);
      break;
    case Shape::kBox:
      o.height_m = o.size_m * random.Uniform(0.6, 1.4);
      break;
  }
  double pick = random.Uniform();
  const MaterialInfo* info = &kMaterials[0];
  for (const MaterialInfo& candidate : kMaterials) {
    info = &candidate;
    if (pick < candidate.share) break;
    pick -= candidate.share;
  }
  o.material = info->material;
  o.hardness = random.Uniform(info->hardness_low, info->hardness_high);
  o.container = random.Bernoulli(info->container_probability);
  o.fill = static_cast<Fill>(random.Index(3));
  o.contents = o.material == Material::kFabric || random.Bernoulli(0.5) ? ContentsKind::kGrains
                                                                        : ContentsKind::kLiquid;
  if (!o.container) o.fill = Fill::kEmpty;
  o.solid_fraction = random.Uniform(0.3, 1.0);
  o.texture_phase = random.Uniform();
  const double u = random.Uniform();
  o.ballast_kg = 0.6 * u * u * u;  // median 0.075 kg; above 0.25 kg for a quarter of objects
  UpdateMasses(o);
  return o;
}

std::string ObjectName(int index) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "obj_%03d", index);
  return buffer;
}

std::string ToString(Shape shape) {
  switch (shape) {
    case Shape::kSphere:
      return "sphere";
    case Shape::kCylinder:
      return "cylinder";
    case Shape::kBox:
      return "box";
  }
  return "?";
}
std::string ToString(Material material) { return Info(material).name; }
std::string ToString(Fill fill) {
  switch (fill) {
    case Fill::kEmpty:
      return "empty";
    case Fill::kHalf:
      return "half";
    case Fill::kFull:
      return "full";
  }
  return "?";
}
std::string ToString(ContentsKind kind) {
  return kind == ContentsKind::kGrains ? "grains" : "liquid";
}

Shape ShapeFromString(const std::string& text) {
  for (Shape s : {Shape::kSphere, Shape::kCylinder, Shape::kBox}) {
    if (ToString(s) == text) return s;
  }
  throw std::invalid_argument("unknown shape '" + text + "' (expected sphere, cylinder, box)");
}
Material MaterialFromString(const std::string& text) {
  for (const MaterialInfo& info : kMaterials) {
    if (text == info.name) return info.material;
  }
  throw std::invalid_argument("unknown material '" + text +
                              "' (expected metal, plastic, wood, foam, fabric)");
}
Fill FillFromString(const std::string& text) {
  for (Fill f : {Fill::kEmpty, Fill::kHalf, Fill::kFull}) {
    if (ToString(f) == text) return f;
  }
  throw std::invalid_argument("unknown fill '" + text + "' (expected empty, half, full)");
}
ContentsKind ContentsKindFromString(const std::string& text) {
  if (text == "grains") return ContentsKind::kGrains;
  if (text == "liquid") return ContentsKind::kLiquid;
  throw std::invalid_argument("unknown contents '" + text + "' (expected grains, liquid)");
}
std::array<double, 3> ColorRgb(const std::string& color) {
  for (const ColorInfo& info : kColors) {
    if (color == info.name) return info.rgb;
  }
  throw std::invalid_argument("unknown color '" + color +
                              "' (expected red, green, blue, yellow, white)");
}

std::string FormatPropertiesCsv(const std::vector<ObjectProperties>& objects) {
  std::string out =
      "object,color,r,g,b,shape,size_m,height_m,material,hardness,container,fill,contents,"
      "body_mass_kg,contents_mass_kg,mass_kg\n";
  for (const ObjectProperties& o : objects) {
    out += o.name + "," + o.color + "," + Fixed(o.rgb[0], 3) + "," + Fixed(o.rgb[1], 3) + "," +
           Fixed(o.rgb[2], 3) + "," + ToString(o.shape) + "," + Fixed(o.size_m, 4) + "," +
           Fixed(o.height_m, 4) + "," + ToString(o.material) + "," + Fixed(o.hardness, 3) + "," +
           (o.container ? "1" : "0") + "," + ToString(o.fill) + "," +
           (o.container && o.fill != Fill::kEmpty ? ToString(o.contents) : "none") + "," +
           Fixed(o.body_mass_kg, 4) + "," + Fixed(o.contents_mass_kg, 4) + "," +
           Fixed(o.mass_kg(), 4) + "\n";
  }
  return out;
}

std::string FormatLabelsCsv(const std::vector<ObjectProperties>& objects,
                            const AttributeRules& rules) {
  std::vector<const ObjectProperties*> sorted;
  for (const ObjectProperties& o : objects) sorted.push_back(&o);
  std::sort(sorted.begin(), sorted.end(),
            [](const ObjectProperties* a, const ObjectProperties* b) { return a->name < b->name; });
  std::string out = "object,attribute,value\n";
  for (const ObjectProperties* o : sorted) {
    auto attributes = AttributesOf(*o, rules);
    std::sort(attributes.begin(), attributes.end());
    for (const auto& [name, value] : attributes) {
      out += o->name + "," + name + "," + (value ? "1" : "0") + "\n";
    }
  }
  return out;
}

}  // namespace onral::synth
