#include "data/synth/behavior_motion.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <numbers>
#include <stdexcept>

namespace onral::synth {
namespace {

constexpr double kGravity = 9.81;
constexpr double kFingerMass = 0.3;      // kg, effective mass of the tapping finger
constexpr double kFingerSpring = 150.0;  // N/m, compliance of the poking fingertip
constexpr double kViewTop = 0.45;        // m above the table: the top of the camera frame

// Minimum-jerk profile: 0 at u <= 0, 1 at u >= 1.
double MinJerk(double u) {
  u = std::clamp(u, 0.0, 1.0);
  return u * u * u * (10.0 + u * (-15.0 + 6.0 * u));
}

double Ramp(double t, double start, double duration) {
  return std::clamp((t - start) / duration, 0.0, 1.0);
}

// Fills velocities and accelerations of the hand by central differences.
void Differentiate(Motion& motion) {
  auto& s = motion.samples;
  const double dt = 1.0 / motion.rate_hz;
  const std::size_t n = s.size();
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t a = i == 0 ? 0 : i - 1;
    const std::size_t b = i + 1 == n ? i : i + 1;
    const double span = (b - a) * dt;
    s[i].hand_vx = span > 0 ? (s[b].hand_x - s[a].hand_x) / span : 0.0;
    s[i].hand_vz = span > 0 ? (s[b].hand_z - s[a].hand_z) / span : 0.0;
  }
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t a = i == 0 ? 0 : i - 1;
    const std::size_t b = i + 1 == n ? i : i + 1;
    const double span = (b - a) * dt;
    s[i].hand_ax = span > 0 ? (s[b].hand_vx - s[a].hand_vx) / span : 0.0;
    s[i].hand_az = span > 0 ? (s[b].hand_vz - s[a].hand_vz) / span : 0.0;
    s[i].in_view = s[i].hand_z < kViewTop;
  }
}

Motion Sampled(Behavior behavior, double duration, const std::function<void(MotionSample&)>& fill) {
  Motion motion;
  motion.behavior = behavior;
  motion.duration_s = duration;
  const int n = static_cast<int>(std::lround(duration * motion.rate_hz)) + 1;
  motion.samples.resize(n);
  for (int i = 0; i < n; ++i) {
    motion.samples[i].t = i / motion.rate_hz;
    fill(motion.samples[i]);
  }
  Differentiate(motion);
  return motion;
}

// Mean over one control tick of a half-sine contact force pulse starting at t0 lasting tau.
double PulseMean(double tick_start, double dt, double t0, double tau, double peak) {
  constexpr int kSteps = 20;
  double sum = 0.0;
  for (int k = 0; k < kSteps; ++k) {
    const double t = tick_start + (k + 0.5) * dt / kSteps;
    if (t >= t0 && t < t0 + tau) sum += peak * std::sin(std::numbers::pi * (t - t0) / tau);
  }
  return sum / kSteps;
}

}  // namespace

const std::vector<Behavior>& AllBehaviors() {
  static const std::vector<Behavior> all = {
      Behavior::kLook, Behavior::kGrasp, Behavior::kLift, Behavior::kHold, Behavior::kShake,
      Behavior::kDrop, Behavior::kPush,  Behavior::kTap,  Behavior::kPoke, Behavior::kPress};
  return all;
}

std::string ToString(Behavior behavior) {
  switch (behavior) {
    case Behavior::kLook:
      return "look";
    case Behavior::kGrasp:
      return "grasp";
    case Behavior::kLift:
      return "lift";
    case Behavior::kHold:
      return "hold";
    case Behavior::kShake:
      return "shake";
    case Behavior::kDrop:
      return "drop";
    case Behavior::kPush:
      return "push";
    case Behavior::kTap:
      return "tap";
    case Behavior::kPoke:
      return "poke";
    case Behavior::kPress:
      return "press";
  }
  return "?";
}

Behavior BehaviorFromString(const std::string& text) {
  for (Behavior b : AllBehaviors()) {
    if (ToString(b) == text) return b;
  }
  throw std::invalid_argument("unknown behavior '" + text +
                              "' (expected look, grasp, lift, hold, shake, drop, push, tap, "
                              "poke, press)");
}

