#include "granular_langevin/core/engine/engine3d.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace granular_langevin::core {

namespace {
constexpr double kNever = EventTree::kNever;
// Cells are at least this much over d on a side, so that round-off at a cell's edge never hides
// a contact with a sphere two cells away.
constexpr double kCellMargin = 1e-6;
}  // namespace

Engine3D::Engine3D(const Scene& scene)
    : EventLoop(scene),
      Lx_(scene.width),
      Ly_(scene.depth),
      Lz_(scene.boundary.type == BoundaryType::PeriodicBox ? scene.boundary.height : 0.0),
      tree_(static_cast<int>(scene.N)) {
  if (scene.dimension != 3 || !(Lx_ >= 3.0 * d_) || !(Ly_ >= 3.0 * d_))
    throw SceneError("Engine3D needs a 3D scene with width and depth >= 3 diameters");
  body_.resize(N_);
  if (Lz_ < 0.0 || (Lz_ > 0.0 && !(Lz_ >= 3.0 * d_)))
    throw SceneError("Engine3D: a periodic box needs a height >= 3 diameters");
  plan_.assign(N_, Plan{kNever, kNever, kNever, -1, 0, 0.0, 0.0, 0.0, 0, true, Due::Wall});
  candidates_.resize(64);  // room for the 27 cells' first spheres; predict_pairs doubles it as lists need
  count_.assign(N_, 0);
  next_.assign(N_, -1), prev_.assign(N_, -1), cell_.assign(N_, -1);
  cx_.assign(N_, 0), cy_.assign(N_, 0), cz_.assign(N_, 0);

  // Initial state: a loose cubic lattice (spacing >= 1.1 d) whose layers spread over about twice
  // the isothermal scale height kT/(m g), Maxwellian velocities, then P_x = P_y = 0 exactly (no
  // wall changes them, so they stay 0 to round-off).
  Rng init = make_rng(scene.seed, 1);
  const double kT = scene.initial_temperature;
  const long per_x = std::max(1L, static_cast<long>(Lx_ / (1.1 * d_)));
  const long per_y = std::max(1L, static_cast<long>(Ly_ / (1.1 * d_)));
  const long per_layer = per_x * per_y;
  const long n_layers = (N_ + per_layer - 1) / per_layer;
  const double layer_gap = std::max(1.1 * d_, 2.0 * kT / (m_ * g_) / double(n_layers));
  const double bottom = -bottom_.lowest() + 0.55 * d_;  // above the plate's top, or the floor
  const double v_th = std::sqrt(kT / m_);
  double mean_vx = 0.0, mean_vy = 0.0;
  for (long i = 0; i < N_; ++i) {
    const long layer = i / per_layer, in_layer = i % per_layer;
    const double jx = 0.08 * (uniform_open_closed(init) - 0.5), jy = 0.08 * (uniform_open_closed(init) - 0.5);
    Body& b = body_[i];
    b.x0 = (double(in_layer % per_x) + 0.5 + jx) * (Lx_ / double(per_x));
    b.y0 = (double(in_layer / per_x) + 0.5 + jy) * (Ly_ / double(per_y));
    b.z0 = bottom + double(layer) * layer_gap;
    b.vx = v_th * standard_normal(init);
    b.vy = v_th * standard_normal(init);
    b.u = v_th * standard_normal(init);
    mean_vx += b.vx / double(N_), mean_vy += b.vy / double(N_);
  }
  for (auto& b : body_) b.vx -= mean_vx, b.vy -= mean_vy;
  if (Lz_ > 0.0) place_in_box(init, v_th);

  // A box has no fall to re-origin and no layers to re-cut: its rebases (each re-files and
  // re-predicts every sphere and checks every neighbour pair) need come only a quarter as often.
  rebase_every_ = std::max<long long>(1 << 16, (Lz_ > 0.0 ? 32LL : 8LL) * N_);
  rebase_after_ = Lz_ > 0.0 ? box_time() : plate_ ? 4.0 * plate_->period() : v_th / g_;
  energy_0_ = total_energy();
  rebase();
}

namespace {
double wrapped(double x, double L) {
  const double w = x - L * std::floor(x / L);
  return w < L ? w : 0.0;  // -tiny wraps to L in floating point
}
}  // namespace

