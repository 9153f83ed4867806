// 3D engine against exact oracles (docs/physics.md sections 4.5 and 5), brute force, and
// conservation laws.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "granular_langevin/core/engine/engine3d.hpp"
#include "granular_langevin/core/measure/hard_sphere_box.hpp"
#include "granular_langevin/core/measure/run.hpp"
#include "granular_langevin/core/measure/sample_stream.hpp"
#include "test_support.hpp"

namespace core = granular_langevin::core;
using core::testing::expect_clean;

namespace {

core::Scene scene_3d(long N, double L_hat, core::BoundaryType bottom, double r, double duration) {
  core::Scene s;
  s.dimension = 3;
  s.N = N;
  s.width = s.depth = L_hat;
  s.restitution = r;
  s.duration = duration;
  s.warmup = duration / 20;
  s.boundary.type = bottom;
  return s;
}

core::Scene thermal_3d(long N, double L_hat, double Lambda, double r, double duration) {
  core::Scene s = scene_3d(N, L_hat, core::BoundaryType::ThermalWall, r, duration);
  s.boundary.temperature = Lambda;  // m = g = d = 1
  s.initial_temperature = Lambda;
  return s;
}

constexpr double kInf = std::numeric_limits<double>::infinity();

// Earliest s >= 0 at which spheres i and j (any periodic image) touch, both in free flight from
// the engine's state now: gravity cancels, so the relative motion is a straight line.
double brute_contact(const core::Engine3D& e, long i, long j) {
  const double dvx = e.vx(i) - e.vx(j), dvy = e.vy(i) - e.vy(j), dvz = e.vz(i) - e.vz(j);
  double best = kInf;
  const int images_z = e.box_height() > 0.0 ? 3 : 0;
  for (int kx = -3; kx <= 3; ++kx)
    for (int ky = -3; ky <= 3; ++ky)
      for (int kz = -images_z; kz <= images_z; ++kz) {
        const double dx = e.x(i) - e.x(j) + kx * e.width(), dy = e.y(i) - e.y(j) + ky * e.depth(),
                     dz = e.z(i) - e.z(j) + kz * e.box_height();
        const double b = dx * dvx + dy * dvy + dz * dvz;
        if (!(b < 0.0)) continue;
        const double v2 = dvx * dvx + dvy * dvy + dvz * dvz, rr = dx * dx + dy * dy + dz * dz - 1.0;
        const double disc = b * b - v2 * rr;
        if (disc < 0.0) continue;
        best = std::min(best, std::max(0.0, (-b - std::sqrt(disc)) / v2));
      }
  return best;
}

// Each sphere's velocity with gravity's share taken out (v_z + g t is constant in free flight):
// what only the sphere's own events change.
struct Velocities {
  std::vector<double> vx, vy, u;
  explicit Velocities(const core::Engine3D& e) {
    const double g = e.box_height() > 0.0 ? 0.0 : 1.0;
    for (long i = 0; i < e.N(); ++i) vx.push_back(e.vx(i)), vy.push_back(e.vy(i)), u.push_back(e.vz(i) + g * e.time());
  }
};

}  // namespace

// ---- Elastic spheres on a thermal wall: canonical at T0 on the shell P_x = P_y = 0 ---------

TEST(ThermalWall3D, ElasticSpheresMatchTheExactEquilibrium) {
  const long N = 20;
  const double L = 10.0, T0 = 50.0;
  const core::RunSummary r = core::run_scene(thermal_3d(N, L, T0, 1.0, 4e4));
  ASSERT_FALSE(r.collapsed);
  const double ell = T0;                                // k T0 / (m g) in units of d
  EXPECT_WITHIN_SIGMAS(r.E_K_z, 0.5 * T0);              // <v_z^2> = T0
  EXPECT_WITHIN_SIGMAS(r.E_K_x, (1.0 - 1.0 / N) * T0);  // x and y: <v_x^2> = <v_y^2> = (1 - 1/N) T0
  EXPECT_WITHIN_SIGMAS(r.K_CM, 0.5 * T0);
  EXPECT_WITHIN_SIGMAS(r.wall_force, double(N));                               // M g
  EXPECT_WITHIN_SIGMAS(r.Z_var, ell * ell / N);                                // dilute limit
  EXPECT_WITHIN_SIGMAS(r.Z_mean, 0.5 + ell + (N - 1) * M_PI / (3.0 * L * L));  // first order
  EXPECT_WITHIN_SIGMAS(r.virial_residual, 0.0);
  EXPECT_NEAR(r.energy_input_rate.value, 0.0, 5.0 * r.energy_input_rate.error);
  expect_clean(r, "elastic thermal wall 3D");
}

