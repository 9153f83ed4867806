// Pieces both engines share: why a run stopped, what an event was, the engine-local clock, the
// wall-clock stop and the bookkeeping of one bottom-wall impact.
#pragma once

#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <vector>

#include "granular_langevin/core/engine/collapse_detector.hpp"
#include "granular_langevin/core/engine/observers.hpp"
#include "granular_langevin/core/engine/plate.hpp"
#include "granular_langevin/core/engine/random.hpp"
#include "granular_langevin/core/engine/tallies.hpp"
#include "granular_langevin/core/measure/com_integrals.hpp"
#include "granular_langevin/core/platform/memory_limit.hpp"
#include "granular_langevin/core/scene.hpp"

namespace granular_langevin::core {

// ResolutionLost: a particle was launched (or found) above kResolvedHeight d (scene.hpp).
enum class StopReason { None, Collapsed, MaxEvents, MaxWallTime, ResolutionLost };
const char* to_string(StopReason reason);

// What one processed event was (for tests and tools that follow a run event by event).
// Cell: a 2D particle crossed into another neighbour cell (no physics happens).
// NotDue: nothing was processed, because bookkeeping at the head of the queue (2D stale pair
// renewals) moved the next event past the time asked for; advance_to looks again.
enum class EventKind { Pair, Wall, ImpactCheck, Detach, Cell, Stopped, NotDue };

inline double steady_seconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// The engines keep trajectories in a local time that is folded back to ~0 now and then, so that
// g t^2 / 2 stays near the heights it is added to. With a plate the clock folds by whole plate
// periods, so the plate phase omega t_local is the lab phase and never needs sin(omega t_large).
class LocalClock {
 public:
  explicit LocalClock(double plate_period = 0.0) : period_(plate_period) {}

  double base() const { return period_ > 0.0 ? double(periods_) * period_ : offset_; }  // [time]

  // Fold at local time `now`; returns the offset to subtract from every local time.
  double fold(double now) {
    if (period_ > 0.0) {
      const long long k = static_cast<long long>(std::floor(now / period_));
      periods_ += k;
      return double(k) * period_;
    }
    offset_ += now;
    return now;
  }

  // Plate phase omega t_local mod 2 pi [rad] (0 without a plate).
  double phase(double t_local, double omega) const {
    if (!(period_ > 0.0)) return 0.0;
    // The local time stays within a few periods, so x - 2 pi floor(x / 2 pi) loses no more than
    // fmod's exact result would (an ulp of x ~ 1e-15 rad), at a fraction of its cost (fmod was
    // 3 % of a streamed run, called once per sample and per plate search).
    const double x = omega * t_local;
    const double p = x - 2.0 * M_PI * std::floor(x * (0.5 / M_PI));
    return p < 0.0 ? 0.0 : (p >= 2.0 * M_PI ? 0.0 : p);
  }

 private:
  double period_;
  long long periods_ = 0;  // whole plate periods folded into the base time
  double offset_ = 0.0;    // folded time without a plate [time]
};

// The scene's bottom wall and its impact law for the normal velocity (riding the plate is the
// 1D engine's own business). Its random stream is the scene seed's stream 2.
class Bottom {
 public:
  Bottom(const Scene& scene) : rng_(make_rng(scene.seed, 2)) {
    const BoundarySpec& b = scene.boundary;
    switch (b.type) {
      case BoundaryType::VibratingPlate:
        plate_ = std::make_unique<Plate>(b.amplitude, b.omega, scene.gravity, b.restitution);
        break;
      case BoundaryType::ThermalWall:
        kT_over_m_ = b.temperature / scene.mass;
        break;
      case BoundaryType::Floor:
        floor_e_ = b.restitution;
        break;
      case BoundaryType::PeriodicBox:  // no bottom
        break;
    }
  }

  const Plate* plate() const { return plate_.get(); }
  // Lowest height the wall surface reaches: -A0 for a plate, else 0 [length].
  double lowest() const { return plate_ ? -plate_->amplitude() : 0.0; }

  // Normal velocity after an impact at vin on a wall moving at wall_velocity: the plate's
  // bounce, a draw from the thermal wall's flux law, or the floor's -e vin.
  double rebound(double vin, double wall_velocity) {
    if (plate_) return plate_->bounce(vin, wall_velocity);
    if (kT_over_m_ > 0.0) return thermal_wall_speed(rng_, kT_over_m_);
    return -floor_e_ * vin;
  }

