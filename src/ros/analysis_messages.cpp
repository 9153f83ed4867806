#include "granular_langevin/ros/analysis_messages.hpp"

#include <cmath>
#include <cstring>
#include <limits>
#include <optional>
#include <stdexcept>
#include <string>

namespace granular_langevin::ros_wrappers {

namespace {
// Where each message keeps the schema's keys (record_analysis.hpp).
using core::MessageField;
constexpr MessageField<LangevinFit> kFitFields[] = {
    {"mu_hat", &LangevinFit::mu_hat, &LangevinFit::mu_hat_err},
    {"omega_hat", &LangevinFit::omega_hat, &LangevinFit::omega_hat_err},
    {"amplitude", &LangevinFit::amplitude, &LangevinFit::amplitude_err},
    {"fdr_ratio", &LangevinFit::fdr_ratio, &LangevinFit::fdr_ratio_err},
    {"mu_hat_fdt", &LangevinFit::mu_hat_fdt, &LangevinFit::mu_hat_fdt_err},
    {"omega_hat_fdt", &LangevinFit::omega_hat_fdt, &LangevinFit::omega_hat_fdt_err}};
// The moments a fit rests on (LangevinFit carries no per-component E_K).
constexpr MessageField<LangevinFit> kFitMomentFields[] = {{"E_K", &LangevinFit::E_K, &LangevinFit::E_K_err},
                                                          {"K_CM", &LangevinFit::K_CM, &LangevinFit::K_CM_err},
                                                          {"Z_mean", &LangevinFit::Z_mean, &LangevinFit::Z_mean_err},
                                                          {"Z_var", &LangevinFit::Z_var, &LangevinFit::Z_var_err}};
constexpr MessageField<PlateFit> kPlateFields[] = {
    {"zeta", &PlateFit::zeta, &PlateFit::zeta_err},
    {"theta", &PlateFit::theta, &PlateFit::theta_err},
    {"P_b", &PlateFit::P_b, &PlateFit::P_b_err},
    {"P_b_scaled", &PlateFit::P_b_scaled, &PlateFit::P_b_scaled_err},
    {"sigma_hat", &PlateFit::sigma_hat, &PlateFit::sigma_hat_err},
    {"sigma_hat_P_b", &PlateFit::sigma_hat_P_b, &PlateFit::sigma_hat_P_b_err},
    {"K_CM_over_E_K", &PlateFit::K_CM_over_E_K, &PlateFit::K_CM_over_E_K_err},
    {"K_CM_over_E_K_model", &PlateFit::K_CM_over_E_K_model, &PlateFit::K_CM_over_E_K_model_err},
    {"zeta_bias_correction", &PlateFit::zeta_bias_correction, nullptr},
    {"drive_omega_hat", &PlateFit::drive_omega_hat, nullptr},
    {"A0_omega_over_c", &PlateFit::A0_omega_over_c, nullptr}};
constexpr MessageField<ThermalFit> kThermalFields[] = {
    {"K_CM_over_kT_half", &ThermalFit::K_CM_over_kT_half, &ThermalFit::K_CM_over_kT_half_err},
    {"K_CM_over_Kz", &ThermalFit::K_CM_over_Kz, &ThermalFit::K_CM_over_Kz_err},
    {"lambda", &ThermalFit::lambda, nullptr},
    {"lambda_c", &ThermalFit::lambda_c, nullptr},
    {"kcm_rescale", &ThermalFit::kcm_rescale, nullptr}};

// What a first fit of the first band takes where the record cannot forecast it [c/g]: the
// shipped scenes' first fits came at 20-180 c/g.
constexpr double kTypicalFitCg = 150.0;

// c/g of the analysis [time], 0 before its moments.
double c_over_g(const analysis::RecordAnalysis& a) {
  return a.sim_time_c_over_g > 0.0 ? a.sim_time / a.sim_time_c_over_g : 0.0;
}
}  // namespace

std::optional<LangevinFit> fit_message(const analysis::RecordAnalysis& a, std::size_t band) {
  if (a.samples == 0 || band >= a.fits.size() || !a.fits[band].free.ok) return std::nullopt;
  const analysis::BandFit& b = a.fits[band];
  LangevinFit m;
  m.ok = a.ok;
  m.reason = a.message;
  m.band = static_cast<uint32_t>(band + 1);
  m.refused = a.refused;
  m.replicas = static_cast<uint32_t>(a.replicas);
  m.steady = static_cast<int8_t>(core::steady_code(a.steady));
  m.steady_note = a.steady.note;
  m.samples = a.samples;
  m.sim_time_c_over_g = a.sim_time_c_over_g;
  m.gaps = a.gaps;
  m.lost_samples = a.lost_samples;
  m.c = a.c;
  core::put_fields(m, a, analysis::kRecordEstimates, kFitMomentFields, a.dimension, false);
  m.band_lo = b.lo, m.band_hi = b.hi;
  core::put_fields(m, b, analysis::kBandEstimates, kFitFields, a.dimension);
  m.gof_chi2_per_dof = b.free.gof_chi2_per_dof;
  m.gof_p_value = b.free.gof_p_value;
  const std::optional<bool> model = b.free.model_ok();
  m.model_ok = static_cast<int8_t>(model ? (*model ? 1 : 0) : -1);
  m.model_note = analysis::model_message(b);
  return m;
}

std::optional<PartialFit> partial_fit_message(const analysis::RecordAnalysis& a, std::size_t band) {
  if (a.samples == 0 || band >= a.fits.size() || !a.fits[band].partial || !a.fits[band].partial->fit.ok)
    return std::nullopt;
  const analysis::BandFit& b = a.fits[band];
  // Read off the JSON object, so that the message and analyze_bag cannot scale differently.
  const nlohmann::json j = analysis::partial_json(*b.partial, b.c_over_g, b.amplitude_scale);
  PartialFit m;
  m.band = static_cast<uint32_t>(band + 1);
  m.band_lo = b.lo, m.band_hi = b.hi;
  m.segments = j.at("segments").get<uint32_t>();
  m.coherence = j.at("coherence").get<double>();
  m.mu_hat = j.at("mu_hat").get<double>(), m.mu_hat_err = j.at("mu_hat_err").get<double>();
  m.omega_hat = j.at("omega_hat").get<double>(), m.omega_hat_err = j.at("omega_hat_err").get<double>();
  m.amplitude = j.at("amplitude").get<double>(), m.amplitude_err = j.at("amplitude_err").get<double>();
  m.gof_chi2_per_dof = j.at("gof_chi2_per_dof").get<double>();
  m.gof_p_value = j.at("gof_p_value").get<double>();
  m.errors = j.at("errors").get<std::string>();
  return m;
}

FitProgress progress_message(const analysis::RecordAnalysis& a, const ProgressContext& context) {
  FitProgress m;
  m.samples = context.record_samples;
  m.replicas = static_cast<uint32_t>(a.replicas);
  m.segments = context.segments;
  m.gaps = a.gaps;
  m.lost_samples = a.lost_samples;
  m.refused = a.refused;
  m.steady = static_cast<int8_t>(core::steady_code(a.steady));
  m.steady_note = a.steady.note;
  m.fitted = !a.fits.empty() && a.fits.front().free.ok && a.samples > 0;
  m.sim_time_c_over_g = a.sim_time_c_over_g;
  m.pace_c_over_g_per_s = context.pace_c_over_g_per_s;
  // A record that is not a steady state has no fit (the model describes one), and no forecast:
  // more of it does not make it steady.
  const bool not_steady = m.steady == 0;
  m.state = a.refused ? "refused" : not_steady ? "not_steady" : m.fitted ? "fitted" : "collecting";
  // Before the moments there is no c/g: the samples' mean E_K gives it.
  const double cg = c_over_g(a) > 0.0 ? c_over_g(a) : context.c_over_g_guess;  // [time]
  if (!m.fitted && !a.refused && !not_steady && cg > 0.0) {
    // This record's forecast where the failed check gives one; else what a first fit takes.
    m.forecast = std::isfinite(a.needed_sim_time) && a.needed_sim_time > 0.0;
    const double needed = m.forecast ? a.needed_sim_time : kTypicalFitCg * cg;  // [time]
    m.needed_c_over_g = needed / cg;
    const double have = context.record_samples > 0 ? context.record_time : 0.0;  // one stream's [time]
    if (context.pace_time_per_s > 0.0) m.seconds_to_fit = std::max(0.0, needed - have) / context.pace_time_per_s;
  }
  if (!m.fitted && !a.refused && !not_steady)
    m.reason = forecast_text(m, context) + a.message;
  else if (a.refused || !a.ok)
    m.reason = a.message;
  return m;
}

std::string forecast_text(const FitProgress& m, const ProgressContext& context) {
  if (!(m.needed_c_over_g > 0.0)) return "";
  char text[320];
  int n = m.forecast
              ? std::snprintf(text, sizeof text, "T = %.3g c/g of ~%.3g needed", m.sim_time_c_over_g, m.needed_c_over_g)
              : std::snprintf(text, sizeof text, "T = %.3g c/g; a first fit typically needs ~%.3g", m.sim_time_c_over_g,
                              m.needed_c_over_g);
  if (m.seconds_to_fit > 0.0) {
    n += std::snprintf(text + n, sizeof text - std::size_t(n), ": ~%s at this pace",
                       duration_text(m.seconds_to_fit).c_str());
    // A wait longer than a person watches: the pace that gives the fit in a minute.
    if (m.seconds_to_fit > 90.0)
      n += std::snprintf(text + n, sizeof text - std::size_t(n), "; real_time_factor %.2g gives it in ~60 s",
                         m.seconds_to_fit * context.pace_time_per_s / 60.0);
  }
  std::snprintf(text + n, sizeof text - std::size_t(n), ". ");
  return text;
}

std::string duration_text(double seconds) {
  char text[32];
  if (seconds < 120.0)
    std::snprintf(text, sizeof text, "%.0f s", seconds);
  else if (seconds < 7200.0)
    std::snprintf(text, sizeof text, "%.0f min", seconds / 60.0);
  else if (seconds < 172800.0)
    std::snprintf(text, sizeof text, "%.0f h", seconds / 3600.0);
  else
    std::snprintf(text, sizeof text, "%.0f days", seconds / 86400.0);
  return text;
}

PlateFit plate_fit_message(const analysis::PlateAnalysis& p, int dimension) {
  PlateFit m;
  core::put_fields(m, p, analysis::kPlateEstimates, kPlateFields, dimension);
  core::put_fields(m, p, analysis::kPlateValues, kPlateFields, dimension);
  return m;
}

ThermalFit thermal_fit_message(const analysis::ThermalAnalysis& t, int dimension) {
  ThermalFit m;
  core::put_fields(m, t, analysis::kThermalEstimates, kThermalFields, dimension);
  core::put_fields(m, t, analysis::kThermalValues, kThermalFields, dimension);
  return m;
}

analysis::BinnedSpectrum display_grid(const analysis::RecordAnalysis& a) {
  const double c_over_g = a.sim_time_c_over_g > 0.0 ? a.sim_time / a.sim_time_c_over_g : 0.0;
  analysis::Periodogram none;  // a record too short: every bin NaN
  return analysis::grid_bin(a.samples > 0 ? a.spectrum : none, a.excluded, c_over_g, a.psd_scale, kGridLowDecade,
                            kGridHighDecade, kGridBinsPerDecade);
}

Spectrum spectrum_message(const analysis::RecordAnalysis& a, std::size_t max_ordinates) {
  Spectrum m;
  m.samples = a.samples;
  m.sim_time_c_over_g = a.sim_time_c_over_g;
  m.c = a.c;
  m.psd_scale = a.psd_scale;
  const std::size_t K = a.spectrum.w.size();
  const std::size_t block = K > 1 ? std::max<std::size_t>(1, (K - 1 + max_ordinates - 1) / max_ordinates) : 1;
  m.block = static_cast<uint32_t>(block);
  const double c_over_g = a.sim_time_c_over_g > 0.0 ? a.sim_time / a.sim_time_c_over_g : 0.0;
  for (std::size_t k = 1; k < K; k += block) {
    const std::size_t e = std::min(K, k + block);
    double w = 0.0, P = 0.0;
    for (std::size_t q = k; q < e; ++q) w += a.spectrum.w[q], P += a.spectrum.P[q];
    w /= double(e - k), P /= double(e - k);
    m.omega.push_back(w);
    m.power.push_back(P);
    m.w_hat.push_back(w * c_over_g);
    m.power_scaled.push_back(P / a.psd_scale);
  }
  const analysis::BinnedSpectrum grid = display_grid(a);
  m.grid_w_hat = grid.w;
  m.grid_power = grid.P;
  m.grid_count.assign(grid.count.begin(), grid.count.end());
  m.display_w_hat = a.display.w;
  m.display_power = a.display.P;
  m.display_error = a.display.P_err;
  m.display_count.assign(a.display.count.begin(), a.display.count.end());
  if (a.thermal)
    for (const double P : a.display.P) m.display_power_kcm.push_back(P * a.thermal->kcm_rescale);
  if (!a.fits.empty()) {
    // The first band's fit as the continuous-time model in scaled units: A-hat / D-hat.
    const analysis::BandFit& b = a.fits[0];
    for (const double wh : a.display.w) {
      const double d = b.omega_hat.value * b.omega_hat.value - wh * wh;
      m.model_power.push_back(b.amplitude.value / (d * d + b.mu_hat.value * b.mu_hat.value * wh * wh));
    }
  }
  return m;
}

}  // namespace granular_langevin::ros_wrappers
