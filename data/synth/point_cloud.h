#pragma once

#include <array>
#include <string>
#include <vector>

#include "data/synth/object_properties.h"
#include "data/synth/random.h"

namespace onral::synth {

/// Points (x right, y away from the camera, z up; meters, origin at the object's bottom
/// center) sampled uniformly by area from the part of the object's surface the depth camera
/// sees (facing the camera or up), with depth noise of `noise_m`. The camera sits at (0, -0.6,
/// 0.45).
std::vector<std::array<float, 3>> SampleVisibleSurface(const ObjectProperties& object,
                                                       Random& random, int num_points,
                                                       double noise_m = 0.0008);

/// ASCII PCD v0.7 (x y z float fields, unorganised, VIEWPOINT at the camera).
std::string FormatPcd(const std::vector<std::array<float, 3>>& points);

}  // namespace onral::synth
