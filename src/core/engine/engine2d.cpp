#include "granular_langevin/core/engine/engine2d.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace granular_langevin::core {

namespace {
constexpr double kNever = EventTree::kNever;
constexpr double kInf = std::numeric_limits<double>::infinity();
}  // namespace

Engine2D::Engine2D(const Scene& scene)
    : EventLoop(scene),
      L_(scene.width),
      tree_(static_cast<int>(scene.N)),
      cells_(scene.N, scene.width, scene.diameter) {
  if (scene.dimension != 2 || !(L_ >= d_)) throw SceneError("Engine2D needs a 2D scene with width >= diameter");
  body_.resize(N_);
  plan_.assign(N_, Plan{kNever, kNever, kNever, -1, 0, 0.0, 0, true, Due::Wall, false, -1, 0, kNever, 0.0});
  count_.assign(N_, 0);

  // Initial state: a loose lattice (spacing >= 1.1 d) whose rows spread over about twice the
  // isothermal scale height kT/(m g), Maxwellian velocities, then P_x = 0 exactly as the paper
  // requires (no wall changes v_x, so P_x stays 0 to round-off).
  Rng init = make_rng(scene.seed, 1);
  const double kT = scene.initial_temperature;
  const long per_row = std::max(1L, static_cast<long>(L_ / (1.1 * d_)));
  const long n_rows = (N_ + per_row - 1) / per_row;
  const double row_gap = std::max(1.1 * d_, 2.0 * kT / (m_ * g_) / double(n_rows));
  const double spacing = L_ / double(per_row);
  const double bottom = -bottom_.lowest() + 0.55 * d_;  // above the plate's top, or the floor
  const double v_th = std::sqrt(kT / m_);
  double mean_vx = 0.0;
  for (long i = 0; i < N_; ++i) {
    const long row = i / per_row, col = i % per_row;
    const double jitter = 0.08 * (uniform_open_closed(init) - 0.5);
    Body& b = body_[i];
    b.x0 = (double(col) + 0.5 + jitter) * spacing;
    b.z0 = bottom + double(row) * row_gap;
    b.vx = v_th * standard_normal(init);
    b.u = v_th * standard_normal(init);
    mean_vx += b.vx / double(N_);
  }
  for (auto& b : body_) b.vx -= mean_vx;

  rebase_every_ = std::max<long long>(1 << 16, 8LL * N_);
  rebase_after_ = plate_ ? 4.0 * plate_->period() : v_th / g_;
  energy_0_ = total_energy();
  rebase();
}

double Engine2D::x_free(long i) const { return body_[i].x0 + body_[i].vx * now_; }

double Engine2D::x(long i) const {
  const double xi = x_free(i);
  const double wrapped = xi - L_ * std::floor(xi / L_);
  return wrapped < L_ ? wrapped : 0.0;  // -tiny wraps to L in floating point
}

double Engine2D::z(long i) const {
  const Body& b = body_[i];
  return b.z0 + now_ * (b.u - 0.5 * g_ * now_);
}

double Engine2D::kinetic_energy() const {
  double K = 0.0;
  for (long i = 0; i < N_; ++i) K += 0.5 * m_ * (body_[i].vx * body_[i].vx + vz(i) * vz(i));
  return K;
}

double Engine2D::total_energy() const {
  double U = 0.0;
  for (long i = 0; i < N_; ++i) U += m_ * g_ * z(i);
  return kinetic_energy() + U;
}

double Engine2D::momentum_x() const {
  double P = 0.0;
  for (const auto& b : body_) P += m_ * b.vx;
  return P;
}

// ---------------------------------------------------------------------------------------------
// Predictions

void Engine2D::predict_wall(int i) {
  Plan& p = plan_[i];
  const double h0 = z(i) - 0.5 * d_, v = vz(i);
  if (plate_) {
    const Plate::ImpactPlan plan = plate_->plan_impact(h0, v, phase_at(now_));
    p.t_wall = now_ + plan.time;
    p.wall_exact = plan.exact;
  } else {
    p.t_wall = now_ + fall_time(h0, v, g_);
    p.wall_exact = true;
  }
}