double Engine3D::x(long i) const { return wrapped(body_[i].x0 + body_[i].vx * now_, Lx_); }
double Engine3D::y(long i) const { return wrapped(body_[i].y0 + body_[i].vy * now_, Ly_); }

double Engine3D::z(long i) const {
  const Body& b = body_[i];
  const double z = b.z0 + now_ * (b.u - 0.5 * g_ * now_);
  return Lz_ > 0.0 ? wrapped(z, Lz_) : z;
}

void Engine3D::place_in_box(Rng& init, double v_th) {
  // An FCC lattice (four sites a cell) of cells as near cubic as the box's sides allow, filled in
  // order, since it fits far denser boxes than a cubic lattice; Maxwellian velocities with no
  // net momentum.
  g_ = 0.0;
  const double cell = std::cbrt(4.0 * Lx_ * Ly_ * Lz_ / double(N_));  // [length]
  const long nx = std::max(1L, static_cast<long>(std::ceil(Lx_ / cell)));
  const long ny = std::max(1L, static_cast<long>(std::ceil(Ly_ / cell)));
  const long nz = std::max(1L, (N_ + 4 * nx * ny - 1) / (4 * nx * ny));
  const double ax = Lx_ / double(nx), ay = Ly_ / double(ny), az = Lz_ / double(nz);
  // Nearest sites: half a face diagonal; with one cell on an axis, also its own image a side away.
  const double nearest = std::min({0.5 * std::hypot(ax, ay), 0.5 * std::hypot(ay, az), 0.5 * std::hypot(ax, az),
                                   nx == 1 ? ax : kInf, ny == 1 ? ay : kInf, nz == 1 ? az : kInf});
  if (!(nearest > d_ * (1.0 + 1e-9)))
    throw SceneError("'boundary.packing_fraction' / 'height': the box is too full for its FCC start (nearest sites " +
                     std::to_string(nearest / d_) + " d apart); a lower packing fraction or a box nearer a cube fits");
  constexpr double kSite[4][3] = {{0.25, 0.25, 0.25}, {0.75, 0.75, 0.25}, {0.75, 0.25, 0.75}, {0.25, 0.75, 0.75}};
  double mean[3] = {0.0, 0.0, 0.0};
  for (long i = 0; i < N_; ++i) {
    const long c = i / 4, s = i % 4;
    Body& b = body_[i];
    b.x0 = (double(c % nx) + kSite[s][0]) * ax;
    b.y0 = (double((c / nx) % ny) + kSite[s][1]) * ay;
    b.z0 = (double(c / (nx * ny)) + kSite[s][2]) * az;
    b.vx = v_th * standard_normal(init), b.vy = v_th * standard_normal(init), b.u = v_th * standard_normal(init);
    mean[0] += b.vx / double(N_), mean[1] += b.vy / double(N_), mean[2] += b.u / double(N_);
  }
  for (auto& b : body_) b.vx -= mean[0], b.vy -= mean[1], b.u -= mean[2];
}

double Engine3D::box_time() const {  // a box's time scale: d / c
  const double K = kinetic_energy();
  return K > 0.0 ? d_ / std::sqrt(2.0 * K / (double(N_) * m_)) : 1.0;
}

double Engine3D::kinetic_energy() const {
  double K = 0.0;
  for (long i = 0; i < N_; ++i) {
    const Body& b = body_[i];
    const double w = vz(i);
    K += 0.5 * m_ * (b.vx * b.vx + b.vy * b.vy + w * w);
  }
  return K;
}

double Engine3D::total_energy() const {
  double U = 0.0;
  if (g_ > 0.0)
    for (long i = 0; i < N_; ++i) U += m_ * g_ * z(i);
  return kinetic_energy() + U;
}

double Engine3D::momentum_x() const {
  double P = 0.0;
  for (const auto& b : body_) P += m_ * b.vx;
  return P;
}

double Engine3D::momentum_y() const {
  double P = 0.0;
  for (const auto& b : body_) P += m_ * b.vy;
  return P;
}

// ---------------------------------------------------------------------------------------------
// Cells

int Engine3D::layer_of_height(double z) const {
  if (Lz_ > 0.0) return std::min(nz_ - 1, static_cast<int>(z / hz_));
  if (!(z >= z_base_ + hz_)) return 0;
  const double k = std::floor((z - z_base_) / hz_);
  return k >= double(nz_ - 1) ? nz_ - 1 : static_cast<int>(k);
}

