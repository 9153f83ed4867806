// The COM's motion beyond the bed's kinetic energy (docs/analysis.md §5.3): the partial spectrum of
// Z given E_K, S_ZZ.E = S_ZZ - |S_ZE|^2 / S_EE, is the spectrum of the part of Z that no linear
// filter of E_K predicts. Where the COM follows the granular temperature's slow fluctuations (the
// excess below the resonance that rejects the Markovian Langevin model), that part is what is
// left for a Langevin oscillator driven by a white noise, and the Langevin model is fitted to it.
// The estimate: from m Bartlett segments of a Gaussian pair, Shat_ZZ.E ~ S_ZZ.E chi^2_{2(m-1)} / (2m)
// (the complex Wishart's conditional variance), so m / (m - 1) of it is unbiased with the
// statistics of a mean of m - 1 periodograms, which the Whittle fit takes as it is.
// Hand-written: the estimator and its fit are the product; see gle.hpp.
#pragma once

#include <limits>
#include <string>
#include <vector>

#include "granular_langevin/analysis/gle.hpp"
#include "granular_langevin/analysis/langevin.hpp"
#include "granular_langevin/analysis/periodogram.hpp"

namespace granular_langevin::analysis {

// m / (m - 1) (P_xx - |P_xe|^2 / P_ee), Hann-tapered, on p's even ordinates, as a Bartlett mean
// of m - 1 segments and without end states; empty (no ordinates) unless p has cross
// periodograms and m >= 2.
Periodogram partial_periodogram(const Periodogram& p);

// The Langevin model fitted to the partial spectrum in one band, and how much of Z there E_K
// explains.
struct PartialFit {
  SpectralFit fit;        // theta: ln(Omega, mu, A)
  LangevinParams params;  // [1/time], [rad/time], [length^2/time^3]
  int segments = 0;       // m: the Bartlett segments the cross periodograms average
  double coherence = std::numeric_limits<double>::quiet_NaN();  // |S_ZE|^2 / (S_ZZ S_EE), ordinate mean over the band
  std::string message;                                          // why there is no fit
};
PartialFit fit_partial(const Periodogram& p, const std::vector<bool>& excluded, double lo, double hi,
                       const LangevinParams& start);

}  // namespace granular_langevin::analysis
