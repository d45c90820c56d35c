#include "data/synth/audio_synthesis.h"

#include <sndfile.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numbers>
#include <stdexcept>

#include "data/synth/proprioception.h"

namespace onral::synth {
namespace {

constexpr double kPi = std::numbers::pi;

struct MaterialSound {
  double ring_hz;  // fundamental for an 8 cm object of mid hardness
  double decay_s;
};

MaterialSound SoundOf(Material material) {
  switch (material) {
    case Material::kMetal:
      return {3400.0, 0.30};
    case Material::kPlastic:
      return {1500.0, 0.045};
    case Material::kWood:
      return {1000.0, 0.03};
    case Material::kFoam:
      return {260.0, 0.008};
    case Material::kFabric:
      return {190.0, 0.006};
  }
  return {1000.0, 0.03};
}

// Two-pole resonator (band-pass) for coloured noise.
class Resonator {
 public:
  Resonator(double frequency, double bandwidth, int sample_rate) {
    const double r = std::exp(-kPi * bandwidth / sample_rate);
    a1_ = 2.0 * r * std::cos(2.0 * kPi * frequency / sample_rate);
    a2_ = -r * r;
    gain_ = (1.0 - r);
  }
  double Step(double x) {
    const double y = gain_ * x + a1_ * y1_ + a2_ * y2_;
    y2_ = y1_;
    y1_ = y;
    return y;
  }

