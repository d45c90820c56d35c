// The end-to-end expectations, checked here with stand-in features and a k-NN
// (proxy_features.h): each property is learnable from the behavior that carries it and near
// chance from behaviors that should not carry it.
#include <gtest/gtest.h>

#include <functional>
#include <iostream>

#include "data/synth/audio_synthesis.h"
#include "data/synth/camera_frames.h"
#include "data/synth/object_properties.h"
#include "data/synth/proprioception.h"
#include "data/synth/recording_generator.h"
#include "tests/synth/proxy_features.h"

namespace onral::synth {
namespace {

using testing::Example;

constexpr int kObjects = 30;
constexpr int kTrials = 5;
constexpr std::uint64_t kSeed = 1;

enum class Modality { kColor, kHaptics, kAudio };

// Features of every (object, trial) for one behavior and modality, computed once.
const std::vector<std::vector<std::vector<double>>>& Features(Behavior behavior,
                                                              Modality modality) {
  static std::map<std::pair<Behavior, Modality>, std::vector<std::vector<std::vector<double>>>>
      cache;
  auto& entry = cache[{behavior, modality}];
  if (!entry.empty()) return entry;
  const RenderOptions render;
  for (int i = 1; i <= kObjects; ++i) {
    const ObjectProperties object = SampleObject(kSeed, ObjectName(i));
    std::vector<std::vector<double>> trials;
    for (int trial = 1; trial <= kTrials; ++trial) {
      const std::uint64_t trial_seed =
          DeriveSeed(kSeed, {"trial", object.name, ToString(behavior), std::to_string(trial)});
      Random motion_random(DeriveSeed(trial_seed, {"motion"}));
      const Motion motion = SimulateBehavior(behavior, object, motion_random);
      switch (modality) {
        case Modality::kColor: {
          Random random(DeriveSeed(trial_seed, {"camera"}));
          trials.push_back(testing::ColorHistogram(
              RenderFrames(motion, object, random, render.camera, behavior == Behavior::kLook)));
          break;
        }
        case Modality::kHaptics: {
          Random random(DeriveSeed(trial_seed, {"haptics"}));
          trials.push_back(testing::SignalBins(SimulateJointEfforts(motion, object, random)));
          break;
        }
        case Modality::kAudio: {
          Random random(DeriveSeed(trial_seed, {"audio"}));
          trials.push_back(
              testing::StftBins(SynthesizeAudio(motion, object, random, render.audio_rate_hz)));
          break;
        }
      }
    }
    entry.push_back(std::move(trials));
  }
  return entry;
}

double Kappa(Behavior behavior, Modality modality, const std::string& attribute) {
  const auto& features = Features(behavior, modality);
  std::vector<Example> examples;
  for (int i = 1; i <= kObjects; ++i) {
    bool label = false;
    for (const auto& [name, value] : AttributesOf(SampleObject(kSeed, ObjectName(i)))) {
      if (name == attribute) label = value;
    }
    for (const auto& f : features[i - 1]) examples.push_back({i, f, label});
  }
  const double kappa = testing::LeaveOneObjectOutKappa(examples, modality != Modality::kColor);
  std::cerr << attribute << " from " << ToString(behavior) << "/"
            << (modality == Modality::kColor     ? "color"
                : modality == Modality::kHaptics ? "haptics"
                                                 : "audio")
            << ": kappa " << kappa << "\n";
  return kappa;
}

TEST(LearnabilityTest, LookColorCarriesRedAndNothingElseDoes) {
  EXPECT_GE(Kappa(Behavior::kLook, Modality::kColor, "red"), 0.8);
  EXPECT_LT(Kappa(Behavior::kPush, Modality::kColor, "red"), 0.3);  // monochrome camera
  EXPECT_LT(Kappa(Behavior::kLift, Modality::kHaptics, "red"), 0.3);
  EXPECT_LT(Kappa(Behavior::kShake, Modality::kAudio, "red"), 0.3);
}

TEST(LearnabilityTest, LiftEffortCarriesHeavyAndPropertyFreeBehaviorsDoNot) {
  EXPECT_GE(Kappa(Behavior::kLift, Modality::kHaptics, "heavy"), 0.7);
  EXPECT_GE(Kappa(Behavior::kHold, Modality::kHaptics, "heavy"), 0.7);
  EXPECT_LT(Kappa(Behavior::kLook, Modality::kColor, "heavy"), 0.3);
  EXPECT_LT(Kappa(Behavior::kPush, Modality::kHaptics, "heavy"), 0.3);
  EXPECT_LT(Kappa(Behavior::kPoke, Modality::kHaptics, "heavy"), 0.3);
  EXPECT_LT(Kappa(Behavior::kGrasp, Modality::kHaptics, "heavy"), 0.3);
}

TEST(LearnabilityTest, ShakeAudioCarriesFullAndPropertyFreeBehaviorsDoNot) {
  EXPECT_GE(Kappa(Behavior::kShake, Modality::kAudio, "full"), 0.7);
  EXPECT_LT(Kappa(Behavior::kLook, Modality::kColor, "full"), 0.3);
  EXPECT_LT(Kappa(Behavior::kPush, Modality::kHaptics, "full"), 0.3);
  EXPECT_LT(Kappa(Behavior::kPoke, Modality::kAudio, "full"), 0.3);
  EXPECT_LT(Kappa(Behavior::kPress, Modality::kHaptics, "full"), 0.3);
}

TEST(LearnabilityTest, PressAndTapCarryHardness) {
  EXPECT_GE(Kappa(Behavior::kPress, Modality::kHaptics, "soft"), 0.6);
  EXPECT_GE(Kappa(Behavior::kTap, Modality::kAudio, "metal"), 0.6);
}

}  // namespace
}  // namespace onral::synth