TEST(ThermalWall3D, OneSphereIsBarometric) {
  // Alone, a sphere's height above contact is exponential with mean l = k T0 / (m g), and v_z
  // Maxwellian at T0 (the flux law's stationary state); v_x, v_y never change (0 here).
  const double T0 = 3.0;
  const core::RunSummary r = core::run_scene(thermal_3d(1, 5.0, T0, 1.0, 2e5));
  EXPECT_WITHIN_SIGMAS(r.Z_mean, 0.5 + T0);
  EXPECT_WITHIN_SIGMAS(r.Z_var, T0 * T0);
  EXPECT_WITHIN_SIGMAS(r.E_K_z, 0.5 * T0);
  EXPECT_WITHIN_SIGMAS(r.wall_force, 1.0);
  expect_clean(r, "one sphere");
}

// ---- A dense elastic gas on a floor: energy and horizontal momentum exact over 3e6 events ----

TEST(Floor3D, ElasticSpheresConserveEnergyAndMomentumOver3e6Events) {
  core::Scene s = scene_3d(500, 8.0, core::BoundaryType::Floor, 1.0, 1e300);
  s.initial_temperature = 20.0;
  s.max_events = 3'000'000;
  core::Engine3D e(s);
  const double px = e.momentum_x(), py = e.momentum_y();
  e.advance_to(1e300);
  EXPECT_EQ(e.stop_reason(), core::StopReason::MaxEvents);
  EXPECT_LT(std::abs(e.energy_residual()), 1e-11);
  EXPECT_LT(std::abs(e.momentum_x() - px), 1e-9 * std::sqrt(20.0 * s.N));
  EXPECT_LT(std::abs(e.momentum_y() - py), 1e-9 * std::sqrt(20.0 * s.N));
  EXPECT_GT(e.min_gap(), -1e-9);
  EXPECT_GT(e.min_wall_clearance(), -1e-9);
  EXPECT_GT(e.tallies().pair_collisions, 750'000);
}

// ---- Against brute force: every pair collision when and only when free flight says --------

namespace {
// From 200 checkpoints: until a sphere's own event changes its path, each pair collision the
// engine processes is at the pair's brute-force contact time (every image, every pair), and no
// untouched pair's contact is passed over. Returns the collisions so checked.
long long check_against_brute_force(core::Engine3D& e) {
  long long checked = 0;
  for (int checkpoint = 0; checkpoint < 200; ++checkpoint) {
    e.advance_to(e.time() + 0.37);
    const double t0 = e.time();
    const long N = e.N();
    std::vector<std::vector<double>> T(N, std::vector<double>(N, kInf));
    for (long i = 0; i < N; ++i)
      for (long j = i + 1; j < N; ++j) T[i][j] = t0 + brute_contact(e, i, j);
    std::vector<bool> touched(N, false);
    for (int k = 0; k < 40; ++k) {
      const Velocities before(e);
      EXPECT_NE(e.step(), core::EventKind::Stopped);
      const double t = e.time();
      const Velocities after(e);
      std::vector<long> changed;
      for (long i = 0; i < N; ++i)
        if (after.vx[i] != before.vx[i] || after.vy[i] != before.vy[i] || std::abs(after.u[i] - before.u[i]) > 1e-9)
          changed.push_back(i);
      // No pair of untouched spheres should have met before now.
      for (long i = 0; i < N; ++i)
        for (long j = i + 1; j < N; ++j)
          if (!touched[i] && !touched[j] && !(changed.size() == 2 && changed[0] == i && changed[1] == j)) {
            EXPECT_GT(T[i][j], t - 1e-9) << "missed " << i << "-" << j << " at checkpoint " << checkpoint;
          }
      if (changed.size() == 2 && !touched[changed[0]] && !touched[changed[1]]) {
        EXPECT_NEAR(T[changed[0]][changed[1]], t, 1e-9 * std::max(1.0, t)) << checkpoint;
        ++checked;
      }
      for (long i : changed) touched[i] = true;
    }
  }
  return checked;
}
}  // namespace

namespace {
// The earliest pair contact from the engine's state now, by brute force over every pair's nearest
// image: exact for a contact nearer than half a side (the colliding image is then the nearest
// one), which `resolved` says.
struct Contact {
  double dt = kInf;  // from now [time]
  long i = -1, j = -1;
  bool resolved = true;
};

Contact earliest_contact(const core::Engine3D& e) {
  const long N = e.N();
  const double Lx = e.width(), Ly = e.depth(), Lz = e.box_height();
  std::vector<double> x(N), y(N), z(N), vx(N), vy(N), vz(N);
  for (long i = 0; i < N; ++i)
    x[i] = e.x(i), y[i] = e.y(i), z[i] = e.z(i), vx[i] = e.vx(i), vy[i] = e.vy(i), vz[i] = e.vz(i);
  Contact c;
  double reach = 0.0;  // the earliest contact's separation now
  for (long i = 0; i < N; ++i)
    for (long j = i + 1; j < N; ++j) {
      double dx = x[i] - x[j], dy = y[i] - y[j], dz = z[i] - z[j];
      // Positions lie in [0, L): one image shift at most, without a division.
      dx += dx > 0.5 * Lx ? -Lx : dx < -0.5 * Lx ? Lx : 0.0;
      dy += dy > 0.5 * Ly ? -Ly : dy < -0.5 * Ly ? Ly : 0.0;
      if (Lz > 0.0) dz += dz > 0.5 * Lz ? -Lz : dz < -0.5 * Lz ? Lz : 0.0;
      const double ux = vx[i] - vx[j], uy = vy[i] - vy[j], uz = vz[i] - vz[j];
      const double b = dx * ux + dy * uy + dz * uz;
      if (!(b < 0.0)) continue;
      const double v2 = ux * ux + uy * uy + uz * uz, rr = dx * dx + dy * dy + dz * dz;
      const double disc = b * b - v2 * (rr - 1.0);
      if (disc < 0.0) continue;
      const double t = std::max(0.0, (-b - std::sqrt(disc)) / v2);
      if (t < c.dt) c = {t, i, j, true}, reach = std::sqrt(rr);
    }
  const double half = 0.5 * std::min({Lx, Ly, Lz > 0.0 ? Lz : kInf});
  c.resolved = !(c.dt < kInf) || reach < half;
  return c;
}

// Every event of `events`: none comes later than the brute force's earliest pair contact, and
// each pair collision is that contact, at its time, between its two spheres. Returns the pair
// collisions so checked.
long long check_every_event_against_brute_force(core::Engine3D& e, long long events) {
  long long pairs = 0, late = 0, wrong = 0, unresolved = 0;
  std::string first;
  for (long long k = 0; k < events; ++k) {
    const Contact c = earliest_contact(e);
    unresolved += !c.resolved;
    const double t0 = e.time();
    const double before[2] = {c.i >= 0 ? e.vx(c.i) : 0.0, c.j >= 0 ? e.vx(c.j) : 0.0};
    const core::EventKind kind = e.step();
    if (kind == core::EventKind::Stopped) {
      ADD_FAILURE() << "stopped after " << k << " events: " << core::to_string(e.stop_reason());
      break;
    }
    const double t = e.time(), tol = 1e-9 * (1.0 + std::abs(t));
    if (t > t0 + c.dt + tol) {
      if (late++ == 0)
        first = "event " + std::to_string(k) + " at t = " + std::to_string(t) + " after the contact of " +
                std::to_string(c.i) + "-" + std::to_string(c.j) + " at " + std::to_string(t0 + c.dt);
    }
    if (kind == core::EventKind::Pair) {
      ++pairs;
      const bool both = e.vx(c.i) != before[0] && e.vx(c.j) != before[1];
      if (std::abs(t - (t0 + c.dt)) > tol || !both) {
        if (wrong++ == 0 && first.empty())
          first = "pair collision " + std::to_string(k) + " at t = " + std::to_string(t) + " is not the contact of " +
                  std::to_string(c.i) + "-" + std::to_string(c.j) + " at " + std::to_string(t0 + c.dt);
      }
    }
  }
  EXPECT_EQ(late, 0) << first;
  EXPECT_EQ(wrong, 0) << first;
  // Those too far apart for it (a sphere in flight high above a dilute bed) are not checked.
  EXPECT_LT(unresolved, events / 5) << "contacts too far for the nearest-image brute force";
  std::printf("%lld events, %lld pair collisions, %lld beyond the nearest-image brute force\n", events, pairs,
              unresolved);
  return pairs;
}
}  // namespace

// Over 1e6 events each, a dense inelastic bed on a plate and a periodic box: the cell grid's
// next pair event is the O(N^2) search's.
TEST(Engine3D, EveryEventOf1e6IsNoLaterThanTheBruteForcesNextContact) {
  core::Scene bed = scene_3d(30, 4.0, core::BoundaryType::VibratingPlate, 0.9, 1e300);
  bed.boundary.Gamma = 4.0, bed.boundary.omega = 1.0, bed.boundary.amplitude = 4.0;
  bed.initial_temperature = 64.0;
  core::Engine3D plate(bed);
  EXPECT_GT(check_every_event_against_brute_force(plate, 1000000), 100000);
  core::Scene box = scene_3d(30, 4.0, core::BoundaryType::PeriodicBox, 1.0, 1e300);
  box.boundary.height = 4.0;  // phi = 0.25
  box.initial_temperature = 1.0;
  core::Engine3D fluid(box);
  EXPECT_GT(check_every_event_against_brute_force(fluid, 1000000), 300000);
}

TEST(Engine3D, EveryCollisionIsTheOneBruteForceFindsFirst) {
  // From checkpoints of a moderately dense inelastic gas on a plate: until a sphere's own event
  // (a wall or pair collision) changes its path, each pair collision the engine processes is at
  // the pair's brute-force contact time (every image, every pair), and no untouched pair's
  // contact is passed over.
  core::Scene s = scene_3d(60, 4.0, core::BoundaryType::VibratingPlate, 0.9, 1e300);
  s.boundary.Gamma = 4.0, s.boundary.omega = 1.0, s.boundary.amplitude = 4.0;
  s.initial_temperature = 64.0;
  core::Engine3D e(s);
  e.advance_to(50.0);
  EXPECT_GT(check_against_brute_force(e), 1000);
  EXPECT_GT(e.min_gap(), -1e-9);
}

TEST(Box3D, EveryCollisionIsTheOneBruteForceFindsFirst) {
  core::Scene s = scene_3d(60, 5.0, core::BoundaryType::PeriodicBox, 1.0, 1e300);
  s.boundary.height = 5.0;  // phi = 0.25
  s.initial_temperature = 1.0;
  core::Engine3D e(s);
  e.advance_to(5.0);
  EXPECT_GT(check_against_brute_force(e), 1000);
  EXPECT_GT(e.min_gap(), -1e-9);
}

// ---- One sphere on the plate: the exact map, found by a scan ------------------------------

TEST(Plate3D, OneSphereHitsThePlateWhenTheGapFirstCloses) {
  // After each impact the sphere leaves the plate in free flight; its next impact is the first
  // root of the gap z(s) - d/2 - A0 sin(omega (t + s)) (docs/physics.md section 5), found here
  // by a scan and bisection independent of the engine's search. Compared impact by impact from
  // the engine's own state (the bouncing ball is chaotic, so trajectories cannot be compared).
  core::Scene s = scene_3d(1, 5.0, core::BoundaryType::VibratingPlate, 1.0, 1e300);
  const double A = 0.5, w = 2.0;  // Gamma = A w^2 / g = 2
  s.boundary.Gamma = A * w * w, s.boundary.omega = w, s.boundary.amplitude = A;
  core::Engine3D e(s);
  e.set_particle(0, 1.0, 2.0, 3.0, 0.3, -0.2, 1.5);
  const auto next_wall = [&e] {
    core::EventKind k;
    do k = e.step();
    while (k != core::EventKind::Wall && k != core::EventKind::Stopped);
    return k;
  };
  ASSERT_EQ(next_wall(), core::EventKind::Wall);
  for (int impact = 0; impact < 300; ++impact) {
    const double t0 = e.time(), h0 = e.z(0) - 0.5, v0 = e.vz(0);
    const auto gap = [&](double u) { return h0 + v0 * u - 0.5 * u * u - A * std::sin(w * (t0 + u)); };
    const double ds = 2.0 * M_PI / w / 4000.0;
    double lo = ds * 1e-3, hi = lo;
    while (gap(hi) > 0.0) lo = hi, hi += ds;
    for (int k = 0; k < 200; ++k) (gap(0.5 * (lo + hi)) > 0.0 ? lo : hi) = 0.5 * (lo + hi);
    ASSERT_EQ(next_wall(), core::EventKind::Wall);
    ASSERT_NEAR(e.time(), t0 + hi, 1e-9 * std::max(1.0, hi)) << impact;
    const double vin = v0 - (e.time() - t0), v_plate = A * w * std::cos(w * e.time());
    EXPECT_NEAR(e.vz(0), 2.0 * v_plate - vin, 1e-9 * std::max(1.0, std::abs(vin))) << impact;
  }
  EXPECT_EQ(e.vx(0), 0.3);
  EXPECT_EQ(e.vy(0), -0.2);
}

// ---- Scenes --------------------------------------------------------------------------------

TEST(Scene3D, KeysAndRangesAreChecked) {
  const core::Scene a = core::load_scene_yaml(
      "dimension: 3\nN: 10\nrestitution: 1\nL_hat: 5\nduration: 1\nboundary: {type: thermal_wall, Lambda: 2}\n");
  EXPECT_EQ(a.width, 5.0);
  EXPECT_EQ(a.depth, 5.0);
  const core::Scene b = core::load_scene_yaml(
      "dimension: 3\nN: 10\nrestitution: 1\nwidth: 4\ndepth: 7\nduration: 1\nboundary: {type: thermal_wall, Lambda: "
      "2}\n");
  EXPECT_EQ(b.width, 4.0);
  EXPECT_EQ(b.depth, 7.0);
  EXPECT_EQ(core::load_scene_yaml(core::scene_to_yaml(b)).depth, 7.0);
  for (const char* bad : {"L_hat: 2\n", "width: 4\n", "L_hat: 5\ndepth: 5\n", ""}) {
    try {
      core::load_scene_yaml(std::string("dimension: 3\nN: 10\nrestitution: 1\nduration: 1\nboundary: {type: floor}\n") +
                            bad);
      ADD_FAILURE() << bad;
    } catch (const core::SceneError& e) {
      const std::string what = e.what();
      EXPECT_TRUE(what.find("L_hat") != std::string::npos || what.find("depth") != std::string::npos) << what;
    }
  }
}

// ---- The periodic elastic box: the hard-sphere fluid's equation of state and collision rate --

// The pressure through the collision virial, P / (n kT) = 1 + (virial / 3 T) / (N kT), and the
// collision rate per sphere through the count, 4 n d^2 g(d) sqrt(pi kT / m) (Enskog with the
// true contact value g(d) = (Z - 1) / (4 phi) is exact for hard spheres), as a periodic_box
// scene reports them: against Carnahan-Starling to its known accuracy (it runs low by up to
// ~0.5 % here), and tighter against Kolafa's equation of state, accurate to ~0.05 % in this
// range, with error bars that cover the scatter of the blocks. Energy stays exact, no pair
// overlaps; the total momentum stays 0 (a direct engine on the same scene).
TEST(Box3D, PressureAndCollisionRateAreTheHardSphereFluids) {
  const long N = 2000;
  for (const double phi : {0.1, 0.2, 0.3, 0.4, 0.45}) {
    const double L = std::cbrt(double(N) * M_PI / (6.0 * phi));
    const double g_kolafa = (core::kolafa(phi) - 1.0) / (4.0 * phi), n = 6.0 * phi / M_PI;
    std::ostringstream yaml;
    yaml.precision(17);
    yaml << "dimension: 3\nN: " << N << "\nrestitution: 1\nL_hat: " << L << "\nwarmup: " << 30.0 / (1.0 + 10.0 * phi)
         << "\nduration: " << 1.2e6 / (double(N) * 4.0 * n * g_kolafa * std::sqrt(M_PI))  // ~6e5 collisions
         << "\nboundary: {type: periodic_box, packing_fraction: " << phi << "}\n";
    const core::Scene s = core::load_scene_yaml(yaml.str());
    EXPECT_NEAR(s.boundary.height, L, 1e-9 * L);
    const core::BoxSummary r = core::run_box(s);
    ASSERT_EQ(r.blocks_completed, s.blocks);
    EXPECT_NEAR(r.packing_fraction, phi, 1e-12);
    const double Z = r.compressibility.value, rate = r.collision_rate.value;
    EXPECT_NEAR(Z / r.compressibility_cs, 1.0, 0.006) << "phi " << phi << ": Z " << Z;
    EXPECT_NEAR(Z / r.compressibility_kolafa, 1.0, 0.003) << "phi " << phi << ": Z " << Z;
    EXPECT_NEAR(rate / r.collision_rate_enskog, 1.0, 0.003) << "phi " << phi;
    // The error bars are real and small enough that the comparisons above mean something.
    EXPECT_GT(r.compressibility.error, 0.0);
    EXPECT_LT(r.compressibility.error, 0.002 * Z);
    EXPECT_GT(r.collision_rate.error, 0.0);
    EXPECT_LT(r.collision_rate.error, 0.002 * rate);
    EXPECT_LT(std::abs(r.energy_residual), 1e-10);
    EXPECT_GT(r.min_separation, 1.0 - 1e-9);
    std::printf(
        "box phi %.2f: Z %.4f +- %.4f (CS %.4f, Kolafa %.4f), rate / Enskog(Kolafa g) %.4f +- %.4f, %lld "
        "collisions\n",
        phi, Z, r.compressibility.error, r.compressibility_cs, r.compressibility_kolafa, rate / r.collision_rate_enskog,
        r.collision_rate.error / r.collision_rate_enskog, r.collisions);
  }
}

TEST(Box3D, MomentumStaysZero) {
  core::Scene s = core::load_scene_yaml(
      "dimension: 3\nN: 2000\nrestitution: 1\nL_hat: 16\nduration: 20\n"
      "boundary: {type: periodic_box, packing_fraction: 0.4}\n");
  core::Engine3D e(s);
  e.advance_to(20.0);
  EXPECT_GT(e.collisions(), 100000);
  double p[3] = {0.0, 0.0, 0.0};
  for (long i = 0; i < e.N(); ++i) p[0] += e.vx(i), p[1] += e.vy(i), p[2] += e.vz(i);
  EXPECT_LT(std::abs(p[0]) + std::abs(p[1]) + std::abs(p[2]), 1e-9 * std::sqrt(double(e.N())));
  EXPECT_GT(e.min_gap(), -1e-9);
}

TEST(Box3D, SceneKeysAndRangesAreChecked) {
  const std::string base = "N: 1000\nrestitution: 1\nL_hat: 10\nduration: 1\n";
  const core::Scene a = core::load_scene_yaml("dimension: 3\n" + base + "boundary: {type: periodic_box, height: 20}\n");
  EXPECT_EQ(a.boundary.height, 20.0);
  EXPECT_EQ(core::load_scene_yaml(core::scene_to_yaml(a)).boundary.height, 20.0);
  EXPECT_EQ(a.initial_temperature, 1.0);  // m g d: the box's unit
  // Each bad scene names its key.
  const std::pair<std::string, const char*> bad[] = {
      {"dimension: 2\n" + base + "boundary: {type: periodic_box, height: 20}\n", "boundary.type"},
      {"dimension: 3\n" + base + "boundary: {type: periodic_box}\n", "boundary.height"},
      {"dimension: 3\n" + base + "boundary: {type: periodic_box, height: 20, packing_fraction: 0.3}\n",
       "boundary.height"},
      {"dimension: 3\n" + base + "boundary: {type: periodic_box, height: 2}\n", "boundary.height"},
      {"dimension: 3\n" + base + "boundary: {type: periodic_box, packing_fraction: 0.6}\n",
       "boundary.packing_fraction"},
      {"dimension: 3\n" + base + "boundary: {type: periodic_box, packing_fraction: 0}\n", "boundary.packing_fraction"},
      {"dimension: 3\nN: 10\nrestitution: 1\nL_hat: 10\nduration: 1\n"
       "boundary: {type: periodic_box, packing_fraction: 0.5}\n",
       "boundary.packing_fraction"},  // L_z = 0.1 d
      {"dimension: 3\nN: 1000\nrestitution: 0.9\nL_hat: 10\nduration: 1\n"
       "boundary: {type: periodic_box, height: 20}\n",
       "'restitution'"},
      {"dimension: 3\n" + base + "tc: 1e-4\nboundary: {type: periodic_box, height: 20}\n", "'tc'"},
      {"dimension: 3\n" + base + "sample_interval: 0.1\nboundary: {type: periodic_box, height: 20}\n",
       "'sample_interval'"},
      {"dimension: 3\n" + base + "boundary: {type: periodic_box, height: 20, Lambda: 3}\n", "boundary.Lambda"}};
  for (const auto& [yaml, key] : bad) {
    try {
      core::load_scene_yaml(yaml);
      ADD_FAILURE() << yaml;
    } catch (const core::SceneError& e) {
      EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
    }
  }
  // A box has no stream: the sample stream (the nodes, bags, analyses) refuses it by name.
  try {
    core::SampleStream stream(a, nullptr);
    ADD_FAILURE() << "a periodic box streamed";
  } catch (const core::SceneError& e) {
    EXPECT_NE(std::string(e.what()).find("periodic_box"), std::string::npos) << e.what();
  }
}