 private:
  double a1_ = 0, a2_ = 0, gain_ = 1, y1_ = 0, y2_ = 0;
};

void AddRing(std::vector<double>& out, int sample_rate, double t0, double amplitude,
             double frequency, double decay, double phase) {
  if (frequency >= 0.45 * sample_rate || amplitude <= 0) return;
  const int first = std::max(0, static_cast<int>(std::ceil(t0 * sample_rate)));
  const int last = std::min(static_cast<int>(out.size()) - 1,
                            static_cast<int>((t0 + 7.0 * decay) * sample_rate));
  const double w = 2.0 * kPi * frequency;
  for (int i = first; i <= last; ++i) {
    const double t = i / static_cast<double>(sample_rate) - t0;
    out[i] += amplitude * std::exp(-t / decay) * std::sin(w * t + phase);
  }
}

// A burst of noise shaped by a half-sine window and a one-pole low-pass: the contact click.
void AddClick(std::vector<double>& out, int sample_rate, double t0, double amplitude,
              double duration, double cutoff_hz, Random& random) {
  const int first = std::max(0, static_cast<int>(t0 * sample_rate));
  const int length = std::max(2, static_cast<int>(duration * sample_rate));
  const double alpha = 1.0 - std::exp(-2.0 * kPi * cutoff_hz / sample_rate);
  double state = 0.0;
  for (int k = 0; k < length && first + k < static_cast<int>(out.size()); ++k) {
    state += alpha * (random.Normal() - state);
    out[first + k] += amplitude * std::sin(kPi * k / length) * state;
  }
}

void AddImpact(std::vector<double>& out, int sample_rate, const ObjectProperties& o, double t0,
               double amplitude, Random& random) {
  const double f1 = RingFrequency(o) * random.Uniform(0.97, 1.03);  // contact point varies
  const double decay = RingDecay(o);
  // Soft bodies do not ring: their energy goes into a short, low thud.
  const double ringing = std::clamp(o.hardness * o.hardness * 1.2, 0.0, 1.0);
  constexpr double kRatios[] = {1.0, 2.32, 4.25};
  constexpr double kWeights[] = {1.0, 0.5, 0.25};
  for (int m = 0; m < 3; ++m) {
    AddRing(out, sample_rate, t0, amplitude * ringing * kWeights[m] * random.Uniform(0.8, 1.2),
            f1 * kRatios[m], decay / (1.0 + m), random.Uniform(0.0, 2.0 * kPi));
  }
  AddRing(out, sample_rate, t0, amplitude * (1.0 - ringing) * 0.8, random.Uniform(140.0, 240.0),
          0.015, 0.0);
  const double contact_s = kPi * std::sqrt(0.3 / ContactStiffness(o));
  AddClick(out, sample_rate, t0, amplitude * 0.6, std::min(contact_s, 0.08),
           std::min(6000.0, 2.0 / contact_s), random);
}

}  // namespace

double RingFrequency(const ObjectProperties& o) {
  const MaterialSound sound = SoundOf(o.material);
  double f = sound.ring_hz * (0.8 + 0.4 * o.hardness) * std::pow(0.08 / o.size_m, 0.7);
  if (o.container) f *= 0.8;  // a hollow shell rings lower than a solid body
  return f;
}

double RingDecay(const ObjectProperties& o) {
  const double decay = SoundOf(o.material).decay_s;
  return o.container ? 1.5 * decay : decay;
}

std::vector<float> SynthesizeAudio(const Motion& motion, const ObjectProperties& o, Random& random,
                                   int sample_rate) {
  const int n = static_cast<int>(std::lround(motion.duration_s * sample_rate));
  std::vector<double> out(n, 0.0);
  const double rate = sample_rate;

  // Room noise, gently low-passed, at a per-trial level.
  const double noise_level = random.Uniform(0.0015, 0.0025);
  double room = 0.0;
  for (int i = 0; i < n; ++i) {
    room += 0.3 * (random.Normal() - room);
    out[i] += noise_level * room * 1.8;
  }

  // Motors: pitch rises with hand speed, loudness with speed and with the load they carry.
  const double motor_base = random.Uniform(135.0, 150.0);
  const double mass = o.mass_kg();
  double phase = 0.0, grip_phase = 0.0;
  for (int i = 0; i < n; ++i) {
    const MotionSample s = motion.At(i / rate);
    const double speed = std::hypot(s.hand_vx, s.hand_vz);
    const double load = s.held ? mass * 9.81 * 0.55 : 0.0;
    const double amplitude = 0.003 + 0.02 * std::min(1.0, speed / 0.2) + 0.0012 * load;
    phase += 2.0 * kPi * (motor_base + 250.0 * speed) / rate;
    out[i] +=
        amplitude * (std::sin(phase) + 0.5 * std::sin(2.0 * phase) + 0.25 * std::sin(3.0 * phase));
    const MotionSample later = motion.At((i + 1) / rate);
    const double grip_speed = std::abs(later.grip_command - s.grip_command) * rate;
    grip_phase += 2.0 * kPi * 420.0 / rate;
    out[i] += 0.006 * std::min(1.0, grip_speed / 2.0) * std::sin(grip_phase);
  }

  // Impacts: the object on the table (drop) or the finger on the object (tap, poke, press).
  for (const Impact& impact : motion.impacts) {
    double amplitude = 0.0;
    if (impact.kind == ImpactKind::kObjectOnTable) {
      amplitude = std::min(0.6, 0.25 * impact.speed / 1.7 * std::sqrt(mass / 0.3));
      AddRing(out, sample_rate, impact.t, 0.3 * amplitude, 180.0, 0.03, 0.0);  // the table
    } else {
      amplitude = 0.3 * impact.speed / 0.25;
    }
    AddImpact(out, sample_rate, o, impact.t, amplitude, random);
  }

  // Rattle: free grains click brightly, packed grains rustle in a lower band.
  for (const GrainHit& hit : motion.grain_hits) {
    if (hit.packed) {
      AddClick(out, sample_rate, hit.t, 0.1 * hit.amplitude, 0.004, 1800.0, random);
      AddRing(out, sample_rate, hit.t, 0.02 * hit.amplitude, random.Uniform(700.0, 1600.0), 0.003,
              0.0);
    } else {
      AddRing(out, sample_rate, hit.t, 0.12 * hit.amplitude, random.Uniform(2500.0, 6000.0), 0.0015,
              random.Uniform(0.0, 2.0 * kPi));
      AddClick(out, sample_rate, hit.t, 0.05 * hit.amplitude, 0.001, 6000.0, random);
    }
  }

  // Liquid: a half-full container sloshes low and loud, a full one gurgles faintly higher up.
  const bool liquid = o.container && o.fill != Fill::kEmpty && o.contents == ContentsKind::kLiquid;
  if (liquid) {
    const bool half = o.fill == Fill::kHalf;
    Resonator resonator(half ? random.Uniform(160.0, 320.0) : random.Uniform(750.0, 1300.0),
                        half ? 80.0 : 200.0, sample_rate);
    const double level = half ? 0.9 : 0.35;
    double envelope = 0.0;
    for (int i = 0; i < n; ++i) {
      const MotionSample s = motion.At(i / rate - 0.06);
      double excitation = s.held ? std::hypot(s.hand_ax, s.hand_az) / 20.0 : 0.0;
      for (const Impact& impact : motion.impacts) {
        const double since = i / rate - impact.t;
        if (impact.kind == ImpactKind::kObjectOnTable && since >= 0 && since < 0.4) {
          excitation += impact.speed / 1.7 * std::exp(-since / 0.12);
        }
      }
      envelope += 0.002 * (std::min(excitation, 1.5) - envelope);
      out[i] += level * envelope * resonator.Step(random.Normal());
    }
  }

  // Push: the object scrapes along the table while it slides (a rolling ball is quieter).
  if (motion.behavior == Behavior::kPush) {
    Resonator scrape(random.Uniform(600.0, 900.0), 600.0, sample_rate);
    const double level = o.shape == Shape::kSphere ? 0.01 : 0.04;
    for (int i = 0; i < n; ++i) {
      const double t = i / rate;
      const double v = (motion.At(t + 0.005).object_x - motion.At(t - 0.005).object_x) / 0.01;
      out[i] += level * std::min(1.0, std::abs(v) / 0.1) * scrape.Step(random.Normal());
    }
  }

  std::vector<float> samples(n);
  for (int i = 0; i < n; ++i) samples[i] = static_cast<float>(std::clamp(out[i], -1.0, 1.0));
  return samples;
}

namespace {

// libsndfile virtual I/O into a growing byte buffer.
struct MemoryFile {
  std::string bytes;
  sf_count_t position = 0;
};
sf_count_t VirtualLength(void* data) { return static_cast<MemoryFile*>(data)->bytes.size(); }
sf_count_t VirtualSeek(sf_count_t offset, int whence, void* data) {
  auto* file = static_cast<MemoryFile*>(data);
  sf_count_t base = whence == SEEK_CUR   ? file->position
                    : whence == SEEK_END ? static_cast<sf_count_t>(file->bytes.size())
                                         : 0;
  file->position = std::max<sf_count_t>(0, base + offset);
  return file->position;
}
sf_count_t VirtualRead(void* destination, sf_count_t count, void* data) {
  auto* file = static_cast<MemoryFile*>(data);
  const sf_count_t available =
      std::max<sf_count_t>(0, static_cast<sf_count_t>(file->bytes.size()) - file->position);
  const sf_count_t n = std::min(count, available);
  if (n > 0) std::memcpy(destination, file->bytes.data() + file->position, n);
  file->position += n;
  return n;
}
sf_count_t VirtualWrite(const void* source, sf_count_t count, void* data) {
  auto* file = static_cast<MemoryFile*>(data);
  const std::size_t end = static_cast<std::size_t>(file->position + count);
  if (file->bytes.size() < end) file->bytes.resize(end, '\0');
  std::memcpy(file->bytes.data() + file->position, source, count);
  file->position += count;
  return count;
}
sf_count_t VirtualTell(void* data) { return static_cast<MemoryFile*>(data)->position; }

}  // namespace

std::string EncodeWav(const std::vector<float>& samples, int sample_rate) {
  SF_VIRTUAL_IO io{VirtualLength, VirtualSeek, VirtualRead, VirtualWrite, VirtualTell};
  MemoryFile file;
  SF_INFO info{};
  info.samplerate = sample_rate;
  info.channels = 1;
  info.format = SF_FORMAT_WAV | SF_FORMAT_PCM_16;
  SNDFILE* sound = sf_open_virtual(&io, SFM_WRITE, &info, &file);
  if (sound == nullptr) {
    throw std::runtime_error(std::string("libsndfile: cannot encode WAV: ") + sf_strerror(nullptr));
  }
  sf_command(sound, SFC_SET_ADD_PEAK_CHUNK, nullptr, SF_FALSE);
  // Scale floats to the full 16-bit range without clipping at +1.
  sf_command(sound, SFC_SET_CLIPPING, nullptr, SF_TRUE);
  const sf_count_t written =
      sf_write_float(sound, samples.data(), static_cast<sf_count_t>(samples.size()));
  sf_close(sound);
  if (written != static_cast<sf_count_t>(samples.size())) {
    throw std::runtime_error("libsndfile: short write while encoding WAV");
  }
  return file.bytes;
}

}  // namespace onral::synth
