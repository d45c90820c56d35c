#include "data/synth/proprioception.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <string_view>

namespace onral::synth {
namespace {

constexpr double kGravity = 9.81;
constexpr double kPi = std::numbers::pi;
// Lever arms (m) from each joint axis to the hand, for a vertical and a lateral hand force, in
// the arm's working pose: the shoulder (j2) and elbow (j4) carry the weight, the base (j1)
// and upper-arm roll (j3) carry sideways loads.
constexpr double kVerticalLever[kNumJoints] = {0.00, 0.55, 0.10, 0.30, 0.05, 0.12, 0.02};
constexpr double kLateralLever[kNumJoints] = {0.50, 0.05, 0.12, 0.04, 0.06, 0.02, 0.03};
// The arm's own gravity torque in the working pose and its change with hand height/offset.
constexpr double kArmBase[kNumJoints] = {0.0, 18.0, 0.6, 7.0, 0.2, 1.2, 0.0};
constexpr double kArmPerHeight[kNumJoints] = {0.0, -6.0, 0.0, 4.0, 0.0, 0.5, 0.0};
constexpr double kArmPerOffset[kNumJoints] = {0.3, 3.0, 0.5, 1.0, 0.0, 0.2, 0.0};
constexpr double kArmMass = 1.5;  // kg, effective moving mass of the arm at the hand

}  // namespace

Signal SimulateJointEfforts(const Motion& motion, const ObjectProperties& o, Random& random) {
  Signal signal;
  signal.rate_hz = motion.rate_hz;
  signal.columns = kNumJoints;
  double offset[kNumJoints], gain[kNumJoints];
  for (int j = 0; j < kNumJoints; ++j) {
    offset[j] = random.Normal(0.0, 0.1);
    gain[j] = 1.0 + random.Normal(0.0, 0.02);
  }
  const double mass = o.mass_kg();
  const bool liquid = o.container && o.fill != Fill::kEmpty && o.contents == ContentsKind::kLiquid;
  const double fill = o.fill_fraction();
  // Liquid lags the container; a half-full one sloshes more than a full one.
  const double slosh_gain = liquid ? (fill < 1.0 ? 0.6 : 0.15) : 0.0;
  const int slosh_lag = static_cast<int>(0.06 * motion.rate_hz);
  const double dt = 1.0 / motion.rate_hz;
  const double smoothing = dt / (0.03 + dt);
  std::vector<double> filtered(kNumJoints, 0.0);
  std::size_t hit = 0;
  for (std::size_t i = 0; i < motion.samples.size(); ++i) {
    const MotionSample& s = motion.samples[i];
    double vertical = kArmMass * s.hand_az - s.contact_force_z;
    double lateral = kArmMass * s.hand_ax + s.contact_force_x;
    if (s.held) {
      vertical += mass * (kGravity + s.hand_az);
      lateral += mass * s.hand_ax;
      if (liquid) {
        const MotionSample& lagged =
            motion.samples[i >= static_cast<std::size_t>(slosh_lag) ? i - slosh_lag : 0];
        lateral += slosh_gain * o.contents_mass_kg * lagged.hand_ax;
      }
    }
    // Grain hits jolt the hand.
    double jolt = 0.0;
    while (hit < motion.grain_hits.size() && motion.grain_hits[hit].t < s.t + dt / 2) {
      if (motion.grain_hits[hit].t >= s.t - dt / 2) jolt += motion.grain_hits[hit].amplitude;
      ++hit;
    }
    const double jolt_force = 0.02 * o.contents_mass_kg * jolt * (random.Uniform() < 0.5 ? -1 : 1);
    for (int j = 0; j < kNumJoints; ++j) {
      const double arm = kArmBase[j] + kArmPerHeight[j] * s.hand_z + kArmPerOffset[j] * s.hand_x;
      const double torque =
          arm + kVerticalLever[j] * vertical + kLateralLever[j] * (lateral + jolt_force);
      const double raw = gain[j] * torque + offset[j];
      filtered[j] = i == 0 ? raw : filtered[j] + smoothing * (raw - filtered[j]);
      signal.values.push_back(filtered[j] + random.Normal(0.0, 0.03));
    }
  }
  return signal;
}

Signal SimulateAccelerometer(const Motion& motion, const ObjectProperties& o, Random& random,
                             double rate_hz) {
  Signal signal;
  signal.rate_hz = rate_hz;
  signal.columns = 3;
  const int n = static_cast<int>(std::lround(motion.duration_s * rate_hz)) + 1;
  signal.values.assign(static_cast<std::size_t>(n) * 3, 0.0);
  const double stiffness = ContactStiffness(o);
  constexpr double kWristMass = 1.0;
  constexpr double kRingHz = 120.0;
  constexpr double kRingDecay = 0.03;
  const double bias[3] = {random.Normal(0.0, 0.05), random.Normal(0.0, 0.05),
                          kGravity + random.Normal(0.0, 0.05)};
  for (int i = 0; i < n; ++i) {
    const MotionSample s = motion.At(i / rate_hz);
    signal.values[i * 3 + 0] = s.hand_ax + bias[0];
    signal.values[i * 3 + 1] = bias[1];
    signal.values[i * 3 + 2] = s.hand_az + bias[2];
  }
  auto add_ring = [&](double t0, double amplitude, int axis, double frequency, double decay) {
    const int first = std::max(0, static_cast<int>(std::ceil(t0 * rate_hz)));
    const int last = std::min(n - 1, static_cast<int>((t0 + 6.0 * decay) * rate_hz));
    for (int i = first; i <= last; ++i) {
      const double t = i / rate_hz - t0;
      signal.values[i * 3 + axis] +=
          amplitude * std::exp(-t / decay) * std::sin(2.0 * kPi * frequency * t);
    }
  };
  for (const Impact& impact : motion.impacts) {
    if (impact.kind == ImpactKind::kFingerOnObject) {
      // A half-sine force pulse of the contact duration, and the wrist's ringing, excited more
      // by short (hard) contacts than by long (soft) ones.
      const double tau = kPi * std::sqrt(0.3 / stiffness);
      const double peak = impact.speed * std::sqrt(stiffness * 0.3);
      const int first = std::max(0, static_cast<int>(impact.t * rate_hz));
      const int last = std::min(n - 1, static_cast<int>((impact.t + tau) * rate_hz) + 1);
      for (int i = first; i <= last; ++i) {
        double sum = 0.0;
        for (int k = 0; k < 8; ++k) {
          const double t = (i + (k + 0.5) / 8.0 - 0.5) / rate_hz - impact.t;
          if (t >= 0 && t < tau) sum += std::sin(kPi * t / tau);
        }
        signal.values[i * 3 + 2] -= peak * sum / 8.0 / kWristMass;
      }
      const double sharpness = std::min(1.0, 0.01 / tau);
      add_ring(impact.t, 0.5 * peak * sharpness / kWristMass, 2, kRingHz, kRingDecay);
      add_ring(impact.t, 0.2 * peak * sharpness / kWristMass, 0, 1.7 * kRingHz, kRingDecay);
    } else {
      // The table carries a faint knock to the robot.
      add_ring(impact.t, 0.05 * o.mass_kg() * impact.speed, 2, 60.0, 0.02);
    }
  }
  // Release of a held object: the unloaded arm springs up, by the object's weight.
  for (std::size_t i = 1; i < motion.samples.size(); ++i) {
    if (motion.samples[i - 1].held && !motion.samples[i].held) {
      add_ring(motion.samples[i].t, 3.0 * o.mass_kg(), 2, 8.0, 0.08);
    }
  }
  for (const GrainHit& hit : motion.grain_hits) {
    add_ring(hit.t, 0.3 * hit.amplitude * std::min(1.0, o.contents_mass_kg / 0.2), 0, 180.0, 0.004);
  }
  for (double& v : signal.values) v += random.Normal(0.0, 0.02);
  return signal;
}

Signal SimulateFingers(const Motion& motion, const ObjectProperties& o, Random& random) {
  Signal signal;
  signal.rate_hz = motion.rate_hz;
  signal.columns = kNumFingerValues;
  constexpr double kMaxAperture = 0.14;  // m between open fingertips
  const double width = std::min(o.size_m, kMaxAperture);
  const double contact = (kMaxAperture - width) / kMaxAperture;
  const double grip_force = random.Uniform(12.0, 16.0);
  const double squeeze = std::min(grip_force / ContactStiffness(o), 0.4 * width) / kMaxAperture;
  const bool round = o.shape != Shape::kBox;
  double offset[kNumFingerValues];
  for (double& v : offset) v = random.Normal(0.0, 0.01);
  for (const MotionSample& s : motion.samples) {
    const double free = s.grip_command;
    const double proximal = free < contact ? free : contact + std::min(squeeze, free - contact);
    const double touching = free < contact ? 0.0 : 1.0;
    // Distal links wrap around round objects once the proximal ones touch.
    const double distal =
        0.85 * proximal + touching * (round ? 0.08 : 0.02) + 0.5 * touching * squeeze;
    for (int f = 0; f < 3; ++f) {
      signal.values.push_back(
          std::clamp(proximal + offset[2 * f] + random.Normal(0.0, 0.002), 0.0, 1.0));
      signal.values.push_back(
          std::clamp(distal + offset[2 * f + 1] + random.Normal(0.0, 0.002), 0.0, 1.0));
    }
  }
  return signal;
}

std::string FormatSignalCsv(const Signal& signal, const std::vector<std::string>& names,
                            int digits) {
  std::string out = "t";
  for (const std::string& name : names) out += "," + name;
  out += "\n";
  const int time_digits = signal.rate_hz > 100.0 ? 4 : 2;
  char buffer[64];
  out.reserve(out.size() + signal.values.size() * (digits + 4));
  for (std::size_t row = 0; row < signal.num_rows(); ++row) {
    std::snprintf(buffer, sizeof buffer, "%.*f", time_digits, row / signal.rate_hz);
    out += buffer;
    for (int c = 0; c < signal.columns; ++c) {
      double v = signal.at(row, c);
      if (v == 0.0) v = 0.0;  // no "-0.000"
      std::snprintf(buffer, sizeof buffer, ",%.*f", digits, v);
      // Negative values that round to zero print as -0.000: normalise them.
      if (std::string_view(buffer + 1).find_first_not_of("-0.") == std::string_view::npos &&
          buffer[1] == '-') {
        std::snprintf(buffer, sizeof buffer, ",%.*f", digits, 0.0);
      }
      out += buffer;
    }
    out += "\n";
  }
  return out;
}

}  // namespace onral::synth
