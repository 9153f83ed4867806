// Events per wall second of the 1D engine (PHYSICS.md scenes: Gamma = 160, r = 0.99 and 0.9999).
// Run: rosrun granular_langevin bench_engine --benchmark_repetitions=5
//        --benchmark_report_aggregates_only=true   (quote the medians)
#include <benchmark/benchmark.h>

#include <string>

#include "granular_langevin/core/engine1d.hpp"

namespace core = granular_langevin::core;

namespace {

core::Scene plate_scene(long N, double r) {
  core::Scene s;
  s.N = N;
  s.restitution = r;
  s.duration = 1e300;
  s.boundary.type = core::BoundaryType::VibratingPlate;
  s.boundary.Gamma = 160.0;
  s.boundary.omega = 1.0;
  s.boundary.amplitude = 160.0;
  s.initial_temperature = 4.0 * 160.0 * 160.0;
  return s;
}

void BM_Vibrated1D(benchmark::State& state) {
  const long N = state.range(0);
  const double r = state.range(1) == 0 ? 0.99 : 0.9999;
  core::Engine1D engine(plate_scene(N, r));
  engine.advance_to(2000.0 * 2.0 * M_PI);  // warm-up: 2000 plate periods
  if (engine.collapsed()) {
    state.SkipWithError("inelastic collapse during warm-up (flagged by the engine)");
    return;
  }
  const long long events0 = engine.events();
  for (auto _ : state) {
    if (engine.step() == core::EventKind::Stopped) {
      state.SkipWithError(("stopped: " + std::string(core::to_string(engine.stop_reason()))).c_str());
      break;
    }
  }
  state.counters["events_per_s"] =
      benchmark::Counter(double(engine.events() - events0), benchmark::Counter::kIsRate);
  state.counters["collapsed"] = engine.collapsed();
}

}  // namespace

BENCHMARK(BM_Vibrated1D)
    ->ArgNames({"N", "r9999"})
    ->Args({10, 0})->Args({100, 0})->Args({1000, 0})
    ->Args({10, 1})->Args({100, 1})->Args({1000, 1})
    ->Iterations(20000000)
    ->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
