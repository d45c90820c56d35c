#pragma once

#include <string>
#include <vector>

#include "data/synth/behavior_motion.h"
#include "data/synth/object_properties.h"
#include "data/synth/random.h"

namespace onral::synth {

/// Microphone signal of one trial (mono, in [-1, 1]) at `sample_rate` Hz: background noise,
/// the arm's motors (louder when moving or loaded), modal rings of impacts (frequency and
/// decay from material, hardness, size and hollowness; contact clicks whose length follows
/// the contact time), grain rattles, liquid slosh and the scrape of a pushed object.
std::vector<float> SynthesizeAudio(const Motion& motion, const ObjectProperties& object,
                                   Random& random, int sample_rate);

/// Fundamental ring frequency (Hz) of the object when struck.
double RingFrequency(const ObjectProperties& object);
/// Ring decay time constant (s).
double RingDecay(const ObjectProperties& object);

/// A 16-bit PCM mono WAV file (libsndfile) as bytes. @throws std::runtime_error on failure.
std::string EncodeWav(const std::vector<float>& samples, int sample_rate);

}  // namespace onral::synth