void Engine3D::insert(int i, int cell) {
  cell_[i] = cell;
  prev_[i] = -1;
  next_[i] = head_[cell];
  if (head_[cell] >= 0) prev_[head_[cell]] = i;
  head_[cell] = i;
}

void Engine3D::remove(int i) {
  const int c = cell_[i];
  if (prev_[i] >= 0)
    next_[prev_[i]] = next_[i];
  else
    head_[c] = next_[i];
  if (next_[i] >= 0) prev_[next_[i]] = prev_[i];
  cell_[i] = -1;
}

void Engine3D::recut_cells() {
  // Columns as narrow as d allows; layers d high from the bottom up to where 7/8 of the spheres
  // are, the rest in the unbounded top layer, and at most about two cells a sphere.
  nx_ = std::max(3, static_cast<int>(Lx_ / (d_ * (1.0 + kCellMargin))));
  ny_ = std::max(3, static_cast<int>(Ly_ / (d_ * (1.0 + kCellMargin))));
  wx_ = Lx_ / double(nx_), wy_ = Ly_ / double(ny_);
  if (Lz_ > 0.0) {  // a box: layers as the columns
    nz_ = std::max(3, static_cast<int>(Lz_ / (d_ * (1.0 + kCellMargin))));
    hz_ = Lz_ / double(nz_), z_base_ = 0.0;
  } else {
    cut_layers();
  }
  head_.assign(std::size_t(nx_) * std::size_t(ny_) * std::size_t(nz_), -1);
  for (long i = 0; i < N_; ++i) {
    const int cx = std::min(nx_ - 1, static_cast<int>(x(i) / wx_));
    const int cy = std::min(ny_ - 1, static_cast<int>(y(i) / wy_));
    const int cz = layer_of_height(z(i));
    cx_[i] = cx, cy_[i] = cy, cz_[i] = cz;
    insert(static_cast<int>(i), cell_of(cx, cy, cz));
  }
}

void Engine3D::cut_layers() {
  std::vector<double> h(N_);
  for (long i = 0; i < N_; ++i) h[i] = z(i);
  const std::size_t q = std::min<std::size_t>(N_ - 1, static_cast<std::size_t>(N_ - N_ / 8));
  std::nth_element(h.begin(), h.begin() + std::ptrdiff_t(q), h.end());
  z_base_ = bottom_.lowest();
  hz_ = d_ * (1.0 + kCellMargin);
  const double reach = std::max(h[q] - z_base_, hz_);
  const double most_layers = std::max(2.0, 2.0 * double(N_) / double(nx_ * ny_));
  nz_ = static_cast<int>(std::clamp(std::ceil(reach / hz_) + 1.0, 2.0, most_layers));
}

// ---------------------------------------------------------------------------------------------
// Predictions