void Engine2D::predict_cell(int i) {
  Plan& p = plan_[i];
  const int c = cells_.cell(i), k = cells_.row_of(c);
  const double zi = z(i), v = vz(i);
  double best = kNever;
  std::int8_t exit = -1;
  if (k + 1 < rows()) {  // up through the row's top, if the apex lies above it
    const double h = cells_.row_lo(k + 1) - zi;
    const double disc = v * v - 2.0 * g_ * h;
    if (v > 0.0 && disc > 0.0) best = h <= 0.0 ? 0.0 : 2.0 * h / (v + std::sqrt(disc)), exit = 0;
  }
  if (exit != 0 && k > 0) best = fall_time(zi - cells_.row_lo(k), v, g_), exit = 1;
  const double vx = body_[i].vx;
  if (vx != 0.0 && cells_.row_cols(k) > 1) {  // a one-column row has no x edges: x runs free there
    const double w = cells_.row_width(k);
    const int col = c - cells_.row_first(k);
    const double edge = vx > 0.0 ? (col + 1 == cells_.row_cols(k) ? L_ : (col + 1) * w) : col * w;
    const double s = std::max(0.0, (edge - x_free(i)) / vx);
    if (s < best) best = s, exit = vx > 0.0 ? 2 : 3;
  }
  p.t_cell = now_ + best;
  p.cell_exit = exit;
}

namespace {

// b^2 - |dv|^2 (|dr|^2 - d^2) with b = dr.dv, as |dv|^2 d^2 - (dr x dv)^2 (Lagrange's identity):
// the same number without the cancellation of two terms ~ (|dr| |dv|)^2. Predicted from ~1e6 d
// away (a 2D plate at Gamma = 1e4), that cancellation timed a grazing contact late enough for
// the disks to overlap by 0.11 d (0.49 d over 3e6 events); the cross product cancels only
// terms ~ |dr| |dv|.
inline double contact_discriminant(double dx, double dz, double dvx, double dvz, double d2) {
  const double cross = dx * dvz - dz * dvx;
  return (dvx * dvx + dvz * dvz) * d2 - cross * cross;
}

}  // namespace

void Engine2D::predict_pairs(int i) {
  // Relative motion is a straight line: r(s) = dr + dv s. The earliest s >= 0 with |r| = d is
  // rr / (sqrt(b^2 - v^2 rr) - b) with b = dr.dv < 0 and rr = |dr|^2 - d^2 (cancellation-free;
  // 0 if they already overlap), and it is at least rr / (-2 b). Two passes: a branch-free
  // filter over the spans' contiguous arrays keeps the approaching, hitting candidates whose
  // lower bound beats the disk's own wall and cell events (only a pair before those can be its
  // next event); then the few survivors get the square root and division. Whether a neighbour
  // approaches is a coin flip, so a branchy loop mispredicts on every other candidate, and a
  // fully branch-free loop pays a square root and a division for each (both slower: docs/engine.md).
  const Body& a = body_[i];
  Plan& p = plan_[i];
  const double t = now_, d2 = d_ * d_;
  const double xi = a.x0 + a.vx * t, zi = a.z0 + a.u * t;  // g t^2 / 2 cancels in differences
  const double horizon = std::min(p.t_wall, p.t_cell) - t;
  int kept = 0;
  const int c = cells_.cell(i);
  for (int n = cells_.spans_begin(c); n < cells_.spans_begin(c + 1); ++n) {
    const Span& span = cells_.span(n);
    const DensityCells::Store& row = cells_.store(span.store);
    const int lo = cells_.cell_begin(span.first_cell), hi = cells_.cell_end(span.last_cell);
    work_.pair_tests += hi - lo;
    if (candidates_.size() < static_cast<std::size_t>(kept + hi - lo))
      candidates_.resize(2 * static_cast<std::size_t>(kept + hi - lo));
    if (span.sweep) {
      sweep_span(i, span, lo, hi, horizon, kept);
      continue;
    }
    Candidate* out = candidates_.data();
    const double x_rel = xi - span.shift;
    for (int q = lo; q < hi; ++q) {
      const Mirror& b = row.disks[q];
      const double dvx = a.vx - b.vx, dvz = a.u - b.u;
      const double dx = x_rel - (b.x0 + b.vx * t), dz = zi - (b.z0 + b.u * t);
      const double bb = dx * dvx + dz * dvz;  // 0 for a disk and its own images (dv = 0)
      const double rr = dx * dx + dz * dz - d2;
      out[kept] = Candidate{&b, span.shift};
      kept += (bb < 0.0) & (rr < -2.0 * bb * horizon);  // misses (disc < 0) go to pass 2
    }
  }
  double best = kNever, best_shift = 0.0, second = kNever, second_shift = 0.0;
  int partner = -1, partner2 = -1;
  for (int k = 0; k < kept; ++k) {  // the survivors, recomputed from their mirrors (in cache)
    const Candidate& cand = candidates_[k];
    const Mirror& b = *cand.disk;
    const double dvx = a.vx - b.vx, dvz = a.u - b.u;
    const double dx = xi - cand.shift - (b.x0 + b.vx * t), dz = zi - (b.z0 + b.u * t);
    const double bb = dx * dvx + dz * dvz;
    const double rr = dx * dx + dz * dz - d2;
    if (!(rr < -2.0 * bb * second)) continue;  // its lower bound cannot beat the top two
    const double disc = contact_discriminant(dx, dz, dvx, dvz, d2);
    if (disc < 0.0) continue;  // passes by
    const double s = rr <= 0.0 ? 0.0 : rr / (std::sqrt(disc) - bb);
    if (s < best) {
      second = best, partner2 = partner, second_shift = best_shift;
      best = s, partner = b.id, best_shift = cand.shift;
    } else if (s < second) {
      second = s, partner2 = b.id, second_shift = cand.shift;
    }
  }
  p.t_pair = partner < 0 ? kNever : t + refine_contact(i, partner, best_shift, best);
  p.partner = partner;
  p.partner_count = partner < 0 ? 0 : count_[partner];
  p.shift = best_shift;
  p.second_known = true;
  p.partner2 = partner2;
  p.partner2_count = partner2 < 0 ? 0 : count_[partner2];
  p.t_pair2 = partner2 < 0 ? kNever : t + second;
  p.shift2 = second_shift;
}

