#include "granular_langevin/core/engine1d.hpp"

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
    case StopReason::None: return "none";
    case StopReason::Collapsed: return "collapsed";
    case StopReason::MaxEvents: return "max_events";
    case StopReason::MaxWallTime: return "max_wall_seconds";
    case StopReason::ResolutionLost: return "resolution_lost";
  }
  return "?";
}

Engine1D::Engine1D(const Scene& scene)
    : EventLoop(scene),
      scene_(scene),
      N_(scene.N),
      m_(scene.mass),
      d_(scene.diameter),
      g_(scene.gravity),
      r_(scene.restitution),
      bottom_(scene),
      plate_(bottom_.plate()),
      tree_(static_cast<int>(scene.N)),
      integ_(scene.N, scene.mass, scene.gravity,
             scene.boundary.type == BoundaryType::VibratingPlate ? scene.boundary.omega : 0.0,
             scene.boundary.amplitude),
      min_gap_(std::numeric_limits<double>::infinity()),
      min_clear_(std::numeric_limits<double>::infinity()) {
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
  if (scene.tc > 0.0) last_collision_.assign(N_, -std::numeric_limits<double>::infinity());

  rebase_every_ = std::max<long long>(1 << 16, 8LL * N_);
  rebase_after_ = plate_ ? 4.0 * plate_->period() : std::sqrt(kT / m_) / g_;
  energy_0_ = total_energy();
  rebase();
}

double Engine1D::z(long i) const {
  if (locked_ && i == 0) return plate_->height(phase_at(now_)) + 0.5 * d_;
  return b_[i] + now_ * (u_[i] - 0.5 * g_ * now_);
}

