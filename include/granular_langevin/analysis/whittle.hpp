// Whittle maximum-likelihood fit of the Langevin model to a periodogram (docs/analysis.md):
//   -ln L = sum_k [ln S(w_k) + P_k / S(w_k)]  over the band, excluding k = 0, Nyquist and the
// drive bins, with S the exact aliased PSD of the sampled process. Parameters are
// (ln mu, ln Omega, ln A), or (ln mu, ln Omega) with A = kappa mu fixed by the FDT.
// With the segments' end states known, P_k is first freed of the record's end effect: for the
// sampled Langevin process the DFT is X_k = b_k . Delta + (filtered white noise), exactly, with
// Delta the jump between the first state and the one after the last, so |X_k - b_k . Delta|^2
// are independent exponentials of mean S(w_k) at every record length and in every band. b_k
// depends on the parameters, so the fit is repeated with b_k from its own optimum until that
// stands still. Error bars from the inverse Hessian of -ln L; with the Hann taper, whose
// neighbouring ordinates are correlated, from the sandwich H^-1 J H^-1 with J the score's
// variance under those correlations.
// Hand-written: the model, its exclusions and the Gamma likelihood are the product; a generic
// optimiser adds nothing for 2-3 parameters and Fisher scoring converges in a few steps.
#pragma once

#include <Eigen/Dense>

#include <cmath>
#include <functional>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "granular_langevin/analysis/langevin.hpp"
#include "granular_langevin/analysis/periodogram.hpp"

namespace granular_langevin::analysis {

struct WhittleOptions {
  double w_lo = 0.0, w_hi = 0.0;          // band [rad/time]
  std::optional<double> fdt_kappa;        // A = kappa mu (FDT-constrained fit) [length^2/time^2]
  std::size_t max_raw_ordinates = 20000;  // beyond this, average consecutive ordinates in blocks
  // Further starting points (e.g. the other fit's optimum): the fit keeps the best optimum.
  std::vector<LangevinParams> more_starts;
  // A periodogram without end states (no velocity record) is modelled by its expected value
  // (the finite-record mean, docs/physics.md §6.2); `false` models it by the infinite-record PSD.
  bool finite_record = true;
};

// A fit's reported standard error in a log-parameter above this is no measurement: the
// likelihood is then too far from Gaussian for an error bar to mean what it says.
constexpr double kMaxLogError = 1.0 / 3.0;
// A parameter counts as resolved from a limit when holding it there raises -ln L by more than
// this: 8 is the rise at 4 standard errors of a Gaussian likelihood.
constexpr double kResolvedRise = 8.0;
constexpr int kProfileIterations = 30;  // steps of a limit test's refit: those below the bar fall within a few
// The goodness of fit's p-value below which the model is rejected in a band: one band in a
// thousand of a process the model describes.
constexpr double kModelP = 1e-3;

struct WhittleFit {
  bool ok = false;
  std::string message;
  LangevinParams params;
  double mu_err = 0.0, Omega_err = 0.0, A_err = 0.0;  // standard errors (physical units)
  Eigen::MatrixXd cov_log;                            // covariance of the fitted log-parameters
  std::size_t ordinates = 0, blocks = 0;
  int iterations = 0;          // Fisher-scoring steps of the kept optimum, all passes
  int passes = 0;              // end-state corrections until the optimum stood still
  bool end_corrected = false;  // the exact finite-record likelihood (end states known)
  double neg_log_likelihood = 0.0;
  // Goodness of fit: chi^2 per degree of freedom of the band's ordinates over the fitted model,
  // in kGofGroups log-spaced groups (whittle.cpp), the groups' variances including the taper's
  // correlations. ~1 when the model describes the band; >> 1 when it does not, which `ok` (the
  // parameters are identified) cannot see. NaN with too few groups.
  double gof_chi2_per_dof = std::numeric_limits<double>::quiet_NaN();
  int gof_dof = 0;  // its degrees of freedom: groups less parameters
  // P(chi^2 >= the statistic) under the model; below kModelP the model is rejected (model_ok()).
  double gof_p_value = std::numeric_limits<double>::quiet_NaN();
  // The Markovian Langevin model describes the band (nullopt: too few groups to tell). Where it
  // does not, the parameters are those of the model spectrum nearest the band's (the Whittle
  // projection), with errors of the pseudo-true values (misspecified_errors) untapered.
  // No verdict without a fit that stands (ok), and none on too few groups.
  std::optional<bool> model_ok() const {
    if (!ok || !std::isfinite(gof_p_value)) return std::nullopt;
    return gof_p_value >= kModelP;
  }
  // Where the model is rejected (untapered): the errors are the misspecification-robust
  // sandwich's, errors of the pseudo-true values (whittle_projection of the true spectrum).
  bool misspecified_errors = false;
  // A failed fit's rough forecast: how many times this record's length the check that failed
  // needs, from how its measure grows with the record (ordinates and -ln L rises grow as T,
  // log errors fall as T^-1/2); NaN where the failure says nothing of the length.
  double record_factor = std::numeric_limits<double>::quiet_NaN();
};

// The ordinates ks of a periodogram with end states, freed of the end effect under the
// parameters: q |X_k - b_k . Delta|^2 (see above), from the stored moments.
std::vector<double> end_corrected(const Periodogram& p, const std::vector<std::size_t>& ks,
                                  const LangevinParams& params);

WhittleFit whittle_fit(const Periodogram& p, const std::vector<bool>& excluded, const WhittleOptions& options,
                       const LangevinParams& start);

// The goodness of fit of independent block means (untapered): ratio[j] the mean ordinate over
// the model in block j of n[j] ordinates at w[j] (ascending); the groups as WhittleFit's.
double gof_chi2_per_dof(const std::vector<double>& w, const std::vector<double>& n, const std::vector<double>& ratio,
                        int parameters, int& dof);
// P(chi^2 >= chi2_per_dof * dof) with dof degrees of freedom; NaN without any.
double gof_p_value(double chi2_per_dof, int dof);

// The pseudo-true values: the parameters whose model spectrum is nearest psd(w) (the true PSD of
// the sampled process, [length^2 time]) in the band by the Whittle divergence, which free fits of
// ever longer records of that process approach. Equal to the truth where the model holds.
LangevinParams whittle_projection(const std::function<double(double)>& psd, double dt, const WhittleOptions& options,
                                  const LangevinParams& start);

}  // namespace granular_langevin::analysis