double Engine2D::refine_contact(int i, int j, double shift, double s) const {
  // One Newton step on |dr|^2 = d^2 from the separation evaluated at the predicted time the
  // way pair_collision will evaluate it: a root found from far away (swept images can be
  // thousands of d off) carries an error ~ eps |dr| / |dv|, which at |dv| ~ 1e3 left overlaps
  // of 1e-8 d; after the step the contact is exact to the round-off of the coordinates.
  if (!(s > 0.0)) return s;
  const Body& a = body_[i];
  const Body& b = body_[j];
  const double tc = now_ + s, dvx = a.vx - b.vx, dvz = a.u - b.u;
  const double dx = (a.x0 - b.x0 - shift) + dvx * tc, dz = (a.z0 - b.z0) + dvz * tc;
  const double slope = 2.0 * (dx * dvx + dz * dvz);
  return slope < 0.0 ? std::max(0.0, s - (dx * dx + dz * dz - d_ * d_) / slope) : s;
}

bool Engine2D::promote_runner_up(int i) {
  Plan& p = plan_[i];
  if (!p.second_known) return false;
  if (p.partner2 >= 0 && count_[p.partner2] != p.partner2_count) return false;
  p.second_known = false;
  p.partner = p.partner2;
  p.partner_count = p.partner2_count;
  p.shift = p.shift2;
  // The runner-up time was computed at the last scan; refine it from now (same trajectories).
  p.t_pair = p.partner < 0 ? kNever : now_ + refine_contact(i, p.partner, p.shift, std::max(0.0, p.t_pair2 - now_));
  return true;
}

void Engine2D::sweep_span(int i, const Span& span, int lo, int hi, double horizon, int& kept) {
  // x runs free in a one-column row, so the images of a pair are not fixed by cells: two disks
  // can touch only while their heights are within d, i.e. for s in a window [s1, s2] (their
  // relative z-motion is linear), and only the images k whose relative x-motion passes within
  // d of k L during that window need a test. The window lies inside [0, horizon], which is
  // finite (every disk falls back to the wall), so the image loop is bounded.
  const Body& a = body_[i];
  const DensityCells::Store& row = cells_.store(span.store);
  const double t = now_, d2 = d_ * d_;
  const double xi = a.x0 + a.vx * t, zi = a.z0 + a.u * t;
  for (int q = lo; q < hi; ++q) {
    const Mirror& b = row.disks[q];
    const double dvx = a.vx - b.vx, dvz = a.u - b.u;
    const double dx = xi - (b.x0 + b.vx * t), dz = zi - (b.z0 + b.u * t);
    double s1 = 0.0, s2 = horizon;
    if (dvz != 0.0) {
      const double e1 = (-d_ - dz) / dvz, e2 = (d_ - dz) / dvz;
      s1 = std::max(s1, std::min(e1, e2));
      s2 = std::min(s2, std::max(e1, e2));
    } else if (!(std::abs(dz) < d_)) {
      continue;
    }
    if (!(s1 <= s2)) continue;
    const double X1 = dx + dvx * s1, X2 = dx + dvx * s2;
    const long k_lo = static_cast<long>(std::ceil((std::min(X1, X2) - d_) / L_));
    const long k_hi = static_cast<long>(std::floor((std::max(X1, X2) + d_) / L_));
    for (long k = k_lo; k <= k_hi; ++k) {
      const double dxk = dx - double(k) * L_;
      const double bb = dxk * dvx + dz * dvz;
      const double rr = dxk * dxk + dz * dz - d2;
      const double disc = contact_discriminant(dxk, dz, dvx, dvz, d2);
      if (!(bb < 0.0 && disc >= 0.0 && rr < -2.0 * bb * horizon)) continue;
      if (candidates_.size() <= static_cast<std::size_t>(kept))
        candidates_.resize(2 * static_cast<std::size_t>(kept + 1));
      candidates_[kept++] = Candidate{&b, double(k) * L_};
    }
  }
}

