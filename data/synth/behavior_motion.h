#pragma once

#include <string>
#include <vector>

#include "data/synth/object_properties.h"
#include "data/synth/random.h"

namespace onral::synth {

/// The paper's behavior names (CY101's lift_slow = lift, low_drop = drop, crush = press).
enum class Behavior { kLook, kGrasp, kLift, kHold, kShake, kDrop, kPush, kTap, kPoke, kPress };

const std::vector<Behavior>& AllBehaviors();
std::string ToString(Behavior behavior);
/// @throws std::invalid_argument naming the accepted names.
Behavior BehaviorFromString(const std::string& text);

/// One control tick of a behavior: where the hand and the object are and what touches what.
/// Coordinates in meters: x along the table (to the camera's right), z up from the table top.
struct MotionSample {
  double t = 0;
  double object_x = 0, object_z = 0;  // bottom center of the object
  double object_tilt = 0;             // radians, about the camera axis
  double squash = 0;                  // vertical compression of the object, fraction of height
  double hand_x = 0, hand_z = 0.35;   // fingertip position
  double hand_vx = 0, hand_vz = 0;    // hand velocity (m/s)
  double hand_ax = 0, hand_az = 0;    // hand acceleration (m/s^2)
  bool held = false;                  // the object hangs in the gripper
  double grip_command = 0;            // 0 open .. 1 commanded closed
  double contact_force_z = 0;         // N, finger pressing down on the object (press, tap)
  double contact_force_x = 0;         // N, finger pushing the object sideways (push, poke)
  bool in_view = false;               // the hand is inside the camera frame
};

enum class ImpactKind { kObjectOnTable, kFingerOnObject };

/// A collision: its time, the closing speed and who hits whom (renders sound and vibration).
struct Impact {
  double t = 0;
  double speed = 0;  // m/s
  ImpactKind kind = ImpactKind::kObjectOnTable;
};

/// One grain of the contents striking the container wall (rattle): free grains of a half-full
/// container hit hard and sparsely; packed grains of a full one rub densely and quietly.
struct GrainHit {
  double t = 0;
  double amplitude = 0;  // relative, 0..1
  bool packed = false;
};

/// The kinematics and contacts of one trial at `rate_hz`, with per-trial variation in timing
/// and amplitude (the robot never repeats a motion exactly).
struct Motion {
  Behavior behavior = Behavior::kLook;
  double rate_hz = 100.0;
  double duration_s = 0;
  std::vector<MotionSample> samples;
  std::vector<Impact> impacts;
  std::vector<GrainHit> grain_hits;  // rattling contents (grains) only
  double shake_frequency_hz = 0;     // shake only

  /// Linear interpolation of the samples at time t (clamped to the ends).
  MotionSample At(double t) const;
};

/// Contact stiffness of the object's surface (N/m) from its hardness.
double ContactStiffness(const ObjectProperties& object);

/// Simulates one trial of `behavior` on `object`; every random choice comes from `random`.
Motion SimulateBehavior(Behavior behavior, const ObjectProperties& object, Random& random);

}  // namespace onral::synth
