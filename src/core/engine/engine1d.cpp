#include "granular_langevin/core/engine/engine1d.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

namespace granular_langevin::core {

namespace {
constexpr double kNever = EventTree::kNever;
}  // namespace

const char* to_string(StopReason reason) {
  switch (reason) {
    case StopReason::None:
      return "none";
    case StopReason::Collapsed:
      return "collapsed";
    case StopReason::MaxEvents:
      return "max_events";
    case StopReason::MaxWallTime:
      return "max_wall_seconds";
    case StopReason::ResolutionLost:
      return "resolution_lost";
  }
  return "?";
}

Engine1D::Engine1D(const Scene& scene)
    : EventLoop(scene), can_ride_(scene.boundary.type != BoundaryType::ThermalWall), tree_(static_cast<int>(scene.N)) {
  const double floor_height = -bottom_.lowest();  // the rods' bottoms start above +A0 or 0

  // Initial state: an ideal isothermal column at the initial temperature (the exact 1D
  // equilibrium of section 4.1): point heights are sorted exponentials, rods stacked on them.
  Rng init = make_rng(scene.seed, 1);
  const double kT = scene.initial_temperature;
  const double ell = kT / (m_ * g_);
  std::vector<double> y(N_);
  for (auto& yi : y) yi = -ell * std::log(uniform_open_closed(init));
  std::sort(y.begin(), y.end());
  b_.resize(N_);
  u_.resize(N_);
  for (long i = 0; i < N_; ++i) {
    b_[i] = floor_height + y[i] + (double(i) + 0.5) * d_;
    u_[i] = std::sqrt(kT / m_) * standard_normal(init);
  }

  rebase_every_ = std::max<long long>(1 << 16, 8LL * N_);
  rebase_after_ = plate_ ? 4.0 * plate_->period() : std::sqrt(kT / m_) / g_;
  energy_0_ = total_energy();
  rebase();
}

double Engine1D::z(long i) const {
  if (i < riding_) return support_height() + (double(i) + 0.5) * d_;
  return b_[i] + now_ * (u_[i] - 0.5 * g_ * now_);
}

double Engine1D::v(long i) const {
  if (i < riding_) return support_velocity();
  return u_[i] - g_ * now_;
}

void Engine1D::set_rod(int i, double z, double v) {
  u_[i] = v + g_ * now_;
  b_[i] = z - now_ * (u_[i] - 0.5 * g_ * now_);
}

double Engine1D::kinetic_energy() const {
  double K = 0.0;
  for (long i = 0; i < N_; ++i) K += 0.5 * m_ * v(i) * v(i);
  return K;
}

double Engine1D::total_energy() const {
  double U = 0.0;
  for (long i = 0; i < N_; ++i) U += m_ * g_ * z(i);
  return kinetic_energy() + U;
}

// ---------------------------------------------------------------------------------------------
// Predictions

void Engine1D::predict_pair(int i) { tree_.set(i, pair_time(i)); }

double Engine1D::pair_time(int i) const {
  double t;
  if (i + 1 < riding_) {
    t = kNever;  // two rods of the riding stack: they move as one
  } else if (i + 1 == riding_) {
    // The first free rod against the riding stack: the bottom raised by the stack's height.
    const double h0 = z(i + 1) - (double(riding_) + 0.5) * d_;
    t = now_ + (plate_ ? plate_->time_of_impact(h0, v(i + 1), phase_at(now_)) : fall_time(h0, v(i + 1), g_));
  } else {
    const double w = u_[i] - u_[i + 1];  // approach speed, frame-independent
    if (!(w > 0.0)) {
      t = kNever;
    } else {
      t = (b_[i + 1] - b_[i] - d_) / w;  // gap(t) = (b_{i+1} - b_i - d) - w t
      if (t < now_) t = now_;
    }
  }
  return t;
}

void Engine1D::predict_boundary() {
  double t;
  if (riding_) {
    boundary_event_ = BoundaryEvent::Detach;  // a static floor never lets go
    t = plate_ ? now_ + plate_->time_to_detach(phase_at(now_)) : kNever;
  } else if (plate_) {
    const Plate::ImpactPlan plan = plate_->plan_impact(z(0) - 0.5 * d_, v(0), phase_at(now_));
    boundary_event_ = plan.exact ? BoundaryEvent::PlateHit : BoundaryEvent::ImpactCheck;
    t = now_ + plan.time;
  } else {
    boundary_event_ = BoundaryEvent::WallHit;
    t = now_ + fall_time(z(0) - 0.5 * d_, v(0), g_);
  }
  tree_.set(boundary_slot(), t);
}

void Engine1D::schedule_plate_search() {
  boundary_event_ = BoundaryEvent::PlateHit;
  tree_.set(boundary_slot(), now_ + plate_->time_of_impact(z(0) - 0.5 * d_, v(0), phase_at(now_)));
}

void Engine1D::predict_all() {
  for (int i = 0; i + 1 < N_; ++i) predict_pair(i);
  predict_boundary();
}

// ---------------------------------------------------------------------------------------------
// Events

EventKind Engine1D::process_next_event(double /*until*/) {
  const double t = tree_.min_time();
  if (!(t < kNever) || obs_.detector.step(t - now_)) {
    stop_ = StopReason::Collapsed;  // no finite event left, or events piling up at one instant
    return EventKind::Stopped;
  }
  now_ = t;
  ++events_;
  const int slot = tree_.min_slot();
  EventKind kind = EventKind::Pair;
  if (slot == boundary_slot())
    kind = boundary_collision();
  else
    pair_collision(slot);

  const bool rebasing = events_ - events_at_rebase_ >= rebase_every_ || now_ >= rebase_after_;
  if (rebasing) rebase();
  finish_event(rebasing);
  return kind;
}

void Engine1D::pair_collision(int i) {
  if (i + 1 == riding_) {
    // The first free rod meets the riding stack. Arriving slower than the lock speed it is at
    // the end of its own chattering series on the stack: it joins it (or, were the plate about
    // to let go, leaves at the lock speed), as rod 0 does on the plate; otherwise it knocks
    // the whole stack loose and the collisions run down the column as free rods.
    if (restitution_.plain() * (v(i) - v(i + 1)) < lock_speed_) {  // its rebound would be below it
      join_riding_stack();
      predict_range_around(i);
      return;
    }
    release_stack();
  }
  const double t = now_;
  const double ui = u_[i], uj = u_[i + 1];
  const double w = ui - uj;
  const double gap = (b_[i + 1] - b_[i] - d_) - w * t;
  obs_.gap(gap);
  if (w > 0.0) {
    const double r = restitution_(i, i + 1, t);
    const double delta = 0.5 * (1.0 + r) * w;
    u_[i] = ui - delta;
    u_[i + 1] = uj + delta;
    b_[i] += delta * t;
    b_[i + 1] = b_[i] + d_ + (u_[i] - u_[i + 1]) * t;  // snap to contact
    const double loss = 0.25 * m_ * (1.0 - r * r) * w * w;
    obs_.pair<false>({t, loss, m_ * delta, 0.0, -(m_ * g_ * gap), 0.0});
  }
  predict_range_around(i);
}

void Engine1D::predict_range_around(int i) {
  // Re-predict the three pairs (or the boundary) whose rods changed, as one contiguous range of
  // leaves so that their shared ancestors in the event tree are repaired once.
  double times[3];
  int first = i, count = 0;
  if (i > 0)
    first = i - 1, times[count++] = pair_time(i - 1);
  else
    predict_boundary();
  times[count++] = pair_time(i);
  if (i + 2 < N_) times[count++] = pair_time(i + 1);
  tree_.set_range(first, times, count);
}

EventKind Engine1D::boundary_collision() {
  switch (boundary_event_) {
    case BoundaryEvent::ImpactCheck:
      // The lower bound is reached: the exact search, started from here (never the cheap bound
      // again, which round-off could re-trigger at the same instant).
      schedule_plate_search();
      return EventKind::ImpactCheck;
    case BoundaryEvent::Detach:
      release_stack();
      return EventKind::Detach;
    case BoundaryEvent::PlateHit: {
      const double phase = phase_at(now_);
      wall_impact(plate_->height(phase), plate_->velocity(phase));
      return EventKind::Wall;
    }
    case BoundaryEvent::WallHit:
      wall_impact(0.0, 0.0);
      return EventKind::Wall;
  }
  return EventKind::Wall;
}

void Engine1D::wall_impact(double z_wall, double wall_velocity) {
  const double zc = z_wall + 0.5 * d_;  // rod centre at contact
  const double clearance = z(0) - zc;
  obs_.clearance(clearance);
  const double vin = v(0);
  // Contact found with the rod not approaching: round-off of the gap, which near the end of a
  // chattering series (gap ~ w^2 / 2 (g + a), below the plate height's own round-off once w is
  // ~1e-8 A0 omega) would otherwise find the same contact again at the same instant, forever.
  // Below the lock speed that is the chattering limit, so the locking rule below takes it.
  const bool chatter_limit = can_ride_ && vin - wall_velocity < lock_speed_;
  if (!(vin < wall_velocity) && !chatter_limit) {  // separating: nothing happens
    predict_boundary();
    return;
  }
  double vout = bottom_.rebound(vin, wall_velocity);
  bool lock = false;
  if (can_ride_ && vout - wall_velocity < lock_speed_) {
    // Chattering guard (docs/physics.md §5): ride the plate while it pushes (rest on a
    // floor); otherwise leave at w_lock so that round-off cannot bring the rod back at once.
    lock = support_can_carry();
    vout = wall_velocity + (lock ? 0.0 : lock_speed_);
  }
  const WallRecord impact{now_, vin, vout, zc, wall_velocity, clearance};
  obs_.wall(impact);
  check_resolution(obs_.max_height, d_);
  set_rod(0, zc, vout);
  obs_.wall_jump(impact);
  if (lock) start_riding();
  predict_boundary();
  if (N_ > 1) predict_pair(0);
}

void Engine1D::set_lock_speed() {
  // A chattering series must lock while its last bounce can still be timed; below that (seen:
  // rods on a plate with e_w = 0.5 rattling at ~5e-8 relative speed, 1e-8 A0 omega being 5e-9)
  // a column at rest never forms its riding stack and burns events without advancing time.
  // The rods' free-fall intercepts reach |z| + t |v| + g t^2 / 2 before the next rebase. What
  // the lock skips is tiny: rebounds slower than a few 1e-6 A0 omega in Fig. 3's scene (up to
  // c/g ~ 170 of local time, reach ~4e4 d). A static floor is a plate with A0 = 0.
  const double t_max = rebase_after_ + (plate_ ? plate_->period() : 0.0);  // before a rebase
  const double A0 = plate_ ? plate_->amplitude() : 0.0, w = plate_ ? plate_->omega() : 0.0;
  const double reach = A0 + double(N_) * d_ + t_max * A0 * w + 0.5 * g_ * t_max * t_max;
  lock_speed_ = std::max(plate_ ? plate_->lock_speed() : 0.0,
                         resolvable_rebound_speed(g_, plate_ ? plate_->Gamma() : 0.0, reach));
}

bool Engine1D::support_can_carry() const {
  // The plate pushes while its acceleration is above -g (sin <= 1/Gamma), and the lift-off is
  // not this very instant; a floor always carries.
  if (!plate_) return true;
  const double phase = phase_at(now_);
  return std::sin(phase) <= 1.0 / plate_->Gamma() && plate_->time_to_detach(phase) > 1e-9 * plate_->period();
}

void Engine1D::start_riding() {
  lock_energy_ = 0.5 * m_ * v(0) * v(0) + m_ * g_ * z(0);
  lock_time_ = now_;
  riding_ = 1;
  resync_integrals();
}

void Engine1D::join_riding_stack() {
  credit_locked_interval();  // the ride so far, with the stack as it was
  const long k = riding_;    // the joining rod
  const double vp = support_velocity();
  const double top = support_height() + (double(k) + 0.5) * d_;  // its centre on the stack
  const double vin = v(k), zin = z(k);
  // Joining, it takes the plate's velocity; if the plate is about to let go it leaves at the
  // lock speed instead. Either way the plate's push reaches it through the k rods below: their
  // contacts carry the impulse, and the plate does the work (tallied as a wall impact at rod
  // 0's contact, which keeps the energy audit, the mean force and the virial closed).
  const bool join = support_can_carry();
  const double vout = vp + (join ? 0.0 : lock_speed_);
  const WallRecord push{now_, vin, vout, z(0), vp, zin - top};
  obs_.gap(zin - top);
  obs_.wall(push, true);
  obs_.tallies.pair_impulse += double(k) * (m_ * (vout - vin));
  ++obs_.tallies.pair_collisions;  // a completely inelastic one, with the top of the stack
  obs_.wall_jump(push);
  set_rod(static_cast<int>(k), top, vout);
  if (join) {
    ++riding_;
    resync_integrals();
  }
}

void Engine1D::credit_locked_interval() {
  if (!riding_) return;
  const double zc = support_height() + 0.5 * d_, vw = support_velocity();
  const double E = 0.5 * m_ * vw * vw + m_ * g_ * zc;  // rod 0's; every riding rod's changes alike
  // While riding, the bottom's normal force k m (g + a0) did all the work on the k rods, and
  // the contact above rod j (j < k - 1) carried (k - 1 - j) m (g + a0).
  const double k = double(riding_);
  const double duration = now_ - lock_time_;
  double v_lock = 0.0, plate_virial = 0.0;  // a floor: a0 = 0 at height 0
  if (plate_) {
    const double phase = phase_at(now_), phase_lock = phase_at(lock_time_);
    const double w = plate_->omega(), A0 = plate_->amplitude();
    const double int_sin = (std::cos(phase_lock) - std::cos(phase)) / w;
    const double int_sin2 = 0.5 * duration - (std::sin(2 * phase) - std::sin(2 * phase_lock)) / (4 * w);
    v_lock = plate_->velocity(phase_lock);
    plate_virial = g_ * A0 * int_sin - A0 * A0 * w * w * int_sin2 - 0.5 * d_ * A0 * w * w * int_sin;
  }
  const double impulse = m_ * (vw - v_lock) + m_ * g_ * duration;  // on one rod
  obs_.tallies.wall_input += k * (E - lock_energy_);
  obs_.tallies.wall_work += k * (E - lock_energy_);
  obs_.tallies.wall_impulse += k * impulse;
  obs_.tallies.pair_impulse += 0.5 * k * (k - 1.0) * impulse;
  obs_.tallies.wall_virial += k * m_ * (plate_virial + 0.5 * d_ * g_ * duration);
  lock_time_ = now_;  // the rest of the ride is credited from here
  lock_energy_ = E;
}

void Engine1D::release_stack() {
  credit_locked_interval();
  const double h = support_height(), vp = support_velocity();
  const long k = riding_;
  riding_ = 0;
  for (long i = 0; i < k; ++i) set_rod(static_cast<int>(i), h + (double(i) + 0.5) * d_, vp);
  resync_integrals();
  // Free again, in contact and at one velocity: the stack's inner pairs stay at "never", the
  // boundary is rod 0 at the plate, and the top pair a pair of free rods.
  predict_boundary();
  if (k < N_) predict_pair(static_cast<int>(k) - 1);
}

void Engine1D::resync_integrals() {
  obs_.integ.advance_to(now_);
  double sum_z = 0.0, P = 0.0, K = 0.0;
  for (long i = riding_; i < N_; ++i) {
    const double vi = v(i);
    sum_z += z(i);
    P += m_ * vi;
    K += 0.5 * m_ * vi * vi;
  }
  // The riding rods' mean heights, (i + 1/2) d above the plate's mean; their sinusoid is added
  // by the integrals.
  sum_z += 0.5 * double(riding_) * double(riding_) * d_;
  obs_.integ.reset_state(now_, sum_z, P, K, static_cast<int>(riding_));
}

void Engine1D::rebase() {
  obs_.integ.advance_to(now_);
  const double offset = clock_.fold(now_);
  std::vector<double>& zs = scratch_z_;
  std::vector<double>& vs = scratch_v_;
  zs.resize(N_);
  vs.resize(N_);
  for (long i = 0; i < N_; ++i) zs[i] = z(i), vs[i] = v(i);
  now_ -= offset;
  for (long i = 0; i < N_; ++i) set_rod(static_cast<int>(i), zs[i], vs[i]);
  lock_time_ -= offset;
  restitution_.fold(offset);

  // Invariants, checked here rather than per event: no overlap, no rod below the bottom.
  for (long i = 0; i + 1 < N_; ++i) obs_.min_gap = std::min(obs_.min_gap, zs[i + 1] - zs[i] - d_);
  const double bottom = plate_ ? plate_->height(phase_at(now_)) : 0.0;
  obs_.min_clear = std::min(obs_.min_clear, zs[0] - 0.5 * d_ - bottom);
  obs_.max_height = std::max(obs_.max_height, zs[N_ - 1]);
  check_resolution(obs_.max_height, d_);

  double K = 0.0;
  for (long i = 0; i < N_; ++i) K += 0.5 * m_ * vs[i] * vs[i];
  double c_over_g = std::sqrt(2.0 * K / (N_ * m_)) / g_;
  if (!(c_over_g > 0.0)) c_over_g = rebase_after_;  // a column at rest: use the boundary's scale
  obs_.detector.set_time_scale(plate_ ? std::min(plate_->period(), c_over_g) : c_over_g);
  obs_.detector.scale_to(N_);
  // Next rebase after about c/g (at least four plate periods): the free-fall frame's g t^2 / 2
  // then stays below the column's own height scale c^2 / g, and a hot sparse column (few
  // events per period) does not pay an O(N) rebase per event.
  rebase_after_ = plate_ ? std::max(4.0 * plate_->period(), c_over_g) : c_over_g;
  if (can_ride_) set_lock_speed();

  resync_integrals();
  predict_all();
  events_at_rebase_ = events_;
}

void Engine1D::set_particle(long i, double z, double v) {
  if (i < riding_) release_stack();
  set_rod(static_cast<int>(i), z, v);
  Tallies life = obs_.tallies_before_averaging;
  life += obs_.tallies;
  energy_0_ = total_energy() - life.energy_gain();
  resync_integrals();
  predict_all();
}

Tallies Engine1D::tallies() {
  credit_locked_interval();
  Tallies t = obs_.tallies;
  t.pair_virial = d_ * t.pair_impulse;  // in 1D every pair contact is exactly d apart
  return t;
}

}  // namespace granular_langevin::core