void Engine2D::schedule(int i) {
  Plan& p = plan_[i];
  double t = p.t_pair;
  p.due = Due::Pair;
  if (p.t_wall < t) t = p.t_wall, p.due = p.wall_exact ? Due::Wall : Due::WallCheck;
  if (p.t_cell < t) t = p.t_cell, p.due = Due::Cell;
  tree_.set(i, t);
}

// ---------------------------------------------------------------------------------------------
// Events

EventKind Engine2D::process_next_event(double until) {
  // Renew stale pair predictions (the partner collided since) at their own time: time moves
  // there, nothing physical happens, and the renewed prediction is valid, so this loop ends.
  // The renewals can move the next event past `until`: then nothing more is done now (an
  // event processed beyond advance_to's target left a dilute gas's samples read at the next
  // event's time instead of their own).
  for (int i = tree_.min_slot(); plan_[i].due == Due::Pair && count_[plan_[i].partner] != plan_[i].partner_count;
       i = tree_.min_slot()) {
    now_ = tree_.min_time();
    ++work_.stale;
    if (!promote_runner_up(i)) predict_pairs(i);
    schedule(i);
    if (!(tree_.min_time() <= until)) return EventKind::NotDue;
  }
  const int i = tree_.min_slot();
  const double t = tree_.min_time();
  if (!(t < kNever) || obs_.detector.step(t - now_)) {
    stop_ = StopReason::Collapsed;  // no finite event left, or events piling up at one instant
    return EventKind::Stopped;
  }
  now_ = t;
  ++events_;
  EventKind kind = EventKind::Pair;
  Plan& p = plan_[i];
  switch (p.due) {
    case Due::Pair:
      pair_collision(i, p.partner, p.shift);
      break;
    case Due::Cell:
      cell_crossing(i);
      kind = EventKind::Cell;
      break;
    case Due::Wall:
      wall_collision(i);
      kind = EventKind::Wall;
      break;
    case Due::WallCheck:
      // The lower bound is reached: the exact search from here (never the cheap bound again,
      // which round-off could re-trigger at the same instant).
      p.t_wall = now_ + plate_->time_of_impact(z(i) - 0.5 * d_, vz(i), phase_at(now_));
      p.wall_exact = true;
      // Pairs were searched only up to the old bound: search again up to the new horizon.
      predict_pairs(i);
      schedule(i);
      kind = EventKind::ImpactCheck;
      break;
  }

  const long long since = events_ - events_at_rebase_;
  const bool rebasing = since >= rebase_every_ || now_ >= rebase_after_ || (recut_requested_ && since >= N_);
  if (rebasing) rebase();
  finish_event(rebasing);
  return kind;
}

