// Each signal carries the property its physical model says it does, by a margin.
#include <gtest/gtest.h>

#include "data/synth/audio_synthesis.h"
#include "data/synth/behavior_motion.h"
#include "data/synth/proprioception.h"
#include "tests/synth/proxy_features.h"

namespace onral::synth {
namespace {

ObjectProperties Box(Material material, double hardness, double body_mass) {
  ObjectProperties o;
  o.name = "box";
  o.shape = Shape::kBox;
  o.size_m = 0.08;
  o.height_m = 0.08;
  o.material = material;
  o.hardness = hardness;
  o.body_mass_kg = body_mass;
  return o;
}

ObjectProperties Container(Fill fill, ContentsKind contents) {
  ObjectProperties o = Box(Material::kPlastic, 0.7, 0.08);
  o.container = true;
  o.fill = fill;
  o.contents = contents;
  o.solid_fraction = 0.5;
  UpdateMasses(o);
  return o;
}

// Mean of joint `j` over all samples, averaged over `trials` seeded trials.
double MeanEffort(Behavior behavior, const ObjectProperties& o, int joint, int trials = 5) {
  double sum = 0.0;
  std::size_t n = 0;
  for (int t = 0; t < trials; ++t) {
    Random random(100 + t);
    const Motion motion = SimulateBehavior(behavior, o, random);
    const Signal efforts = SimulateJointEfforts(motion, o, random);
    for (std::size_t r = 0; r < efforts.num_rows(); ++r, ++n) sum += efforts.at(r, joint);
  }
  return sum / n;
}

std::vector<float> Audio(Behavior behavior, const ObjectProperties& o, std::uint64_t seed) {
  Random random(seed);
  const Motion motion = SimulateBehavior(behavior, o, random);
  return SynthesizeAudio(motion, o, random, 16000);
}

// Frequency (Hz) of the strongest bin of the 4096-sample window after the tap.
double DominantTapFrequency(const ObjectProperties& o) {
  Random random(5);
  const Motion motion = SimulateBehavior(Behavior::kTap, o, random);
  const std::vector<float> audio = SynthesizeAudio(motion, o, random, 16000);
  const std::size_t start = static_cast<std::size_t>(motion.impacts.at(0).t * 16000);
  const std::vector<double> power = testing::PowerSpectrum(audio, start, 4096);
  // Skip the motor band (< 500 Hz) for the hard object, keep all for the soft thud check.
  std::size_t best = 1;
  for (std::size_t k = 1; k < power.size(); ++k) {
    if (power[k] > power[best]) best = k;
  }
  return best * 16000.0 / 4096.0;
}

double BandEnergy(const std::vector<float>& x, double low_hz, double high_hz) {
  double energy = 0.0;
  for (std::size_t start = 0; start + 1024 <= x.size(); start += 1024) {
    const std::vector<double> power = testing::PowerSpectrum(x, start, 1024);
    for (std::size_t k = 0; k < power.size(); ++k) {
      const double f = k * 16000.0 / 1024.0;
      if (f >= low_hz && f < high_hz) energy += power[k];
    }
  }
  return energy;
}

TEST(SignalsTest, LiftEffortGrowsWithWeight) {
  const ObjectProperties heavy = Box(Material::kWood, 0.8, 1.0);
  const ObjectProperties light = Box(Material::kWood, 0.8, 0.1);
  // The shoulder (j2, lever 0.55 m) carries 0.9 kg * 9.81 * 0.55 = 4.9 Nm more while held.
  EXPECT_GT(MeanEffort(Behavior::kLift, heavy, 1) - MeanEffort(Behavior::kLift, light, 1), 4.0);
  EXPECT_GT(MeanEffort(Behavior::kHold, heavy, 1) - MeanEffort(Behavior::kHold, light, 1), 4.0);
  // Pushing barely feels the weight (friction on a smooth table, lever on j1).
  EXPECT_LT(std::abs(MeanEffort(Behavior::kPush, heavy, 1, 20) -
                     MeanEffort(Behavior::kPush, light, 1, 20)),
            0.3);
  EXPECT_LT(std::abs(MeanEffort(Behavior::kPush, heavy, 0, 20) -
                     MeanEffort(Behavior::kPush, light, 0, 20)),
            0.3);
}

TEST(SignalsTest, PressResistanceFollowsHardness) {
  const ObjectProperties hard = Box(Material::kWood, 0.9, 0.2);
  const ObjectProperties soft = Box(Material::kFoam, 0.1, 0.2);
  // Pressing pushes the hand up: the shoulder effort drops by lever * force.
  EXPECT_LT(MeanEffort(Behavior::kPress, hard, 1) - MeanEffort(Behavior::kPress, soft, 1), -2.0);
  Random random(3);
  const Motion soft_press = SimulateBehavior(Behavior::kPress, soft, random);
  const Motion hard_press = SimulateBehavior(Behavior::kPress, hard, random);
  EXPECT_GT(soft_press.At(1.9).squash, 20.0 * hard_press.At(1.9).squash);
}

TEST(SignalsTest, TapOnMetalRingsHigherThanOnFoam) {
  ObjectProperties metal = Box(Material::kMetal, 0.95, 0.3);
  ObjectProperties foam = Box(Material::kFoam, 0.1, 0.05);
  const double metal_hz = DominantTapFrequency(metal);
  const double foam_hz = DominantTapFrequency(foam);
  EXPECT_NEAR(metal_hz, RingFrequency(metal), 0.05 * RingFrequency(metal));
  EXPECT_GT(metal_hz, 2000.0);
  EXPECT_LT(foam_hz, 500.0);
}

TEST(SignalsTest, ShakeAudioHearsTheContents) {
  const double empty = BandEnergy(
      Audio(Behavior::kShake, Container(Fill::kEmpty, ContentsKind::kGrains), 9), 2000, 7000);
  const double half = BandEnergy(
      Audio(Behavior::kShake, Container(Fill::kHalf, ContentsKind::kGrains), 9), 2000, 7000);
  const double full_low = BandEnergy(
      Audio(Behavior::kShake, Container(Fill::kFull, ContentsKind::kGrains), 9), 1200, 2500);
  const double empty_low = BandEnergy(
      Audio(Behavior::kShake, Container(Fill::kEmpty, ContentsKind::kGrains), 9), 1200, 2500);
  EXPECT_GT(half, 20.0 * empty);          // free grains click brightly
  EXPECT_GT(full_low, 10.0 * empty_low);  // packed grains rustle lower
  const double slosh = BandEnergy(
      Audio(Behavior::kShake, Container(Fill::kHalf, ContentsKind::kLiquid), 9), 100, 400);
  const double dry = BandEnergy(
      Audio(Behavior::kShake, Container(Fill::kEmpty, ContentsKind::kLiquid), 9), 100, 400);
  EXPECT_GT(slosh, 3.0 * dry);
  // Holding still does not rattle.
  Random random(1);
  const ObjectProperties half_grains = Container(Fill::kHalf, ContentsKind::kGrains);
  EXPECT_TRUE(SimulateBehavior(Behavior::kHold, half_grains, random).grain_hits.empty());
  EXPECT_FALSE(SimulateBehavior(Behavior::kShake, half_grains, random).grain_hits.empty());
}

TEST(SignalsTest, FingersCloseFurtherOnSmallAndSoftObjects) {
  auto final_closure = [](const ObjectProperties& o) {
    Random random(4);
    const Motion motion = SimulateBehavior(Behavior::kGrasp, o, random);
    const Signal fingers = SimulateFingers(motion, o, random);
    return fingers.at(fingers.num_rows() - 1, 0);
  };
  ObjectProperties hard = Box(Material::kWood, 0.9, 0.2);
  ObjectProperties soft = Box(Material::kFoam, 0.05, 0.05);
  ObjectProperties small = hard;
  small.size_m = 0.05;
  // Contact at (0.14 - 0.08) / 0.14 = 0.43 for the hard box.
  EXPECT_NEAR(final_closure(hard), 0.43, 0.04);
  EXPECT_GT(final_closure(soft), final_closure(hard) + 0.1);
  EXPECT_GT(final_closure(small), final_closure(hard) + 0.15);
}

TEST(SignalsTest, DropBouncesHardObjectsMore) {
  Random random(2);
  const Motion hard = SimulateBehavior(Behavior::kDrop, Box(Material::kMetal, 1.0, 0.3), random);
  const Motion soft = SimulateBehavior(Behavior::kDrop, Box(Material::kFoam, 0.05, 0.05), random);
  ASSERT_FALSE(hard.impacts.empty());
  ASSERT_FALSE(soft.impacts.empty());
  EXPECT_GT(hard.impacts.size(), soft.impacts.size());
  // Free fall from 12-18 cm: 1.5-1.9 m/s at the first impact.
  EXPECT_GT(hard.impacts[0].speed, 1.5);
  EXPECT_LT(hard.impacts[0].speed, 1.9);
}

}  // namespace
}  // namespace onral::synth
