#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace onral::synth {

enum class Shape { kSphere, kCylinder, kBox };
enum class Material { kMetal, kPlastic, kWood, kFoam, kFabric };
/// How full a container is: empty, half, full. Non-containers are kEmpty with no cavity.
enum class Fill { kEmpty, kHalf, kFull };
/// What is inside a container: grains rattle (beans, beads), liquid sloshes without rattling.
enum class ContentsKind { kGrains, kLiquid };

/// The latent physical properties of one object: the ground truth every signal is rendered
/// from and every attribute follows from.
struct ObjectProperties {
  std::string name;
  std::string color;            // red, green, blue, yellow, white
  std::array<double, 3> rgb{};  // albedo in [0, 1] (R, G, B)
  double gray_albedo = 0.5;     // brightness in the monochrome camera, independent of hue
  Shape shape = Shape::kBox;
  double size_m = 0.08;    // diameter (sphere, cylinder) or edge (box), meters
  double height_m = 0.08;  // cylinder and box height
  Material material = Material::kPlastic;
  double hardness = 0.5;   // 0 (plush) .. 1 (steel): contact stiffness
  bool container = false;  // hollow with a closed cavity
  Fill fill = Fill::kEmpty;
  ContentsKind contents = ContentsKind::kGrains;
  double solid_fraction = 0.5;  // wall thickness factor (0.5 + solid_fraction) x material wall
  double ballast_kg = 0.0;      // hidden weight inside (sampled: independent of every
                                // visible property, so only weighing reveals it)
  double body_mass_kg = 0.1;
  double contents_mass_kg = 0.0;
  double texture_phase = 0.0;  // where the label stripe sits (per object)

  double mass_kg() const { return body_mass_kg + contents_mass_kg; }
  double fill_fraction() const {
    return fill == Fill::kEmpty ? 0.0 : fill == Fill::kHalf ? 0.5 : 1.0;
  }
  bool rattles() const {
    return container && fill != Fill::kEmpty && contents == ContentsKind::kGrains;
  }
};

/// Attribute thresholds: an attribute is a fixed function of the properties.
struct AttributeRules {
  double heavy_min_kg = 0.25;
  double light_max_kg = 0.08;
  double soft_max_hardness = 0.4;
  double hard_min_hardness = 0.6;
  double big_min_size_m = 0.09;
  double small_max_size_m = 0.065;
};

/// The attributes written to labels.csv, in order.
const std::vector<std::string>& AttributeNames();

/// (attribute, value) for every name of AttributeNames(): every object is labeled for all.
std::vector<std::pair<std::string, bool>> AttributesOf(const ObjectProperties& object,
                                                       const AttributeRules& rules = {});

/// The object named `name` under `master_seed`: its properties depend on the name only, not on
/// how many other objects exist, so adding objects later keeps the earlier ones.
ObjectProperties SampleObject(std::uint64_t master_seed, const std::string& name);

/// Recomputes the masses: every object is a closed shell (material density x surface x wall)
/// plus its hidden ballast; a container adds its contents, fill x cavity (0.85 of the volume,
/// at most 0.4 l: an inner vessel) x contents density.
void UpdateMasses(ObjectProperties& object);

/// "obj_001" for index 1.
std::string ObjectName(int index);

std::string ToString(Shape shape);
std::string ToString(Material material);
std::string ToString(Fill fill);
std::string ToString(ContentsKind kind);
/// @throws std::invalid_argument naming the accepted values.
Shape ShapeFromString(const std::string& text);
Material MaterialFromString(const std::string& text);
Fill FillFromString(const std::string& text);
ContentsKind ContentsKindFromString(const std::string& text);
/// Nominal albedo of a color name. @throws std::invalid_argument for an unknown color.
std::array<double, 3> ColorRgb(const std::string& color);

/// Object volume and the cavity's inner volume (0 for solid objects), cubic meters.
double Volume(const ObjectProperties& object);
double CavityVolume(const ObjectProperties& object);

/// properties.csv: one row per object with every latent property (the ground truth).
std::string FormatPropertiesCsv(const std::vector<ObjectProperties>& objects);
/// labels.csv: header object,attribute,value; rows by object, then attribute.
std::string FormatLabelsCsv(const std::vector<ObjectProperties>& objects,
                            const AttributeRules& rules = {});

}  // namespace onral::synth
