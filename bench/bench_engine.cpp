// Events per wall second of the 1D engine (docs/physics.md scenes: Gamma = 160, r = 0.99 and 0.9999)
// and of the 2D engine (the thermal-wall scenes of the 2D speed targets), with where the 2D work goes,
// and of the 3D engine on a thermal wall and a plate at two N.
// Run: rosrun granular_langevin bench_engine --benchmark_repetitions=5
//        --benchmark_report_aggregates_only=true   (quote the medians)
#include <benchmark/benchmark.h>

#include <cmath>
#include <string>

#include "granular_langevin/core/engine/engine1d.hpp"
#include "granular_langevin/core/engine/engine2d.hpp"
#include "granular_langevin/core/engine/engine3d.hpp"
#include "granular_langevin/core/measure/sample_stream.hpp"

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
  state.counters["events_per_s"] = benchmark::Counter(double(engine.events() - events0), benchmark::Counter::kIsRate);
  state.counters["collapsed"] = engine.collapsed();
}

// The sample stream the node and `simulate --bag` consume, on BM_Vibrated1D's N = 100, r = 0.99
// scene (the paper's Fig. 3), at the default 8 samples per plate period, batches of 4096 thrown
// away: against BM_Vibrated1D/100/0, the cost of sampling alone, without messages or I/O.
void BM_SampleStream1D(benchmark::State& state) {
  core::Scene s = plate_scene(100, 0.99);
  s.warmup = 2000.0 * 2.0 * M_PI;
  s.duration = 1e9;  // the stream counts its samples: a finite end
  core::SampleStream stream(s);
  std::vector<core::Sample> batch;
  batch.reserve(4096);
  const long long events0 = stream.events();
  std::size_t samples = 0;
  for (auto _ : state) {
    batch.clear();
    samples += stream.produce(4096, batch);
    benchmark::DoNotOptimize(batch.data());
  }
  state.counters["events_per_s"] = benchmark::Counter(double(stream.events() - events0), benchmark::Counter::kIsRate);
  state.counters["events_per_sample"] = double(stream.events() - events0) / double(samples);
}

// 2D disks on a thermal wall, Lambda = 1000, L_hat = 10 (the paper's Figs. 6-11 geometry).
core::Scene thermal_2d_scene(long N, double r, double L_hat = 10.0) {
  core::Scene s;
  s.dimension = 2;
  s.N = N;
  s.restitution = r;
  s.duration = 1e300;
  s.width = L_hat;
  s.boundary.type = core::BoundaryType::ThermalWall;
  s.boundary.temperature = 1000.0;
  s.initial_temperature = 1000.0;
  return s;
}

// Steps a 2D or 3D engine for the benchmark's iterations (a stop ends them with its reason) and
// reports the counters they share: events and collisions per second, crossings per collision,
// pair tests and stale renewals per event. Returns the work counts the run started from.
template <class Engine>
typename Engine::WorkCounts step_and_count(benchmark::State& state, Engine& engine) {
  const long long events0 = engine.events(), collisions0 = engine.collisions();
  const typename Engine::WorkCounts w0 = engine.work();
  for (auto _ : state) {
    if (engine.step() == core::EventKind::Stopped) {
      state.SkipWithError(("stopped: " + std::string(core::to_string(engine.stop_reason()))).c_str());
      break;
    }
  }
  const double events = double(engine.events() - events0);
  const double collisions = double(engine.collisions() - collisions0);
  const typename Engine::WorkCounts& w = engine.work();
  state.counters["events_per_s"] = benchmark::Counter(events, benchmark::Counter::kIsRate);
  state.counters["collisions_per_s"] = benchmark::Counter(collisions, benchmark::Counter::kIsRate);
  state.counters["crossings_per_collision"] = double(w.cell_crossings - w0.cell_crossings) / collisions;
  state.counters["pair_tests_per_event"] = double(w.pair_tests - w0.pair_tests) / events;
  state.counters["stale_per_event"] = double(w.stale - w0.stale) / events;
  return w0;
}

void run_thermal_2d(benchmark::State& state, const core::Scene& scene, double warmup) {
  core::Engine2D engine(scene);
  engine.advance_to(warmup);
  if (engine.collapsed()) {
    state.SkipWithError("inelastic collapse during warm-up (flagged by the engine)");
    return;
  }
  const core::Engine2D::WorkCounts w0 = step_and_count(state, engine);
  const core::Engine2D::WorkCounts& w = engine.work();
  state.counters["recuts"] = double(w.recuts - w0.recuts);
  state.counters["cells"] = engine.cells();
  state.counters["stores"] = engine.stores();
}

