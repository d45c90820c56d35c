// Recordings generated per second by onral-synth's renderer, per behavior and for a whole
// default-shaped trial mix; the baseline is the motion simulation alone, measured in the same
// run, so the ratio shows what rendering the modalities costs.
#include <benchmark/benchmark.h>

#include "data/synth/behavior_motion.h"
#include "data/synth/object_properties.h"
#include "data/synth/recording_generator.h"

namespace {

namespace synth = onral::synth;

void BM_MotionOnly(benchmark::State& state) {
  const synth::ObjectProperties object = synth::SampleObject(1, "obj_001");
  int trial = 0;
  for (auto _ : state) {
    for (synth::Behavior behavior : synth::AllBehaviors()) {
      synth::Random random(static_cast<std::uint64_t>(++trial));
      benchmark::DoNotOptimize(synth::SimulateBehavior(behavior, object, random));
    }
  }
  state.counters["recordings/s"] =
      benchmark::Counter(static_cast<double>(state.iterations() * synth::AllBehaviors().size()),
                         benchmark::Counter::kIsRate);
}
BENCHMARK(BM_MotionOnly)->Unit(benchmark::kMillisecond);

// One trial of every behavior on an object: the mix of the default set.
void BM_RenderAllBehaviors(benchmark::State& state) {
  const synth::RenderOptions render;
  int trial = 0;
  std::size_t bytes = 0;
  for (auto _ : state) {
    ++trial;
    const synth::ObjectProperties object =
        synth::SampleObject(1, synth::ObjectName(1 + trial % 30));
    for (synth::Behavior behavior : synth::AllBehaviors()) {
      for (const synth::TrialFile& file : synth::RenderTrial(object, behavior, trial, 1, render)) {
        bytes += file.bytes.size();
      }
    }
  }
  state.counters["recordings/s"] =
      benchmark::Counter(static_cast<double>(state.iterations() * synth::AllBehaviors().size()),
                         benchmark::Counter::kIsRate);
  state.counters["KB/recording"] =
      bytes / 1024.0 / static_cast<double>(state.iterations() * synth::AllBehaviors().size());
}
BENCHMARK(BM_RenderAllBehaviors)->Unit(benchmark::kMillisecond)->MinTime(1.0);

void BM_RenderBehavior(benchmark::State& state) {
  const synth::RenderOptions render;
  const synth::Behavior behavior = synth::AllBehaviors()[state.range(0)];
  const synth::ObjectProperties object = synth::SampleObject(1, "obj_002");
  int trial = 0;
  for (auto _ : state)
    benchmark::DoNotOptimize(synth::RenderTrial(object, behavior, ++trial, 1, render));
  state.SetLabel(synth::ToString(behavior));
  state.counters["recordings/s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_RenderBehavior)->DenseRange(0, 9)->Unit(benchmark::kMillisecond)->MinTime(0.2);

}  // namespace

BENCHMARK_MAIN();
