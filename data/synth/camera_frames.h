#pragma once

#include <string>
#include <vector>

#include "data/synth/behavior_motion.h"
#include "data/synth/object_properties.h"
#include "data/synth/random.h"

namespace onral::synth {

/// Options of RenderFrames().
struct CameraOptions {
  int width = 160;
  int height = 120;
  int frames = 6;       // frames per manipulation trial, spread over its duration
  int look_frames = 3;  // frames of a look trial
  int png_compression = 3;
};

/// The camera's view of one trial as PNG files (bytes): table and wall, the object drawn with
/// its shape, size, label stripe and shading where the motion puts it (lifted, shaken,
/// dropped, pushed, squashed), its shadow, the fingers when in view, per-trial lighting (gain,
/// tint, light direction) with per-frame flicker (no per-pixel noise: it would triple the PNG
/// size for nothing the features use). `color` renders the color
/// camera of look; otherwise the monochrome tracking camera, whose gray level follows the
/// object's gray albedo and not its hue.
std::vector<std::string> RenderFrames(const Motion& motion, const ObjectProperties& object,
                                      Random& random, const CameraOptions& options, bool color);

/// The empty scene as a PNG file (bytes), under neutral lighting: `look` the color close-up
/// of look (the same for every object: the wall and table fill it at any zoom), otherwise
/// the monochrome workspace camera. onral-extract uses it as `background.png`, so its color
/// histogram and SURF keep object pixels only.
std::string RenderBackground(const CameraOptions& options, bool look);

}  // namespace onral::synth