void Engine2D::pair_collision(int i, int j, double shift) {
  Body& a = body_[i];
  Body& b = body_[j];
  const double t = now_;
  const double dvx = a.vx - b.vx, dvz = a.u - b.u;
  const double dx = (a.x0 - b.x0 - shift) + dvx * t, dz = (a.z0 - b.z0) + dvz * t;
  const double dist = std::sqrt(dx * dx + dz * dz);
  obs_.gap(dist - d_);
  const double nx = dx / dist, nz = dz / dist;  // the actual separation, not r_ij / d
  const double vn = dvx * nx + dvz * nz;
  if (vn < 0.0) {
    obs_.detector.impact(vn);
    const double r = restitution_(i, j, t);
    const double delta = 0.5 * (1.0 + r) * vn;      // < 0
    const double jx = delta * nx, jz = delta * nz;  // velocity change of j (i gets minus)
    const double kx_before = a.vx * a.vx + b.vx * b.vx;
    a.vx -= jx, a.u -= jz, b.vx += jx, b.u += jz;
    a.x0 += jx * t, a.z0 += jz * t, b.x0 -= jx * t, b.z0 -= jz * t;  // positions at t unchanged
    const double loss = 0.25 * m_ * (1.0 - r * r) * vn * vn;
    // (z_j - z_i) J_{j,z} = -dz m jz
    obs_.pair<true>({t, loss, -(m_ * delta), -(dz * m_ * jz), 0.0, 0.5 * m_ * (a.vx * a.vx + b.vx * b.vx - kx_before)});
    ++count_[i], ++count_[j];
    mirror(i);
    mirror(j);
  }
  predict_all(i);
  predict_all(j);
}

void Engine2D::wall_collision(int i) {
  double z_wall = 0.0, v_wall = 0.0;
  if (plate_) {
    const double phase = phase_at(now_);
    z_wall = plate_->height(phase);
    v_wall = plate_->velocity(phase);
  }
  const double zc = z_wall + 0.5 * d_;  // centre at contact
  const double clearance = z(i) - zc;
  obs_.clearance(clearance);
  const double vin = vz(i);
  if (!(vin < v_wall)) {  // not approaching (round-off): nothing happens
    predict_wall(i);
    schedule(i);
    return;
  }
  const double vout = bottom_.rebound(vin, v_wall);
  const WallRecord impact{now_, vin, vout, zc, v_wall, clearance};
  obs_.wall(impact);
  check_resolution(obs_.max_height, d_);
  Body& b = body_[i];
  b.u = vout + g_ * now_;
  b.z0 = zc - now_ * (b.u - 0.5 * g_ * now_);  // snapped onto contact
  mirror(i);
  obs_.wall_jump(impact);
  ++count_[i];
  predict_all(i);
}

void Engine2D::cell_crossing(int i) {
  ++work_.cell_crossings;
  const int c = cells_.cell(i), k = cells_.row_of(c), cols = cells_.row_cols(k);
  const int col = c - cells_.row_first(k);
  const std::int8_t exit = plan_[i].cell_exit;
  const int dir = exit == 2 ? 1 : -1;
  if ((exit == 2 && col + 1 < cols) || (exit == 3 && col > 0)) {
    if (cells_.store_of(c + dir) == cells_.store_of(c))
      recut_requested_ |= cells_.step_column(i, dir);
    else
      cells_.remove(i), insert(i, c + dir);  // into the row's next store
  } else {
    int row = k, to = col;
    if (exit == 0 || exit == 1) {
      row = exit == 0 ? k + 1 : k - 1;
      if (cells_.row_cols(row) > 1 && cols == 1) {
        // From a row where x runs free into one with columns: bring x back into [0, L).
        const double wraps = std::floor(x_free(i) / L_);
        if (wraps != 0.0) body_[i].x0 -= wraps * L_, ++count_[i];
      }
      to = std::clamp(static_cast<int>(std::floor(x_free(i) / cells_.row_width(row))), 0, cells_.row_cols(row) - 1);
    } else {  // through x = L or x = 0: wrap; the disk's images moved, so bump its counter
      to = exit == 2 ? 0 : cols - 1;
      body_[i].x0 += exit == 2 ? -L_ : L_;
      ++count_[i];
    }
    cells_.remove(i);
    insert(i, cells_.row_first(row) + to);
  }
  predict_cell(i);
  predict_pairs(i);
  schedule(i);
}

// ---------------------------------------------------------------------------------------------
// Cells

void Engine2D::recut_cells() {
  ++work_.recuts;
  std::vector<double> x(N_), h(N_);
  for (long i = 0; i < N_; ++i) x[i] = x_free(i), h[i] = z(i);
  if (!cells_.recut(x, h, body_)) check_resolution(kInf, d_);
  recut_requested_ = false;
}