MotionSample Motion::At(double t) const {
  if (samples.empty()) return {};
  const double position = std::clamp(t * rate_hz, 0.0, static_cast<double>(samples.size() - 1));
  const std::size_t i = static_cast<std::size_t>(position);
  if (i + 1 >= samples.size()) return samples.back();
  const double w = position - i;
  const MotionSample& a = samples[i];
  const MotionSample& b = samples[i + 1];
  MotionSample m = w < 0.5 ? a : b;  // discrete fields from the nearer tick
  auto mix = [w](double x, double y) { return x + w * (y - x); };
  m.t = t;
  m.object_x = mix(a.object_x, b.object_x);
  m.object_z = mix(a.object_z, b.object_z);
  m.object_tilt = mix(a.object_tilt, b.object_tilt);
  m.squash = mix(a.squash, b.squash);
  m.hand_x = mix(a.hand_x, b.hand_x);
  m.hand_z = mix(a.hand_z, b.hand_z);
  m.hand_vx = mix(a.hand_vx, b.hand_vx);
  m.hand_vz = mix(a.hand_vz, b.hand_vz);
  m.hand_ax = mix(a.hand_ax, b.hand_ax);
  m.hand_az = mix(a.hand_az, b.hand_az);
  m.grip_command = mix(a.grip_command, b.grip_command);
  m.contact_force_x = mix(a.contact_force_x, b.contact_force_x);
  m.contact_force_z = mix(a.contact_force_z, b.contact_force_z);
  return m;
}

double ContactStiffness(const ObjectProperties& object) {
  return 200.0 * std::pow(300.0, std::clamp(object.hardness, 0.0, 1.0));
}