void Engine3D::predict_wall(int i) {
  Plan& p = plan_[i];
  if (Lz_ > 0.0) {
    p.t_wall = kNever, p.wall_exact = true;
    return;
  }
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

void Engine3D::predict_cell(int i) {
  Plan& p = plan_[i];
  const Body& b = body_[i];
  const int k = cz_[i];
  const double zi = z(i), v = vz(i);
  double best = kNever;
  std::int8_t exit = -1;
  if (Lz_ > 0.0) {
    // a box: the layer edges are as the columns' (below)
  } else if (k + 1 < nz_) {  // up through the layer's top, if the apex lies above it
    const double h = layer_lo(k + 1) - zi;
    const double disc = v * v - 2.0 * g_ * h;
    if (v > 0.0 && disc > 0.0) best = h <= 0.0 ? 0.0 : 2.0 * h / (v + std::sqrt(disc)), exit = 0;
  }
  if (Lz_ <= 0.0 && exit != 0 && k > 0) best = fall_time(zi - layer_lo(k), v, g_), exit = 1;
  // x and y edges from the unwrapped coordinate (x0 stays within one L of the cell's column).
  const auto edge = [&](double x0, double vel, int col, double w, int cols, double L, std::int8_t up,
                        std::int8_t down) {
    if (vel == 0.0) return;
    const double at = x0 + vel * now_;
    const double e = vel > 0.0 ? (col + 1 == cols ? L : (col + 1) * w) : col * w;
    const double s = std::max(0.0, (e - at) / vel);
    if (s < best) best = s, exit = vel > 0.0 ? up : down;
  };
  edge(b.x0, b.vx, cx_[i], wx_, nx_, Lx_, 2, 3);
  edge(b.y0, b.vy, cy_[i], wy_, ny_, Ly_, 4, 5);
  if (Lz_ > 0.0) edge(b.z0, b.u, k, hz_, nz_, Lz_, 0, 1);
  p.t_cell = now_ + best;
  p.cell_exit = exit;
}

namespace {

// b^2 - |dv|^2 (|dr|^2 - d^2) as |dv|^2 d^2 - |dr x dv|^2 (Lagrange's identity): the same number
// without the cancellation of two terms ~ (|dr| |dv|)^2.
inline double contact_discriminant(double dx, double dy, double dz, double dvx, double dvy, double dvz, double d2) {
  const double cx = dy * dvz - dz * dvy, cy = dz * dvx - dx * dvz, cz = dx * dvy - dy * dvx;
  return (dvx * dvx + dvy * dvy + dvz * dvz) * d2 - (cx * cx + cy * cy + cz * cz);
}

}  // namespace

void Engine3D::predict_pairs(int i, int face) {
  // Relative motion is a straight line r(s) = dr + dv s; the earliest s >= 0 with |r| = d is
  // rr / (sqrt(disc) - b) with b = dr.dv < 0 and rr = |dr|^2 - d^2 (cancellation-free; 0 if they
  // already touch), and at least rr / (-2 b): a candidate whose bound cannot beat the best so
  // far is skipped before the square root. No horizon: the best over every neighbour is kept,
  // so that a crossing need only look at the cells it brought next to the sphere (`face`, the
  // exit it came through), the old ones' best still standing.
  const Body& a = body_[i];
  Plan& p = plan_[i];
  const double t = now_, d2 = d_ * d_;
  const double xi = a.x0 + a.vx * t, yi = a.y0 + a.vy * t, zi = a.z0 + a.u * t;  // g t^2 / 2 cancels
  const bool keep = face >= 0 && p.partner >= 0 && count_[p.partner] == p.partner_count;
  if (face >= 0 && !keep && p.partner >= 0) face = -1;  // the old best is gone: look everywhere
  double best = keep ? std::max(0.0, p.t_pair - t) : kNever;
  int partner = keep ? p.partner : -1;
  double best_sx = keep ? p.shift_x : 0.0, best_sy = keep ? p.shift_y : 0.0, best_sz = keep ? p.shift_z : 0.0;
  double best_s = best;
  // The cells to search: all 27 around the sphere, or the 9 a crossing through `face` brought
  // next to it (one offset fixed at +-1 on its axis; z: 0 up, 1 down).
  const int x_lo = face == 2 ? 1 : -1, x_hi = face == 3 ? -1 : 1;
  const int y_lo = face == 4 ? 1 : -1, y_hi = face == 5 ? -1 : 1;
  const int z_lo = face == 0 ? 1 : -1, z_hi = face == 1 ? -1 : 1;
  // Pass 1 takes each cell's first sphere without a branch on whether there is one: most of the
  // cells are empty or hold one sphere, which no branch predictor can guess, and the missed
  // guesses, not the tests, were most of a search's time. Then the rest of each list (a second
  // sphere in a cell is the rare case), then the tests.
  // Per axis, the neighbour cells' coordinates and periodic image shifts [length] for offsets
  // -1, 0, +1; a candidate keeps its offsets as one code (x | y << 2 | z << 4).
  int col_x[3], col_y[3], lay_z[3];
  double shift_x[3], shift_y[3], shift_z[3];
  bool layer_ok[3];
  for (int o = 0; o < 3; ++o) {
    int cx = cx_[i] + o - 1, cy = cy_[i] + o - 1, cz = cz_[i] + o - 1;
    shift_x[o] = cx < 0 ? -Lx_ : cx >= nx_ ? Lx_ : 0.0;
    shift_y[o] = cy < 0 ? -Ly_ : cy >= ny_ ? Ly_ : 0.0;
    col_x[o] = cx < 0 ? cx + nx_ : cx >= nx_ ? cx - nx_ : cx;
    col_y[o] = cy < 0 ? cy + ny_ : cy >= ny_ ? cy - ny_ : cy;
    if (Lz_ > 0.0) {  // a box's layers wrap as the columns
      shift_z[o] = cz < 0 ? -Lz_ : cz >= nz_ ? Lz_ : 0.0;
      lay_z[o] = cz < 0 ? cz + nz_ : cz >= nz_ ? cz - nz_ : cz, layer_ok[o] = true;
    } else {
      shift_z[o] = 0.0, lay_z[o] = cz, layer_ok[o] = cz >= 0 && cz < nz_;
    }
  }
  int n = 0;
  Candidate* cand = candidates_.data();
  for (int dzl = z_lo; dzl <= z_hi; ++dzl) {
    if (!layer_ok[dzl + 1]) continue;
    for (int dyc = y_lo; dyc <= y_hi; ++dyc) {
      const int row = (lay_z[dzl + 1] * ny_ + col_y[dyc + 1]) * nx_;
      const int code_yz = (dyc + 1) << 2 | (dzl + 1) << 4;
      for (int dxc = x_lo; dxc <= x_hi; ++dxc) {
        const int h = head_[row + col_x[dxc + 1]];
        cand[n] = {h, code_yz | (dxc + 1)};
        n += h >= 0 ? 1 : 0;
      }
    }
  }
  for (int m = 0, heads = n; m < heads; ++m)
    for (int j = next_[cand[m].j]; j >= 0; j = next_[j]) {
      if (n + 1 >= static_cast<int>(candidates_.size())) {
        candidates_.resize(2 * candidates_.size());
        cand = candidates_.data();
      }
      cand[n++] = {j, cand[m].cell};
    }
  // The receding ones and those whose lower bound rr / (-2 b) cannot beat the best so far are
  // dropped without a branch each (kept in place only if they may hit), then the few left are
  // tested against the best as it falls.
  struct Relative {
    double sx, sy, sz, dx, dy, dz, dvx, dvy, dvz, bb, rr;  // image shift, separation, velocity, dr.dv, |dr|^2 - d^2
  };
  const auto relative = [&](const Candidate& c) {
    const Body& b = body_[c.j];
    Relative r;
    r.sx = shift_x[c.cell & 3], r.sy = shift_y[c.cell >> 2 & 3], r.sz = shift_z[c.cell >> 4];
    r.dvx = a.vx - b.vx, r.dvy = a.vy - b.vy, r.dvz = a.u - b.u;
    r.dx = xi - (b.x0 + b.vx * t + r.sx), r.dy = yi - (b.y0 + b.vy * t + r.sy), r.dz = zi - (b.z0 + b.u * t + r.sz);
    r.bb = r.dx * r.dvx + r.dy * r.dvy + r.dz * r.dvz;
    r.rr = r.dx * r.dx + r.dy * r.dy + r.dz * r.dz - d2;
    return r;
  };
  int kept = 0;
  for (int m = 0; m < n; ++m) {
    const Relative r = relative(cand[m]);
    const bool may_hit = (r.bb < 0.0) & (r.rr < -2.0 * r.bb * best) & (cand[m].j != i);
    cand[kept] = cand[m];
    kept += may_hit ? 1 : 0;
  }
  work_.pair_tests += n - (face < 0 ? 1 : 0);  // a full search met the sphere itself in its own cell
  for (int m = 0; m < kept; ++m) {
    const Relative r = relative(cand[m]);
    if (!(r.rr < -2.0 * r.bb * best)) continue;  // its lower bound cannot beat the best
    const double disc = contact_discriminant(r.dx, r.dy, r.dz, r.dvx, r.dvy, r.dvz, d2);
    if (disc < 0.0) continue;  // passes by
    const double s = r.rr <= 0.0 ? 0.0 : r.rr / (std::sqrt(disc) - r.bb);
    if (s < best) best = s, best_s = s, partner = cand[m].j, best_sx = r.sx, best_sy = r.sy, best_sz = r.sz;
  }
  if (keep && partner == p.partner && best_s == std::max(0.0, p.t_pair - t)) return;  // the old best stands
  p.partner = partner;
  p.partner_count = partner < 0 ? 0 : count_[partner];
  p.shift_x = best_sx, p.shift_y = best_sy, p.shift_z = best_sz;
  p.t_pair = partner < 0 ? kNever : t + refine_contact(i, partner, best_sx, best_sy, best_sz, best_s);
}

double Engine3D::refine_contact(int i, int j, double sx, double sy, double sz, double s) const {
  // One Newton step on |dr|^2 = d^2 at the predicted time, evaluated as pair_collision will
  // (as in 2D): the contact is then exact to the coordinates' round-off.
  if (!(s > 0.0)) return s;
  const Body& a = body_[i];
  const Body& b = body_[j];
  const double tc = now_ + s, dvx = a.vx - b.vx, dvy = a.vy - b.vy, dvz = a.u - b.u;
  const double dx = (a.x0 - b.x0 - sx) + dvx * tc, dy = (a.y0 - b.y0 - sy) + dvy * tc,
               dz = (a.z0 - b.z0 - sz) + dvz * tc;
  const double slope = 2.0 * (dx * dvx + dy * dvy + dz * dvz);
  return slope < 0.0 ? std::max(0.0, s - (dx * dx + dy * dy + dz * dz - d_ * d_) / slope) : s;
}

void Engine3D::schedule(int i) {
  Plan& p = plan_[i];
  double t = p.t_pair;
  p.due = Due::Pair;
  if (p.t_wall < t) t = p.t_wall, p.due = p.wall_exact ? Due::Wall : Due::WallCheck;
  if (p.t_cell < t) t = p.t_cell, p.due = Due::Cell;
  tree_.set(i, t);
}

// ---------------------------------------------------------------------------------------------
// Events

EventKind Engine3D::process_next_event(double until) {
  // Stale pair predictions (the partner collided since) are renewed at their own time.
  for (int i = tree_.min_slot(); plan_[i].due == Due::Pair && count_[plan_[i].partner] != plan_[i].partner_count;
       i = tree_.min_slot()) {
    now_ = tree_.min_time();
    ++work_.stale;
    predict_pairs(i);
    schedule(i);
    if (!(tree_.min_time() <= until)) return EventKind::NotDue;
  }
  const int i = tree_.min_slot();
  const double t = tree_.min_time();
  if (!(t < kNever) || obs_.detector.step(t - now_)) {
    stop_ = StopReason::Collapsed;
    return EventKind::Stopped;
  }
  now_ = t;
  ++events_;
  EventKind kind = EventKind::Pair;
  Plan& p = plan_[i];
  switch (p.due) {
    case Due::Pair:
      pair_collision(i, p.partner, p.shift_x, p.shift_y, p.shift_z);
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
      p.t_wall = now_ + plate_->time_of_impact(z(i) - 0.5 * d_, vz(i), phase_at(now_));
      p.wall_exact = true;
      schedule(i);
      kind = EventKind::ImpactCheck;
      break;
  }
  const long long since = events_ - events_at_rebase_;
  const bool rebasing = since >= rebase_every_ || now_ >= rebase_after_;
  if (rebasing) rebase();
  finish_event(rebasing);
  return kind;
}

void Engine3D::pair_collision(int i, int j, double sx, double sy, double sz) {
  Body& a = body_[i];
  Body& b = body_[j];
  const double t = now_;
  const double dvx = a.vx - b.vx, dvy = a.vy - b.vy, dvz = a.u - b.u;
  const double dx = (a.x0 - b.x0 - sx) + dvx * t, dy = (a.y0 - b.y0 - sy) + dvy * t, dz = (a.z0 - b.z0 - sz) + dvz * t;
  const double dist = std::sqrt(dx * dx + dy * dy + dz * dz);
  obs_.gap(dist - d_);
  const double nx = dx / dist, ny = dy / dist, nz = dz / dist;  // the actual separation
  const double vn = dvx * nx + dvy * ny + dvz * nz;
  if (vn < 0.0) {
    obs_.detector.impact(vn);
    const double r = restitution_(i, j, t);
    const double delta = 0.5 * (1.0 + r) * vn;                       // < 0
    const double jx = delta * nx, jy = delta * ny, jz = delta * nz;  // velocity change of j (i: minus)
    const double kh_before = a.vx * a.vx + a.vy * a.vy + b.vx * b.vx + b.vy * b.vy;
    a.vx -= jx, a.vy -= jy, a.u -= jz, b.vx += jx, b.vy += jy, b.u += jz;
    a.x0 += jx * t, a.y0 += jy * t, a.z0 += jz * t;  // positions at t unchanged
    b.x0 -= jx * t, b.y0 -= jy * t, b.z0 -= jz * t;
    const double loss = 0.25 * m_ * (1.0 - r * r) * vn * vn;
    collision_virial_ -= m_ * delta * dist;  // r_ij . Delta p_i = -m delta |r_ij|
    const double kh_after = a.vx * a.vx + a.vy * a.vy + b.vx * b.vx + b.vy * b.vy;
    // (z_j - z_i) J_{j,z} = -dz m jz; the horizontal part is x and y
    obs_.pair<true>({t, loss, -(m_ * delta), -(dz * m_ * jz), 0.0, 0.5 * m_ * (kh_after - kh_before)});
    ++count_[i], ++count_[j];
  }
  predict_all(i);
  predict_all(j);
}

void Engine3D::wall_collision(int i) {
  double z_wall = 0.0, v_wall = 0.0;
  if (plate_) {
    const double phase = phase_at(now_);
    z_wall = plate_->height(phase);
    v_wall = plate_->velocity(phase);
  }
  const double zc = z_wall + 0.5 * d_;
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
  obs_.wall_jump(impact);
  ++count_[i];
  predict_all(i);
}

void Engine3D::cell_crossing(int i) {
  ++work_.cell_crossings;
  Body& b = body_[i];
  switch (plan_[i].cell_exit) {
    case 0:  // up (a box wraps it as x and y)
      if (++cz_[i] == nz_) cz_[i] = 0, b.z0 -= Lz_, plan_[i].shift_z -= Lz_, ++count_[i];
      break;
    case 1:
      if (--cz_[i] < 0) cz_[i] = nz_ - 1, b.z0 += Lz_, plan_[i].shift_z += Lz_, ++count_[i];
      break;
    // Through x = L (or 0, y likewise): wrapped, so the partner's image in the sphere's own plan
    // moves with it, and partners that planned against the old image are invalidated.
    case 2:
      if (++cx_[i] == nx_) cx_[i] = 0, b.x0 -= Lx_, plan_[i].shift_x -= Lx_, ++count_[i];
      break;
    case 3:
      if (--cx_[i] < 0) cx_[i] = nx_ - 1, b.x0 += Lx_, plan_[i].shift_x += Lx_, ++count_[i];
      break;
    case 4:
      if (++cy_[i] == ny_) cy_[i] = 0, b.y0 -= Ly_, plan_[i].shift_y -= Ly_, ++count_[i];
      break;
    case 5:
      if (--cy_[i] < 0) cy_[i] = ny_ - 1, b.y0 += Ly_, plan_[i].shift_y += Ly_, ++count_[i];
      break;
    default:
      break;
  }
  remove(i);
  insert(i, cell_of(cx_[i], cy_[i], cz_[i]));
  const int came_through = plan_[i].cell_exit;
  predict_cell(i);
  predict_pairs(i, came_through);  // the cells the move brought next to it
  schedule(i);
}

// ---------------------------------------------------------------------------------------------
// Rebase

void Engine3D::check_invariants() {
  // No overlap among neighbour pairs (any overlapping pair is in neighbouring cells), no sphere
  // below the bottom.
  const double t = now_;
  for (long i = 0; i < N_; ++i) {
    const Body& a = body_[i];
    const double xi = a.x0 + a.vx * t, yi = a.y0 + a.vy * t, zi = a.z0 + a.u * t;
    for (int dzl = -1; dzl <= (Lz_ > 0.0 && nz_ < 3 ? 0 : 1); ++dzl) {
      int cz = cz_[i] + dzl;
      if (Lz_ > 0.0) cz = (cz + nz_) % nz_;
      if (cz < 0 || cz >= nz_) continue;
      for (int dyc = -1; dyc <= 1; ++dyc)
        for (int dxc = -1; dxc <= 1; ++dxc) {
          const int cx = (cx_[i] + dxc + nx_) % nx_, cy = (cy_[i] + dyc + ny_) % ny_;
          for (int j = head_[cell_of(cx, cy, cz)]; j >= 0; j = next_[j]) {
            if (j <= i) continue;
            const Body& b = body_[j];
            double dx = xi - (b.x0 + b.vx * t), dy = yi - (b.y0 + b.vy * t);
            dx -= Lx_ * std::round(dx / Lx_), dy -= Ly_ * std::round(dy / Ly_);  // the nearest image
            double dz = zi - (b.z0 + b.u * t);
            if (Lz_ > 0.0) dz -= Lz_ * std::round(dz / Lz_);
            obs_.min_gap = std::min(obs_.min_gap, std::sqrt(dx * dx + dy * dy + dz * dz) - d_);
          }
        }
    }
  }
  if (Lz_ > 0.0) return;  // no bottom
  const double wall = plate_ ? plate_->height(phase_at(now_)) : 0.0;
  for (long i = 0; i < N_; ++i) {
    const double zi = z(i);
    obs_.min_clear = std::min(obs_.min_clear, zi - 0.5 * d_ - wall);
    obs_.max_height = std::max(obs_.max_height, zi);
  }
}

void Engine3D::resync_integrals() {
  obs_.integ.advance_to(now_);
  double sum_z = 0.0, P = 0.0, K = 0.0, Kh = 0.0;
  for (long i = 0; i < N_; ++i) {
    const Body& b = body_[i];
    const double v = vz(i), h = b.vx * b.vx + b.vy * b.vy;
    sum_z += z(i);
    P += m_ * v;
    K += 0.5 * m_ * (v * v + h);
    Kh += 0.5 * m_ * h;
  }
  obs_.integ.reset_state(now_, sum_z, P, K, 0, Kh);
}

void Engine3D::rebase() {
  obs_.integ.advance_to(now_);
  const long long interval_events = events_ - events_at_rebase_;
  const double interval_time = now_ - interval_start_;
  const double offset = clock_.fold(now_);
  const double t_new = now_ - offset;
  double apex = 0.0;  // highest any sphere is headed [length]
  for (long i = 0; i < N_; ++i) {
    Body& b = body_[i];
    const double xi = x(i), yi = y(i);  // into [0, L); every prediction is renewed below
    const double zi = z(i), v = vz(i);
    apex = std::max(apex, zi + (v > 0.0 && g_ > 0.0 ? 0.5 * v * v / g_ : 0.0));
    b.u = v + g_ * t_new;
    b.x0 = xi - b.vx * t_new;
    b.y0 = yi - b.vy * t_new;
    b.z0 = zi - t_new * (b.u - 0.5 * g_ * t_new);
  }
  check_resolution(apex, d_);
  now_ = t_new;
  restitution_.fold(offset);

  const double c = std::sqrt(2.0 * kinetic_energy() / (N_ * m_));  // thermal speed [length/time]
  const double events_per_free_time = double(interval_events) * d_ / (double(N_) * interval_time * interval_speed_);
  if (obs_.detector.end_interval(interval_events > 0 ? events_per_free_time : 0.0, interval_time, c))
    stop_ = StopReason::Collapsed;
  interval_speed_ = c;
  double c_over_g = Lz_ > 0.0 ? 100.0 * box_time() : c / g_;  // a box: 100 free-flight times
  if (!(c_over_g > 0.0)) c_over_g = rebase_after_;            // all at rest: keep the previous scale
  obs_.detector.set_time_scale(plate_ ? std::min(plate_->period(), c_over_g) : c_over_g);
  obs_.detector.scale_to(N_);
  rebase_after_ = now_ + (plate_ ? std::max(4.0 * plate_->period(), c_over_g) : c_over_g);

  recut_cells();
  check_invariants();
  resync_integrals();
  for (long i = 0; i < N_; ++i) predict_all(static_cast<int>(i));
  events_at_rebase_ = events_;
  interval_start_ = now_;
}

void Engine3D::set_particle(long i, double x, double y, double z, double vx, double vy, double vz) {
  Body& b = body_[i];
  b.vx = vx, b.vy = vy;
  b.u = vz + g_ * now_;
  b.x0 = x - vx * now_;
  b.y0 = y - vy * now_;
  b.z0 = z - now_ * (b.u - 0.5 * g_ * now_);
  ++count_[i];
  Tallies life = obs_.tallies_before_averaging;
  life += obs_.tallies;
  energy_0_ = total_energy() - life.energy_gain();
  rebase();
}

}  // namespace granular_langevin::core
