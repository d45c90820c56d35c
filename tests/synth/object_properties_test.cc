#include "data/synth/object_properties.h"

#include <gtest/gtest.h>

#include <map>

#include "data/synth/random.h"

namespace onral::synth {
namespace {

std::map<std::string, bool> Labels(const ObjectProperties& o) {
  std::map<std::string, bool> labels;
  for (const auto& [name, value] : AttributesOf(o)) labels[name] = value;
  return labels;
}

ObjectProperties RedMetalCan() {
  ObjectProperties o;
  o.name = "can";
  o.color = "red";
  o.shape = Shape::kCylinder;
  o.size_m = 0.066;
  o.height_m = 0.12;
  o.material = Material::kMetal;
  o.hardness = 0.95;
  o.container = true;
  o.fill = Fill::kFull;
  o.contents = ContentsKind::kLiquid;
  o.solid_fraction = 0.5;
  UpdateMasses(o);
  return o;
}

TEST(ObjectPropertiesTest, LabelsFollowTheProperties) {
  const ObjectProperties can = RedMetalCan();
  // Liquid in the 0.3 l inner vessel: 0.0003 m^3 * 1000 kg/m^3 = 0.3 kg; the shell:
  // 2700 kg/m^3 * (pi * 0.066 * 0.12 + 2 * pi * 0.033^2) m^2 * 0.0008 m * (0.5 + 0.5) = 0.0883 kg.
  EXPECT_NEAR(can.contents_mass_kg, 0.3, 1e-12);
  EXPECT_NEAR(can.body_mass_kg,
              2700.0 * (3.14159265 * 0.066 * 0.12 + 2 * 3.14159265 * 0.033 * 0.033) * 0.0008, 1e-3);
  auto labels = Labels(can);
  EXPECT_TRUE(labels["red"]);
  EXPECT_FALSE(labels["blue"]);
  EXPECT_FALSE(labels["green"]);
  EXPECT_TRUE(labels["heavy"]);
  EXPECT_FALSE(labels["light"]);
  EXPECT_TRUE(labels["hard"]);
  EXPECT_FALSE(labels["soft"]);
  EXPECT_TRUE(labels["full"]);
  EXPECT_FALSE(labels["empty"]);
  EXPECT_TRUE(labels["container"]);
  EXPECT_FALSE(labels["rattles"]);  // liquid sloshes, grains rattle
  EXPECT_TRUE(labels["metal"]);
  EXPECT_FALSE(labels["plastic"]);
  EXPECT_TRUE(labels["cylinder"]);
  EXPECT_EQ(labels.size(), AttributeNames().size());

  ObjectProperties empty = can;
  empty.fill = Fill::kEmpty;
  UpdateMasses(empty);
  labels = Labels(empty);
  EXPECT_TRUE(labels["empty"]);
  EXPECT_FALSE(labels["full"]);
  EXPECT_TRUE(labels["light"]) << empty.mass_kg();
  EXPECT_FALSE(labels["heavy"]);

  ObjectProperties plush;
  plush.color = "blue";
  plush.material = Material::kFabric;
  plush.hardness = 0.05;
  plush.container = false;
  labels = Labels(plush);
  EXPECT_TRUE(labels["soft"]);
  EXPECT_TRUE(labels["blue"]);
  EXPECT_FALSE(labels["empty"]);  // a solid plush toy is neither empty nor full
  EXPECT_FALSE(labels["full"]);
  EXPECT_FALSE(labels["container"]);
}

TEST(ObjectPropertiesTest, SampledObjectDependsOnlyOnSeedAndName) {
  const ObjectProperties a = SampleObject(7, "obj_003");
  const ObjectProperties b = SampleObject(7, "obj_003");
  const ObjectProperties c = SampleObject(8, "obj_003");
  EXPECT_EQ(FormatPropertiesCsv({a}), FormatPropertiesCsv({b}));
  EXPECT_NE(FormatPropertiesCsv({a}), FormatPropertiesCsv({c}));
}

TEST(ObjectPropertiesTest, SampledObjectsAreConsistent) {
  for (int i = 1; i <= 200; ++i) {
    const ObjectProperties o = SampleObject(1, ObjectName(i));
    EXPECT_GE(o.size_m, 0.05);
    EXPECT_LE(o.size_m, 0.11);
    EXPECT_GE(o.hardness, 0.0);
    EXPECT_LE(o.hardness, 1.0);
    if (!o.container) {
      EXPECT_EQ(o.fill, Fill::kEmpty);
    }
    if (o.fill == Fill::kEmpty) {
      EXPECT_EQ(o.contents_mass_kg, 0.0);
    }
    EXPECT_GE(o.body_mass_kg, o.ballast_kg);
    EXPECT_LE(o.ballast_kg, 0.6);
    EXPECT_GT(o.mass_kg(), 0.0);
  }
}

TEST(ObjectPropertiesTest, LabelsCsvIsSortedWithHeader) {
  ObjectProperties b = RedMetalCan();
  b.name = "b";
  ObjectProperties a = RedMetalCan();
  a.name = "a";
  const std::string csv = FormatLabelsCsv({b, a});
  EXPECT_EQ(csv.substr(0, csv.find('\n')), "object,attribute,value");
  EXPECT_LT(csv.find("\na,"), csv.find("\nb,"));
  EXPECT_NE(csv.find("\na,red,1\n"), std::string::npos);
  EXPECT_NE(csv.find("\na,blue,0\n"), std::string::npos);
  // Within an object, attributes are alphabetical: big before blue.
  EXPECT_LT(csv.find("\na,big,"), csv.find("\na,blue,"));
}

TEST(ObjectPropertiesTest, UnknownNamesAreRejectedWithTheAcceptedValues) {
  try {
    MaterialFromString("glass");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(),
                 "unknown material 'glass' (expected metal, plastic, wood, foam, fabric)");
  }
  EXPECT_THROW(ColorRgb("purple"), std::invalid_argument);
  EXPECT_EQ(ShapeFromString("box"), Shape::kBox);
  EXPECT_EQ(ObjectName(7), "obj_007");
}

TEST(RandomTest, DerivedSeedsSeparateEveryPart) {
  EXPECT_EQ(DeriveSeed(1, {"a", "b"}), DeriveSeed(1, {"a", "b"}));
  EXPECT_NE(DeriveSeed(1, {"a", "b"}), DeriveSeed(2, {"a", "b"}));
  EXPECT_NE(DeriveSeed(1, {"ab", "c"}), DeriveSeed(1, {"a", "bc"}));
  EXPECT_NE(DeriveSeed(1, {"a", "b"}), DeriveSeed(1, {"b", "a"}));
}

TEST(RandomTest, UniformAndNormalHaveTheirMoments) {
  Random random(42);
  double sum = 0, sum_normal = 0, sq_normal = 0;
  constexpr int kN = 200000;
  for (int i = 0; i < kN; ++i) {
    const double u = random.Uniform();
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
    sum += u;
    const double x = random.Normal(2.0, 3.0);
    sum_normal += x;
    sq_normal += x * x;
  }
  EXPECT_NEAR(sum / kN, 0.5, 0.005);
  const double mean = sum_normal / kN;
  EXPECT_NEAR(mean, 2.0, 0.03);
  EXPECT_NEAR(std::sqrt(sq_normal / kN - mean * mean), 3.0, 0.03);
}

}  // namespace
}  // namespace onral::synth