 private:
  std::unique_ptr<Plate> plate_;
  double kT_over_m_ = 0.0;  // thermal wall k T0 / m [length^2/time^2]; 0 = no thermal wall
  double floor_e_ = 1.0;    // static floor restitution
  Rng rng_;
};

// The restitution of a pair collision, with the TC model (docs/physics.md): a collision within
// t_c of either particle's previous one is elastic, so that a cluster cannot collapse in finite
// time. One rule for both engines.
class PairRestitution {
 public:
  explicit PairRestitution(const Scene& s) : r_(s.restitution), tc_(s.tc) {
    if (s.tc > 0.0) last_.assign(s.N, -std::numeric_limits<double>::infinity());
  }
  // For particles i and j colliding at local time t, which becomes the last collision of both.
  double plain() const { return r_; }  // the scene's r, before the TC model
  double operator()(long i, long j, double t) {
    if (last_.empty()) return r_;
    const double r = t - last_[i] < tc_ || t - last_[j] < tc_ ? 1.0 : r_;
    last_[i] = last_[j] = t;
    return r;
  }
  void fold(double offset) {  // the local clock moved back by `offset`
    for (double& t : last_) t -= offset;
  }

 private:
  double r_, tc_;
  std::vector<double> last_;  // local time of each particle's last pair collision (TC model only)
};

// What both engines share around their events (CRTP: Derived supplies kBytesPerParticle,
// kParticles, next_event_time(), process_next_event(until), which processes the next event
// if it is due by local time `until`, else returns NotDue, and calls finish_event() after it,
// total_energy(), and credit_work_in_progress(), which tallies work done but not yet counted):
// the local clock, the advance loop, the run limits, the event and collision counts, and the
// scene's constants, bottom, COM integrals, energy audit and round-off watch.
template <class Derived>
class EventLoop {
 public:
  static constexpr double kNoLimit = std::numeric_limits<double>::infinity();

  // Process every event up to absolute time t_end (then the clock reads t_end). Returns false if
  // the run stopped early: collapse, max_events or max_wall_seconds (see stop_reason()), or
  // an interrupt (watch()), after which the run goes on from where it was by the next call.
  bool advance_to(double t_end) {
    if (stop_ != StopReason::None) return false;
    for (;;) {
      const double target = t_end - clock_.base();  // local; changes when a rebase folds time
      if (!(self().next_event_time() <= target)) {
        if (target > now_) now_ = target;
        return true;
      }
      if (self().process_next_event(target) == EventKind::Stopped || stop_ != StopReason::None) return false;
      if ((events_ & (kInterruptEvents - 1)) == 0 && interrupted()) return false;
    }
  }
  // Flags (null: none) that, once either is true, end advance_to early. Looked at every
  // kInterruptEvents events, not per unit of simulated time: a pile near rest makes millions
  // of events per time unit, and a stop must still be seen at once.
  void watch(const std::atomic<bool>* a, const std::atomic<bool>* b = nullptr) { interrupt_ = {a, b}; }
  bool interrupted() const {
    for (const std::atomic<bool>* f : interrupt_)
      if (f && f->load(std::memory_order_relaxed)) return true;
    return false;
  }
  // Process exactly the next event, whenever it is; Stopped if the run cannot go on.
  EventKind step() { return stop_ != StopReason::None ? EventKind::Stopped : self().process_next_event(kNoLimit); }

  double time() const { return clock_.base() + now_; }  // absolute simulated time
  StopReason stop_reason() const { return stop_; }
  long long events() const { return events_; }
  long long collisions() const {  // pair + wall collisions
    return obs_.tallies_before_averaging.pair_collisions + obs_.tallies.pair_collisions +
           obs_.tallies_before_averaging.wall_collisions + obs_.tallies.wall_collisions;
  }

  // Averaging: zero the moments and tallies and take Z(now) as the reference height.
  void start_averaging() {
    self().credit_work_in_progress();
    obs_.integ.advance_to(now_);
    obs_.integ.clear();
    obs_.integ.set_shift(Z());
    obs_.tallies_before_averaging += obs_.tallies;
    obs_.tallies = Tallies{};
  }
  ComMoments moments() {  // integrals since start_averaging(), up to now
    obs_.integ.advance_to(now_);
    return obs_.integ.moments();
  }
  // false: no moments (a sample stream reads the state at its samples); moments() stays zero.
  void keep_moments(bool on) { obs_.integ.keep_moments(on); }
  // Energy audit over the whole run: (E_now - E_0) - (wall input - pair loss + snap), relative
  // to the largest of |E_0|, |E_now|, the input and the loss. Round-off level when all is well.
  double energy_residual() {
    self().credit_work_in_progress();
    Tallies life = obs_.tallies_before_averaging;
    life += obs_.tallies;
    return audit_residual(energy_0_, self().total_energy(), life);
  }