void Engine2D::check_invariants() {
  // No overlap among neighbour pairs (any overlapping pair is in neighbouring cells), no disk
  // below the bottom.
  const double t = now_;
  for (long i = 0; i < N_; ++i) {
    const Body& a = body_[i];
    const double xi = a.x0 + a.vx * t, zi = a.z0 + a.u * t;
    const int c = cells_.cell(i);
    for (int n = cells_.spans_begin(c); n < cells_.spans_begin(c + 1); ++n) {
      const Span& span = cells_.span(n);
      const std::vector<Mirror>& members = cells_.store(span.store).disks;
      for (int q = cells_.cell_begin(span.first_cell); q < cells_.cell_end(span.last_cell); ++q) {
        const int j = members[q].id;
        if (j <= i) continue;
        const Body& b = body_[j];
        double dx = xi - (b.x0 + b.vx * t + span.shift);
        if (span.sweep) dx -= L_ * std::round(dx / L_);  // the nearest image
        const double dz = zi - (b.z0 + b.u * t);
        obs_.min_gap = std::min(obs_.min_gap, std::sqrt(dx * dx + dz * dz) - d_);
      }
    }
  }
  const double wall = plate_ ? plate_->height(phase_at(now_)) : 0.0;
  for (long i = 0; i < N_; ++i) {
    const double zi = z(i);
    obs_.min_clear = std::min(obs_.min_clear, zi - 0.5 * d_ - wall);
    obs_.max_height = std::max(obs_.max_height, zi);
  }
}

void Engine2D::resync_integrals() {
  obs_.integ.advance_to(now_);
  double sum_z = 0.0, P = 0.0, K = 0.0, Kx = 0.0;
  for (long i = 0; i < N_; ++i) {
    const double v = vz(i), w = body_[i].vx;
    sum_z += z(i);
    P += m_ * v;
    K += 0.5 * m_ * (v * v + w * w);
    Kx += 0.5 * m_ * w * w;
  }
  obs_.integ.reset_state(now_, sum_z, P, K, 0, Kx);
}

void Engine2D::rebase() {
  obs_.integ.advance_to(now_);
  const long long interval_events = events_ - events_at_rebase_;
  const double interval_time = now_ - interval_start_;  // local, before the fold [time]
  const double offset = clock_.fold(now_);
  const double t_new = now_ - offset;
  double apex = 0.0;  // highest any disk is headed (pair collisions can kick one up) [length]
  for (long i = 0; i < N_; ++i) {
    Body& b = body_[i];
    const double xi = x(i);  // into [0, L); every prediction is renewed below
    const double zi = z(i), v = vz(i);
    apex = std::max(apex, zi + (v > 0.0 ? 0.5 * v * v / g_ : 0.0));
    b.u = v + g_ * t_new;
    b.x0 = xi - b.vx * t_new;
    b.z0 = zi - t_new * (b.u - 0.5 * g_ * t_new);
  }
  check_resolution(apex, d_);
  now_ = t_new;
  restitution_.fold(offset);

  const double c = std::sqrt(2.0 * kinetic_energy() / (N_ * m_));  // thermal speed [length/time]
  // The interval since the last rebase: a cluster grinding to a halt (collapse_detector.hpp).
  const double events_per_free_time = double(interval_events) * d_ / (double(N_) * interval_time * interval_speed_);
  if (obs_.detector.end_interval(interval_events > 0 ? events_per_free_time : 0.0, interval_time, c))
    stop_ = StopReason::Collapsed;
  interval_speed_ = c;
  double c_over_g = c / g_;
  if (!(c_over_g > 0.0)) c_over_g = rebase_after_;  // all at rest: keep the previous scale
  obs_.detector.set_time_scale(plate_ ? std::min(plate_->period(), c_over_g) : c_over_g);
  obs_.detector.scale_to(N_);
  // Next rebase after about c/g (at least four plate periods), as in 1D: g t^2 / 2 stays
  // below the gas's own height scale c^2 / g.
  rebase_after_ = now_ + (plate_ ? std::max(4.0 * plate_->period(), c_over_g) : c_over_g);

  recut_cells();
  check_invariants();
  resync_integrals();
  for (long i = 0; i < N_; ++i) predict_all(static_cast<int>(i));
  events_at_rebase_ = events_;
  interval_start_ = now_;
}

void Engine2D::set_particle(long i, double x, double z, double vx, double vz) {
  Body& b = body_[i];
  b.vx = vx;
  b.u = vz + g_ * now_;
  b.x0 = x - vx * now_;
  b.z0 = z - now_ * (b.u - 0.5 * g_ * now_);
  ++count_[i];
  Tallies life = obs_.tallies_before_averaging;
  life += obs_.tallies;
  energy_0_ = total_energy() - life.energy_gain();
  rebase();
}

}  // namespace granular_langevin::core