void BM_Thermal2D(benchmark::State& state) {
  // Warm-up: the cluster forms within ~100 time units.
  run_thermal_2d(state, thermal_2d_scene(state.range(0), state.range(1) / 10000.0), 300.0);
}

// A wide box (L-hat = 200, N = 20000: rows of up to ~180 columns in several stores, a working
// set beyond the L2 cache). Its warm-up is shorter (50 time units): the gas is still settling,
// so compare builds on it, not scenes.
void BM_Thermal2DWide(benchmark::State& state) {
  run_thermal_2d(state, thermal_2d_scene(state.range(0), state.range(1) / 10000.0, state.range(2)), 50.0);
}

// 3D spheres, periodic in x and y: on a thermal wall (Lambda = 100) or a vibrating plate
// (Gamma = 40, omega = 1), the base sized for about 10 spheres over each d^2 of it, as
// config/scenes/thermal_3d.yaml and vibrated_3d.yaml are at N = 1000: how the cost of a
// collision grows with N at one bed height.
core::Scene scene_3d(long N, bool plate) {
  core::Scene s;
  s.dimension = 3;
  s.N = N;
  s.restitution = plate ? 0.95 : 0.99;
  s.duration = 1e300;
  s.width = s.depth = std::sqrt(double(N) / 10.0);
  if (plate) {
    s.boundary.type = core::BoundaryType::VibratingPlate;
    s.boundary.Gamma = 40.0, s.boundary.omega = 1.0, s.boundary.amplitude = 40.0;
    s.initial_temperature = 4.0 * 40.0 * 40.0;
  } else {
    s.boundary.type = core::BoundaryType::ThermalWall;
    s.boundary.temperature = 100.0;
    s.initial_temperature = 100.0;
  }
  return s;
}

void BM_Bed3D(benchmark::State& state) {
  const bool plate = state.range(1) == 1;
  core::Engine3D engine(scene_3d(state.range(0), plate));
  engine.advance_to(plate ? 100.0 * 2.0 * M_PI : 200.0);  // warm-up
  if (engine.collapsed()) {
    state.SkipWithError("inelastic collapse during warm-up (flagged by the engine)");
    return;
  }
  step_and_count(state, engine);
  state.counters["layers"] = engine.layers();
}

// The periodic elastic box other hard-sphere codes run (N spheres at packing fraction phi,
// kT = 1): the comparison with them is per collision.
void BM_Box3D(benchmark::State& state) {
  const long N = state.range(0);
  const double phi = double(state.range(1)) / 100.0;
  core::Scene s;
  s.dimension = 3, s.N = N, s.restitution = 1.0, s.duration = 1e300, s.initial_temperature = 1.0;
  s.boundary.type = core::BoundaryType::PeriodicBox;
  const double L = std::cbrt(double(N) * M_PI / (6.0 * phi));
  s.width = s.depth = s.boundary.height = L;
  core::Engine3D engine(s);
  engine.advance_to(20.0);  // the lattice melted: ~20 collisions a sphere at phi 0.3
  step_and_count(state, engine);
}

}  // namespace

// N = 4000 is the comparison's; 1e3 to 1e5, the cost per collision against N.
BENCHMARK(BM_Box3D)
    ->ArgNames({"N", "phi_pct"})
    ->Args({4000, 30})
    ->Args({1000, 30})
    ->Args({10000, 30})
    ->Args({100000, 30})
    ->Iterations(4000000)
    ->Unit(benchmark::kMillisecond);

BENCHMARK(BM_Bed3D)
    ->ArgNames({"N", "plate"})
    ->Args({1000, 0})
    ->Args({10000, 0})
    ->Args({1000, 1})
    ->Args({10000, 1})
    ->Iterations(3000000)
    ->Unit(benchmark::kMillisecond);

BENCHMARK(BM_Thermal2D)
    ->ArgNames({"N", "r_x1e4"})
    ->Args({1000, 9900})
    ->Args({200, 9990})
    ->Iterations(5000000)
    ->Unit(benchmark::kMillisecond);

BENCHMARK(BM_Thermal2DWide)
    ->ArgNames({"N", "r_x1e4", "L_hat"})
    ->Args({20000, 9900, 200})
    ->Iterations(5000000)
    ->Unit(benchmark::kMillisecond);

BENCHMARK(BM_Vibrated1D)
    ->ArgNames({"N", "r9999"})
    ->Args({10, 0})
    ->Args({100, 0})
    ->Args({1000, 0})
    ->Args({10, 1})
    ->Args({100, 1})
    ->Args({1000, 1})
    ->Iterations(20000000)
    ->Unit(benchmark::kMillisecond);

BENCHMARK(BM_SampleStream1D)->Iterations(500)->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