  long N() const { return N_; }
  const Scene& scene() const { return scene_; }
  const Plate* plate() const { return plate_; }
  double plate_phase() const { return phase_at(now_); }  // omega t mod 2 pi [rad], 0 without a plate
  double Z() const { return obs_.integ.Z(now_); }
  double z_shift() const { return obs_.integ.shift(); }  // reference height of the moments [length]
  double V() const { return obs_.integ.V(now_); }
  double K() const { return obs_.integ.K(now_); }      // total kinetic energy, O(1) [energy]
  double K_x() const { return obs_.integ.K_x(now_); }  // its horizontal part (0 in 1D) [energy]
  double min_gap() const { return obs_.min_gap; }      // smallest pair gap (centre distance minus d) seen [length]
  double min_wall_clearance() const { return obs_.min_clear; }  // particle bottom minus wall [length]
  // Highest centre seen [length]: positions carry a round-off of a few ulps of this, which
  // bounds how well gaps and clearances can be resolved.
  double max_height() const { return obs_.max_height; }
  bool collapsed() const { return obs_.detector.collapsed(); }
  Tallies tallies() const { return obs_.tallies; }  // since start_averaging()

 protected:
  // Runs before Derived allocates its per-particle arrays: an N that cannot fit is refused.
  EventLoop(const Scene& scene)
      : clock_(scene.boundary.period()),
        N_(checked(scene).N),
        m_(scene.mass),
        d_(scene.diameter),
        g_(scene.gravity),
        bottom_(scene),
        plate_(bottom_.plate()),
        restitution_(scene),
        obs_(scene),
        scene_(scene),
        max_events_(scene.max_events),
        max_wall_seconds_(scene.max_wall_seconds),
        wall_start_(steady_seconds()) {}

  double phase_at(double t_local) const { return clock_.phase(t_local, scene_.boundary.omega); }

  // After each event: the event-count limit; the wall clock only after a rebase (a system call).
  void finish_event(bool rebased) {
    if (stop_ != StopReason::None) return;  // the event's own stop (resolution) is the reason
    if (rebased && max_wall_seconds_ > 0.0 && steady_seconds() - wall_start_ > max_wall_seconds_)
      stop_ = StopReason::MaxWallTime;
    if (max_events_ > 0 && events_ >= max_events_) stop_ = StopReason::MaxEvents;
  }

  double now_ = 0.0;  // local time [time]
  LocalClock clock_;
  long long events_ = 0, events_at_rebase_ = 0;
  StopReason stop_ = StopReason::None;

  const long N_;
  const double m_, d_;  // mass [mass], diameter [length]
  double g_;            // gravity [length/time^2] (0 in a periodic box)
  Bottom bottom_;
  const Plate* plate_;  // the bottom's plate, or null
  PairRestitution restitution_;
  long long rebase_every_ = 0;  // events between rebases
  double rebase_after_ = 0.0;   // local time that forces a rebase [time]
  Observers obs_;               // integrals, tallies, audit extremes, collapse detector
  double energy_0_ = 0.0;       // total energy at the start, the audit's reference [energy]
  Scene scene_;                 // last: the event loop's hot members above share cache lines

  // Called with each new record height (an apex at launch, the top at a rebase) [length].
  void check_resolution(double height, double diameter) {
    if (!(height <= kResolvedHeight * diameter) && stop_ == StopReason::None) stop_ = StopReason::ResolutionLost;
  }

 private:
  Derived& self() { return static_cast<Derived&>(*this); }
  static const Scene& checked(const Scene& scene) {  // before any per-particle array
    require_memory(scene.N, Derived::kBytesPerParticle, Derived::kParticles);
    return scene;
  }
  static constexpr long long kInterruptEvents = 4096;  // a power of two
  long long max_events_;
  double max_wall_seconds_;
  double wall_start_;  // steady-clock seconds at construction
  std::array<const std::atomic<bool>*, 2> interrupt_{nullptr, nullptr};
};

// Slowest rebound off the bottom whose next contact can still be timed [length/time]: its flight,
// of height w^2 / 2 (g + a) with g + a <= g (1 + Gamma) on a plate (Gamma = 0 on a floor), must
// clear 64 ulps of `reach` [length], the magnitude of the heights and free-fall intercepts the
// gap is computed from. Slower rebounds find their contact again at once, forever (seen: rods
// at rest on a plate, rattling at the gaps' round-off with time standing still).
inline double resolvable_rebound_speed(double g, double Gamma, double reach) {
  constexpr double kGapUlps = 64.0;
  return std::sqrt(2.0 * g * (1.0 + Gamma) * kGapUlps * std::numeric_limits<double>::epsilon() * reach);
}

}  // namespace granular_langevin::core
