#include "granular_langevin/core/measure/steady_state.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "granular_langevin/core/measure/batch_means.hpp"

namespace granular_langevin::core {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double mean(const std::vector<double>& x, std::size_t lo, std::size_t hi) {
  double s = 0.0;
  for (std::size_t i = lo; i < hi; ++i) s += x[i];
  return s / double(hi - lo);
}

// The least-squares trend through the block means, as the change between the centres of the
// two halves, relative to |whole mean|. Its error is from the residuals about the line (a trend
// left in them would inflate it: plain batch means of each half did, by the factor 4.4 of
// their lag-1 ceiling), their lag-1 correlation in [0, kMaxLag1] taken as batch_means does.
Estimate drift(const std::vector<double>& x) {
  const std::size_t B = x.size();
  const double m = mean(x, 0, B), whole = std::abs(m);
  if (!(whole > 0.0)) return {0.0, kNaN};
  double stt = 0.0, stx = 0.0;
  for (std::size_t b = 0; b < B; ++b) {
    const double t = double(b) - 0.5 * double(B - 1);
    stt += t * t, stx += t * (x[b] - m);
  }
  const double slope = stx / stt;  // per block
  std::vector<double> r(B);
  double ss = 0.0;
  for (std::size_t b = 0; b < B; ++b) {
    r[b] = x[b] - m - slope * (double(b) - 0.5 * double(B - 1));
    ss += r[b] * r[b];
  }
  double lag = 0.0;
  for (std::size_t b = 1; b < B; ++b) lag += r[b] * r[b - 1];
  const double rho = ss > 0.0 ? std::clamp(lag / ss, 0.0, kMaxLag1) : 0.0;
  const double var = ss / double(B - 2) * (1.0 + rho) / (1.0 - rho);
  const double half_gap = 0.5 * double(B);  // blocks between the halves' centres
  return {slope * half_gap / whole, std::sqrt(var / stt) * half_gap / whole};
}

// The change between the halves' means, relative to |whole mean|, its error from each half's
// scatter (batch means, lag-1 corrected). For the fluctuations, which change in steps (a noise
// that changes) as often as in trends: the residuals of a step about a line correlate from block
// to block, and the line's error grew to hide a doubling in 6 of 20 records.
Estimate halves(const std::vector<double>& x) {
  const std::size_t B = x.size(), h = B / 2;
  const double whole = std::abs(mean(x, 0, B));
  if (!(whole > 0.0) || h < 2) return {0.0, kNaN};
  const std::vector<double> first(x.begin(), x.begin() + std::ptrdiff_t(h)),
      second(x.end() - std::ptrdiff_t(h), x.end());
  const double e1 = batch_means_error(first).error, e2 = batch_means_error(second).error;
  return {(mean(second, 0, h) - mean(first, 0, h)) / whole, std::sqrt(e1 * e1 + e2 * e2) / whole};
}

// The fewest c/g an averaged time must span for a verdict on its drifts.
constexpr double kMinPieces = 4.0;

bool significant(const Estimate& e, double floor) {
  return std::abs(e.value) > kSteadySigmas * e.error && std::abs(e.value) > floor;
}

}  // namespace