double Engine1D::v(long i) const {
  if (locked_ && i == 0) return plate_->velocity(phase_at(now_));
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

double Engine1D::energy_residual() {
  credit_locked_interval();  // a ride in progress has done work not yet tallied
  Tallies life = tallies_before_averaging_;
  life += tallies_;
  return audit_residual(energy_0_, total_energy(), life);
}

// ---------------------------------------------------------------------------------------------
// Predictions

void Engine1D::predict_pair(int i) { tree_.set(i, pair_time(i)); }

double Engine1D::pair_time(int i) const {
  double t;
  if (locked_ && i == 0) {
    // Rod 1 against rod 0 riding the plate: the plate raised by one rod length.
    t = now_ + plate_->time_of_impact(z(1) - 1.5 * d_, v(1), phase_at(now_));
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
  if (locked_) {
    boundary_event_ = BoundaryEvent::Detach;
    t = now_ + plate_->time_to_detach(phase_at(now_));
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
  tree_.set(boundary_slot(),
            now_ + plate_->time_of_impact(z(0) - 0.5 * d_, v(0), phase_at(now_)));
}

void Engine1D::predict_all() {
  for (int i = 0; i + 1 < N_; ++i) predict_pair(i);
  predict_boundary();
}

// ---------------------------------------------------------------------------------------------
// Events

EventKind Engine1D::process_next_event() {
  const double t = tree_.min_time();
  if (!(t < kNever) || detector_.step(t - now_)) {
    stop_ = StopReason::Collapsed;  // no finite event left, or events piling up at one instant
    return EventKind::Stopped;
  }
  now_ = t;
  ++events_;
  const int slot = tree_.min_slot();
  EventKind kind = EventKind::Pair;
  if (slot == boundary_slot()) kind = boundary_collision();
  else pair_collision(slot);

  const bool rebasing = events_ - events_at_rebase_ >= rebase_every_ || now_ >= rebase_after_;
  if (rebasing) rebase();
  finish_event(rebasing);
  return kind;
}

void Engine1D::pair_collision(int i) {
  if (locked_ && i == 0) release_from_plate();  // rod 1 knocks rod 0 off the plate
  const double t = now_;
  const double ui = u_[i], uj = u_[i + 1];
  const double w = ui - uj;
  const double gap = (b_[i + 1] - b_[i] - d_) - w * t;
  if (gap < min_gap_) min_gap_ = gap;
  if (w > 0.0) {
    double r = r_;
    if (!last_collision_.empty()) {
      // TC model: a collision within t_c of either rod's previous one is elastic.
      if (t - last_collision_[i] < scene_.tc || t - last_collision_[i + 1] < scene_.tc) r = 1.0;
      last_collision_[i] = last_collision_[i + 1] = t;
    }
    const double delta = 0.5 * (1.0 + r) * w;
    u_[i] = ui - delta;
    u_[i + 1] = uj + delta;
    b_[i] += delta * t;
    b_[i + 1] = b_[i] + d_ + (u_[i] - u_[i + 1]) * t;  // snap to contact
    const double loss = 0.25 * m_ * (1.0 - r * r) * w * w;
    tallies_.pair_loss += loss;
    tallies_.pair_impulse += m_ * delta;
    tallies_.snap_energy -= m_ * g_ * gap;
    ++tallies_.pair_collisions;
    integ_.add_loss(loss, t);
  }
  // Re-predict the three pairs (or the boundary) whose rods changed, as one contiguous range of
  // leaves so that their shared ancestors in the event tree are repaired once.
  double times[3];
  int first = i, count = 0;
  if (i > 0) first = i - 1, times[count++] = pair_time(i - 1);
  else predict_boundary();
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
      release_from_plate();
      predict_boundary();
      if (N_ > 1) predict_pair(0);
      return EventKind::Detach;
    case BoundaryEvent::PlateHit: {
      const double phase = phase_at(now_);
      wall_impact(plate_->height(phase), plate_->velocity(phase));
      return EventKind::Wall;
    }
    case BoundaryEvent::WallHit: wall_impact(0.0, 0.0); return EventKind::Wall;
  }
  return EventKind::Wall;
}

void Engine1D::wall_impact(double z_wall, double wall_velocity) {
  const double zc = z_wall + 0.5 * d_;  // rod centre at contact
  const double clearance = z(0) - zc;
  if (clearance < min_clear_) min_clear_ = clearance;
  const double vin = v(0);
  if (!(vin < wall_velocity)) {  // not approaching (round-off): nothing happens
    predict_boundary();
    return;
  }
  double vout = bottom_.rebound(vin, wall_velocity);
  bool lock = false;
  if (plate_ && vout - wall_velocity < plate_->lock_speed()) {
    // Chattering guard (PHYSICS.md section 5): ride the plate while it pushes (sin <= 1/Gamma
    // and the lift-off is not this very instant); otherwise leave at w_lock so that round-off
    // cannot bring the rod back at the same instant.
    const double phase = phase_at(now_);
    lock = std::sin(phase) <= 1.0 / plate_->Gamma() &&
           plate_->time_to_detach(phase) > 1e-9 * plate_->period();
    vout = wall_velocity + (lock ? 0.0 : plate_->lock_speed());
  }
  integ_.advance_to(now_);
  const double J = m_ * (vout - vin);
  const double dK = 0.5 * m_ * (vout * vout - vin * vin);
  tally_wall_impact(tallies_, m_, g_, vin, vout, zc, wall_velocity, clearance);
  if (vout > 0.0) max_height_ = std::max(max_height_, zc + 0.5 * vout * vout / g_);  // apex
  check_resolution(max_height_, d_);
  set_rod(0, zc, vout);
  integ_.add_jump(J, dK);
  if (lock) lock_to_plate();
  predict_boundary();
  if (N_ > 1) predict_pair(0);
}

void Engine1D::lock_to_plate() {
  lock_energy_ = 0.5 * m_ * v(0) * v(0) + m_ * g_ * z(0);
  lock_time_ = now_;
  locked_ = true;
  resync_integrals();
}

void Engine1D::credit_locked_interval() {
  if (!locked_) return;
  const double phase = phase_at(now_);
  const double zc = plate_->height(phase) + 0.5 * d_, vw = plate_->velocity(phase);
  const double phase_lock = phase_at(lock_time_);
  const double v_lock = plate_->velocity(phase_lock);
  const double E = 0.5 * m_ * vw * vw + m_ * g_ * zc;
  // While riding, the plate's normal force m (g + a0) did all the work on the rod.
  const double duration = now_ - lock_time_, w = plate_->omega(), A0 = plate_->amplitude();
  const double int_sin = (std::cos(phase_lock) - std::cos(phase)) / w;
  const double int_sin2 = 0.5 * duration - (std::sin(2 * phase) - std::sin(2 * phase_lock)) / (4 * w);
  tallies_.wall_input += E - lock_energy_;
  tallies_.wall_work += E - lock_energy_;
  tallies_.wall_impulse += m_ * (vw - v_lock) + m_ * g_ * duration;
  tallies_.wall_virial += m_ * (g_ * A0 * int_sin + 0.5 * d_ * g_ * duration -
                                A0 * A0 * w * w * int_sin2 - 0.5 * d_ * A0 * w * w * int_sin);
  lock_time_ = now_;  // the rest of the ride is credited from here
  lock_energy_ = E;
}

void Engine1D::release_from_plate() {
  credit_locked_interval();
  const double phase = phase_at(now_);
  locked_ = false;
  set_rod(0, plate_->height(phase) + 0.5 * d_, plate_->velocity(phase));
  resync_integrals();
}

void Engine1D::resync_integrals() {
  integ_.advance_to(now_);
  double sum_z = 0.0, P = 0.0, K = 0.0;
  for (long i = locked_ ? 1 : 0; i < N_; ++i) {
    const double vi = v(i);
    sum_z += z(i);
    P += m_ * vi;
    K += 0.5 * m_ * vi * vi;
  }
  if (locked_) sum_z += 0.5 * d_;  // the locked rod's mean height; its sinusoid is added there
  integ_.reset_state(now_, sum_z, P, K, locked_ ? 1 : 0);
}

void Engine1D::rebase() {
  integ_.advance_to(now_);
  const double offset = clock_.fold(now_);
  std::vector<double>& zs = scratch_z_;
  std::vector<double>& vs = scratch_v_;
  zs.resize(N_);
  vs.resize(N_);
  for (long i = 0; i < N_; ++i) zs[i] = z(i), vs[i] = v(i);
  now_ -= offset;
  for (long i = 0; i < N_; ++i) set_rod(static_cast<int>(i), zs[i], vs[i]);
  lock_time_ -= offset;
  for (auto& t : last_collision_) t -= offset;

  // Invariants, checked here rather than per event: no overlap, no rod below the bottom.
  for (long i = 0; i + 1 < N_; ++i) min_gap_ = std::min(min_gap_, zs[i + 1] - zs[i] - d_);
  const double bottom = plate_ ? plate_->height(phase_at(now_)) : 0.0;
  min_clear_ = std::min(min_clear_, zs[0] - 0.5 * d_ - bottom);
  max_height_ = std::max(max_height_, zs[N_ - 1]);
  check_resolution(max_height_, d_);

  double K = 0.0;
  for (long i = 0; i < N_; ++i) K += 0.5 * m_ * vs[i] * vs[i];
  double c_over_g = std::sqrt(2.0 * K / (N_ * m_)) / g_;
  if (!(c_over_g > 0.0)) c_over_g = rebase_after_;  // a column at rest: use the boundary's scale
  detector_.set_time_scale(plate_ ? std::min(plate_->period(), c_over_g) : c_over_g);
  detector_.scale_to(N_);
  // Next rebase after about c/g (at least four plate periods): the free-fall frame's g t^2 / 2
  // then stays below the column's own height scale c^2 / g, and a hot sparse column (few
  // events per period) does not pay an O(N) rebase per event.
  rebase_after_ = plate_ ? std::max(4.0 * plate_->period(), c_over_g) : c_over_g;

  resync_integrals();
  predict_all();
  events_at_rebase_ = events_;
}

void Engine1D::set_particle(long i, double z, double v) {
  if (locked_ && i == 0) locked_ = false;
  set_rod(static_cast<int>(i), z, v);
  Tallies life = tallies_before_averaging_;
  life += tallies_;
  energy_0_ = total_energy() - life.energy_gain();
  resync_integrals();
  predict_all();
}

Tallies Engine1D::tallies() {
  credit_locked_interval();
  Tallies t = tallies_;
  t.pair_virial = d_ * t.pair_impulse;  // in 1D every pair contact is exactly d apart
  return t;
}

void Engine1D::start_averaging() {
  credit_locked_interval();
  integ_.advance_to(now_);
  integ_.clear();
  integ_.set_shift(Z());
  tallies_before_averaging_ += tallies_;
  tallies_ = Tallies{};
}

ComMoments Engine1D::moments() {
  integ_.advance_to(now_);
  return integ_.moments();
}

}  // namespace granular_langevin::core
