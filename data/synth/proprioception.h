#pragma once

#include <string>
#include <vector>

#include "data/synth/behavior_motion.h"
#include "data/synth/object_properties.h"
#include "data/synth/random.h"

namespace onral::synth {

constexpr int kNumJoints = 7;
constexpr int kNumFingerValues = 6;

/// A sampled multichannel signal: times and one row of `columns` values per time.
struct Signal {
  double rate_hz = 0;
  int columns = 0;
  std::vector<double> values;  // row-major, num_rows() x columns
  std::size_t num_rows() const { return columns == 0 ? 0 : values.size() / columns; }
  double at(std::size_t row, int column) const { return values[row * columns + column]; }
};

/// Joint efforts (Nm) of the 7-joint arm at the motion's rate: the arm's own gravity and
/// inertia, the held object's weight and inertia (mass), contact reactions (press, tap, push,
/// poke), liquid slosh and grain jitter; per-trial calibration offset, gain and sensor noise,
/// and the sensor's 30 ms low-pass.
Signal SimulateJointEfforts(const Motion& motion, const ObjectProperties& object, Random& random);

/// Wrist accelerometer (m/s^2, 3 axes) at `rate_hz`: hand motion, contact pulses and the
/// wrist's structural ringing (sharper for harder contacts), recoil at release, grain impacts.
Signal SimulateAccelerometer(const Motion& motion, const ObjectProperties& object, Random& random,
                             double rate_hz);

/// Finger closure (0 open .. 1 closed) of 3 fingers x (proximal, distal) at the motion's rate:
/// closing stops at the object's width, then the grip force squeezes soft objects further.
Signal SimulateFingers(const Motion& motion, const ObjectProperties& object, Random& random);

/// CSV text: header `t,<names...>`, t with `time_digits` decimals, values with `digits`.
std::string FormatSignalCsv(const Signal& signal, const std::vector<std::string>& names,
                            int digits);

}  // namespace onral::synth