SteadyState steady_state(const SteadyInput& in) {
  SteadyState s;
  const std::size_t B = std::min(in.E_K.size(), in.Z.size());
  if (B < 4) return s;
  s.E_K_drift = drift(in.E_K);
  s.Z_drift = drift(in.Z);
  // Blocks shorter than the gas's own time c/g are not independent however their lag-1 reads
  // (a few dozen blocks cannot show a correlation that spans them all): the drifts' errors
  // count the record's c/g as its independent pieces instead, at least one.
  const double pieces = in.gas_time > 0.0 ? double(B) * in.block_time / in.gas_time : double(B);
  if (in.Z_var.size() == B) s.Z_var_drift = halves(in.Z_var);
  if (in.V2.size() == B) s.V2_drift = halves(in.V2);
  if (in.gas_time > in.block_time) {
    const double inflation = std::sqrt(double(B) / std::max(1.0, pieces));
    s.E_K_drift.error *= inflation, s.Z_drift.error *= inflation;
    for (auto* d : {&s.Z_var_drift, &s.V2_drift})
      if (*d) (*d)->error *= inflation;
  }
  if (in.input.size() == B && in.dissipation.size() == B) {
    const double scale = std::max(mean(in.input, 0, B), mean(in.dissipation, 0, B));
    if (scale > 0.0) {
      std::vector<double> net(B);
      for (std::size_t b = 0; b < B; ++b) net[b] = (in.input[b] - in.dissipation[b]) / scale;
      // The net rate per block is the block's energy change over its time: neighbours
      // anti-correlate, so plain batch means overstate its error, which keeps this test mild.
      s.imbalance = Estimate{mean(net, 0, B), batch_means_error(net).error};
    }
  }
  const bool ek = significant(s.E_K_drift, kDriftFloor), z = significant(s.Z_drift, kDriftFloor);
  const bool zvar = s.Z_var_drift && significant(*s.Z_var_drift, kFluctuationFloor);
  const bool v2 = s.V2_drift && significant(*s.V2_drift, kFluctuationFloor);
  const bool energy = s.imbalance && significant(*s.imbalance, kImbalanceFloor);
  if (!energy && pieces < kMinPieces) {
    // Too few of the gas's own times to tell a drift from a fluctuation (the energy balance,
    // where known, still tells a transient).
    std::ostringstream os;
    os.precision(3);
    os << "too short to tell: the averaged time spans " << pieces << " c/g; a verdict on drifts needs " << kMinPieces
       << " (" << kMinPieces * in.gas_time << " time units)";
    s.note = os.str();
    return s;
  }
  s.steady = !(ek || z || zvar || v2 || energy);
  if (*s.steady) return s;

  std::ostringstream os;
  os.precision(3);
  os << "not a steady state:";
  const char* sep = " ";
  const auto say = [&](const char* name, const Estimate& d) {
    os << sep << name << (d.value > 0 ? " rose" : " fell") << " by " << 100.0 * std::abs(d.value) << " % ("
       << std::abs(d.value) / d.error << " sigma) between the halves of the averaged time";
    sep = "; ";
  };
  if (ek) say("E_K", s.E_K_drift);
  if (z) say("Z", s.Z_drift);
  if (zvar) say("the variance of Z", *s.Z_var_drift);
  if (v2) say("the mean V_z^2", *s.V2_drift);
  if (energy) {
    const double r = s.imbalance->value;  // (in - out) / max(in, out)
    os << sep << "the energy input is " << (r > 0 ? 1.0 / (1.0 - r) : 1.0 + r) << " times the dissipation ("
       << std::abs(r) / s.imbalance->error << " sigma)";
    sep = "; ";
  }
  // The time in which the transient changes what it drifts in by its own size: a drifting mean
  // at its rate between the halves, the stored energy at the net power.
  const double half_gap = 0.5 * double(B) * in.block_time;
  double tau = std::numeric_limits<double>::infinity();
  for (const auto& [flagged, d] :
       {std::pair(ek, s.E_K_drift), std::pair(z, s.Z_drift), std::pair(zvar, s.Z_var_drift.value_or(Estimate{})),
        std::pair(v2, s.V2_drift.value_or(Estimate{}))})
    if (flagged) tau = std::min(tau, half_gap / std::abs(d.value));
  if (energy && in.stored_energy > 0.0) {
    const double net = std::abs(s.imbalance->value) * std::max(mean(in.input, 0, B), mean(in.dissipation, 0, B));
    tau = std::min(tau, in.stored_energy / net);
  }
  os << ": the averages are of a transient, which changes by its own size in " << tau
     << " time units; a warmup of several times that (this run's is " << in.warmup
     << "), or a longer duration, lets it settle";
  s.note = os.str();
  return s;
}

void put_steady_state(nlohmann::json& j, const SteadyState& s) {
  if (s.steady)
    j["steady"] = *s.steady;
  else
    j["steady"] = nullptr;
  j["steady_note"] = s.note;
  if (!s.steady) return;
  put_estimate(j, "E_K_drift", s.E_K_drift);
  put_estimate(j, "Z_drift", s.Z_drift);
  if (s.Z_var_drift) put_estimate(j, "Z_var_drift", *s.Z_var_drift);
  if (s.V2_drift) put_estimate(j, "V2_drift", *s.V2_drift);
  if (s.imbalance) put_estimate(j, "energy_imbalance", *s.imbalance);
}

}  // namespace granular_langevin::core