namespace {

// Hand height at which the gripper closes on the object.
double GraspHeight(const ObjectProperties& o) { return std::min(0.5 * o.height_m, 0.05); }

Motion LookMotion() {
  return Sampled(Behavior::kLook, 0.6, [](MotionSample& s) { s.hand_z = 0.45; });
}

// Descends onto the object, then closes the gripper.
Motion GraspMotion(const ObjectProperties& o, Random& random) {
  const double grasp_z = GraspHeight(o);
  const double approach_end = random.Uniform(0.7, 0.9);
  const double close_start = approach_end + random.Uniform(0.1, 0.2);
  return Sampled(Behavior::kGrasp, 2.0, [&](MotionSample& s) {
    s.hand_z = 0.40 + (grasp_z - 0.40) * MinJerk(s.t / approach_end);
    s.grip_command = MinJerk((s.t - close_start) / 0.5);
  });
}

Motion LiftMotion(const ObjectProperties& o, Random& random) {
  const double grasp_z = GraspHeight(o);
  const double start = random.Uniform(0.25, 0.35);
  const double duration = random.Uniform(1.1, 1.3);
  const double rise = random.Uniform(0.22, 0.28);
  return Sampled(Behavior::kLift, 2.0, [&](MotionSample& s) {
    s.held = true;
    s.grip_command = 1.0;
    s.hand_z = grasp_z + rise * MinJerk((s.t - start) / duration);
    s.object_z = s.hand_z - grasp_z;
  });
}

// Keeps the lifted object still but for a small 8 Hz tremor of the arm.
Motion HoldMotion(const ObjectProperties& o, Random& random) {
  const double grasp_z = GraspHeight(o);
  const double phase = random.Uniform(0.0, 2.0 * std::numbers::pi);
  const double lift = random.Uniform(0.22, 0.28);
  return Sampled(Behavior::kHold, 1.5, [&](MotionSample& s) {
    s.held = true;
    s.grip_command = 1.0;
    s.hand_z = grasp_z + lift + 0.0003 * std::sin(2.0 * std::numbers::pi * 8.0 * s.t + phase);
    s.object_z = s.hand_z - grasp_z;
  });
}

// A sideways sine of the lifted object, faded in and out over 0.2 s.
Motion ShakeMotion(const ObjectProperties& o, Random& random) {
  const double grasp_z = GraspHeight(o);
  const double frequency = random.Uniform(2.6, 3.4);
  const double amplitude = random.Uniform(0.04, 0.055);
  const double start = random.Uniform(0.15, 0.25);
  const double stop = start + 1.6;
  const double lift = random.Uniform(0.22, 0.28);
  Motion motion = Sampled(Behavior::kShake, 2.0, [&](MotionSample& s) {
    s.held = true;
    s.grip_command = 1.0;
    const double envelope =
        MinJerk((s.t - start) / 0.2) * (1.0 - MinJerk((s.t - stop + 0.2) / 0.2));
    s.hand_x = amplitude * envelope * std::sin(2.0 * std::numbers::pi * frequency * (s.t - start));
    s.hand_z = grasp_z + lift;
    s.object_x = s.hand_x;
    s.object_z = lift;
    s.object_tilt = 4.0 * s.hand_x;
  });
  motion.shake_frequency_hz = frequency;
  return motion;
}

// Bounce sequence of an object released at `release` from `drop_height`: impact times and
// speeds until the bounces die out or the trial ends.
std::vector<Impact> BounceImpacts(double drop_height, double release, double restitution) {
  std::vector<Impact> impacts;
  double t_impact = release + std::sqrt(2.0 * drop_height / kGravity);
  double speed = std::sqrt(2.0 * kGravity * drop_height);
  while (speed > 0.15 && t_impact < 1.5) {
    impacts.push_back({t_impact, speed, ImpactKind::kObjectOnTable});
    const double next_speed = restitution * speed;
    t_impact += 2.0 * next_speed / kGravity;
    speed = next_speed;
  }
  return impacts;
}

// Opens the gripper above the table: free fall, then the bounces of BounceImpacts().
Motion DropMotion(const ObjectProperties& o, Random& random) {
  const double grasp_z = GraspHeight(o);
  const double drop_height = random.Uniform(0.12, 0.18);
  const double release = random.Uniform(0.3, 0.4);
  const double restitution = 0.05 + 0.45 * o.hardness;
  const std::vector<Impact> impacts = BounceImpacts(drop_height, release, restitution);
  const double tilt = random.Normal(0.0, 0.15);
  Motion motion = Sampled(Behavior::kDrop, 1.5, [&](MotionSample& s) {
    s.hand_z = grasp_z + drop_height;
    s.held = s.t < release;
    s.grip_command = s.t < release ? 1.0 : 1.0 - MinJerk((s.t - release) / 0.15);
    if (s.t < release) {
      s.object_z = drop_height;
      return;
    }
    if (impacts.empty() || s.t < impacts[0].t) {
      s.object_z = std::max(0.0, drop_height - 0.5 * kGravity * (s.t - release) * (s.t - release));
      return;
    }
    s.object_tilt = tilt;
    for (std::size_t k = 0; k < impacts.size(); ++k) {
      const double t0 = impacts[k].t;
      const double t1 = k + 1 < impacts.size() ? impacts[k + 1].t : 1e9;
      if (s.t >= t0 && s.t < t1 && k + 1 < impacts.size()) {
        const double v = impacts[k].speed * restitution;
        const double dt = s.t - t0;
        s.object_z = std::max(0.0, v * dt - 0.5 * kGravity * dt * dt);
      }
    }
  });
  motion.impacts = impacts;
  return motion;
}

// Slides the object along the table; a sphere rolls on after the hand stops.
Motion PushMotion(const ObjectProperties& o, Random& random) {
  const double radius = o.size_m / 2.0;
  const double start = random.Uniform(0.25, 0.35);
  const double stop = 1.5;
  const double x0 = -0.16;
  const double travel_end = random.Uniform(0.05, 0.09) - radius;
  const double speed = (travel_end - x0) / (stop - start);
  const double friction = random.Uniform(
      0.005, 0.015);  // a smooth (glass) table: 0.02-0.06 let push classify full (kappa 0.34)
  const double roll_time = 0.4;
  const bool rolls = o.shape == Shape::kSphere;
  const double hand_z = std::min(0.5 * o.height_m, 0.03);
  return Sampled(Behavior::kPush, 2.0, [&](MotionSample& s) {
    const double u = std::clamp((s.t - start) / (stop - start), 0.0, 1.0);
    s.hand_x = x0 + (travel_end - x0) * u;
    s.hand_z = hand_z;
    const bool contact = s.hand_x + radius > 0.0 && s.t <= stop;
    if (s.t <= stop) {
      s.object_x = std::max(0.0, s.hand_x + radius);
    } else {
      const double coast =
          rolls ? speed * roll_time * (1.0 - std::exp(-(s.t - stop) / roll_time)) : 0.0;
      s.object_x = std::max(0.0, travel_end + radius) + coast;
    }
    if (rolls) s.object_tilt = s.object_x / radius;  // rolling turns the label
    s.contact_force_x = contact ? friction * (rolls ? 0.2 : 1.0) * o.mass_kg() * kGravity : 0.0;
  });
}

// The finger drops onto the top and rebounds: a half-sine force pulse of the finger-object
// spring.
Motion TapMotion(const ObjectProperties& o, Random& random) {
  const double height = o.height_m;
  const double stiffness = ContactStiffness(o);
  const double tap_time = random.Uniform(0.6, 0.8);
  const double tap_speed = random.Uniform(0.2, 0.3);
  const double hover = height + 0.06;
  const double tau = std::numbers::pi * std::sqrt(kFingerMass / stiffness);
  const double peak = tap_speed * std::sqrt(stiffness * kFingerMass);
  const double descend = (hover - height) / tap_speed;
  Motion motion = Sampled(Behavior::kTap, 1.5, [&](MotionSample& s) {
    if (s.t < tap_time - descend) {
      s.hand_z = hover;
    } else if (s.t < tap_time) {
      s.hand_z = height + tap_speed * (tap_time - s.t);
    } else {
      s.hand_z = height + (hover - height) * MinJerk((s.t - tap_time - tau) / 0.4);
    }
    s.contact_force_z = PulseMean(s.t - 0.005, 0.01, tap_time, tau, peak);
  });
  motion.impacts.push_back({tap_time, tap_speed, ImpactKind::kFingerOnObject});
  return motion;
}

// Presses the fingertip sideways into the object, then withdraws it.
Motion PokeMotion(const ObjectProperties& o, Random& random) {
  const double radius = o.size_m / 2.0;
  const double height = o.height_m;
  const double stiffness = ContactStiffness(o);
  const double depth = random.Uniform(0.004, 0.014);
  const double contact_time = random.Uniform(0.55, 0.7);
  const double approach_speed = 0.05;
  const double x0 = -radius - approach_speed * contact_time;
  const double spring = 1.0 / (1.0 / kFingerSpring + 1.0 / stiffness);
  const double push_end = contact_time + depth / approach_speed;
  Motion motion = Sampled(Behavior::kPoke, 1.5, [&](MotionSample& s) {
    s.hand_z = 0.6 * height;
    if (s.t < push_end) {
      s.hand_x = x0 + approach_speed * s.t;
    } else {
      s.hand_x = -radius + depth - (depth + 0.03) * MinJerk((s.t - push_end - 0.1) / 0.5);
    }
    const double penetration = std::max(0.0, s.hand_x + radius);
    s.contact_force_x = spring * penetration;
    s.object_tilt = 0.02 * penetration / 0.01;
  });
  motion.impacts.push_back({contact_time, approach_speed, ImpactKind::kFingerOnObject});
  return motion;
}

// Squeezes the object down from the top up to a force limit, holds, then releases.
Motion PressMotion(const ObjectProperties& o, Random& random) {
  const double height = o.height_m;
  const double stiffness = ContactStiffness(o);
  const double contact_time = random.Uniform(0.4, 0.6);
  const double max_force = random.Uniform(18.0, 22.0);
  const double press_speed = 0.01;
  const double approach_speed = 0.05;
  const double release_time = 2.0;
  const double hover = height + approach_speed * contact_time;
  // Depth follows the commanded descent until the force limit; force k d (1 + 2 d / h).
  auto force_of = [&](double d) { return stiffness * d * (1.0 + 2.0 * d / height); };
  double held_depth = 0.0;
  Motion motion = Sampled(Behavior::kPress, 2.5, [&](MotionSample& s) {
    if (s.t < contact_time) {
      s.hand_z = hover - approach_speed * s.t;
      return;
    }
    double depth = 0.0;
    if (s.t < release_time) {
      depth = std::min(press_speed * (s.t - contact_time), 0.5 * height);
      if (force_of(depth) > max_force) {
        // Solve k d (1 + 2 d / h) = F for d.
        const double a = 2.0 * stiffness / height;
        depth = (-stiffness + std::sqrt(stiffness * stiffness + 4.0 * a * max_force)) / (2.0 * a);
      }
      held_depth = depth;
    } else {
      depth = held_depth * (1.0 - Ramp(s.t, release_time, 0.2));
    }
    s.hand_z =
        height - depth + (s.t >= release_time ? 0.06 * MinJerk((s.t - release_time) / 0.4) : 0.0);
    s.contact_force_z = s.hand_z <= height ? force_of(depth) : 0.0;
    s.squash = depth / height;
  });
  motion.impacts.push_back({contact_time, approach_speed, ImpactKind::kFingerOnObject});
  return motion;
}

// The hand's trajectory and contacts of one behavior; each draws its variation from `random`.
Motion Kinematics(Behavior behavior, const ObjectProperties& o, Random& random) {
  switch (behavior) {
    case Behavior::kLook:
      return LookMotion();
    case Behavior::kGrasp:
      return GraspMotion(o, random);
    case Behavior::kLift:
      return LiftMotion(o, random);
    case Behavior::kHold:
      return HoldMotion(o, random);
    case Behavior::kShake:
      return ShakeMotion(o, random);
    case Behavior::kDrop:
      return DropMotion(o, random);
    case Behavior::kPush:
      return PushMotion(o, random);
    case Behavior::kTap:
      return TapMotion(o, random);
    case Behavior::kPoke:
      return PokeMotion(o, random);
    case Behavior::kPress:
      return PressMotion(o, random);
  }
  throw std::logic_error("unhandled behavior");
}

// Grains leave the bottom when the container accelerates faster than they can follow: hits per
// second grow with the excess acceleration; impacts of the container on the table add a burst.
std::vector<GrainHit> SimulateGrains(const Motion& motion, const ObjectProperties& o,
                                     Random& random) {
  std::vector<GrainHit> hits;
  if (!o.rattles()) return hits;
  const bool packed = o.fill == Fill::kFull;
  const double threshold = packed ? 6.0 : 2.0;       // m/s^2 before grains move
  const double rate_scale = packed ? 900.0 : 140.0;  // hits per second per unit excess
  const double dt = 1.0 / motion.rate_hz;
  for (const MotionSample& s : motion.samples) {
    if (!s.held) continue;
    const double accel = std::hypot(s.hand_ax, s.hand_az);
    const double excess = std::max(0.0, accel - threshold) / threshold;
    const double expected = std::min(rate_scale * excess, packed ? 2500.0 : 400.0) * dt;
    // Poisson count by inversion (expected stays small per tick).
    int count = 0;
    double p = std::exp(-expected), cumulative = p, u = random.Uniform();
    while (u > cumulative && count < 200) {
      ++count;
      p *= expected / count;
      cumulative += p;
    }
    for (int k = 0; k < count; ++k) {
      const double amplitude = packed ? random.Uniform(0.1, 0.3) : random.Uniform(0.4, 1.0);
      hits.push_back({s.t + random.Uniform(0.0, dt), amplitude, packed});
    }
  }
  for (const Impact& impact : motion.impacts) {
    if (impact.kind != ImpactKind::kObjectOnTable) continue;
    const int count = static_cast<int>((packed ? 12.0 : 30.0) * impact.speed / 1.7);
    for (int k = 0; k < count; ++k) {
      const double delay = -0.04 * std::log(1.0 - random.Uniform()) + 0.002;
      const double amplitude =
          (packed ? random.Uniform(0.1, 0.3) : random.Uniform(0.3, 1.0)) * std::exp(-delay / 0.1);
      hits.push_back({impact.t + delay, amplitude, packed});
    }
  }
  std::stable_sort(hits.begin(), hits.end(),
                   [](const GrainHit& a, const GrainHit& b) { return a.t < b.t; });
  return hits;
}

}  // namespace

Motion SimulateBehavior(Behavior behavior, const ObjectProperties& object, Random& random) {
  Motion motion = Kinematics(behavior, object, random);
  motion.grain_hits = SimulateGrains(motion, object, random);
  return motion;
}

}  // namespace onral::synth
