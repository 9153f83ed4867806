// Periodogram in the paper's convention (docs/physics.md §0): two-sided, angular frequency,
// P_k = (dt / n) |sum_j (x_j - xbar) e^{-i w_k j dt}|^2 at w_k = 2 pi k / (n dt), so that
// E[P_k] -> S_aliased(w_k) and Var x = int S dw / 2 pi. Computed with FFTW (r2c).
#pragma once

#include <complex>
#include <cstddef>
#include <vector>

namespace granular_langevin::analysis {

// The periodic Hann taper's mean power, which a tapered periodogram is divided by: its DFT is
// X_k / 2 - (X_{k-1} + X_{k+1}) / 4.
constexpr double kHannPower = 3.0 / 8.0;

struct Periodogram {
  double dt = 0.0;        // sample spacing [time]
  std::size_t n = 0;      // samples per segment
  int segments = 1;       // periodograms averaged per ordinate (Bartlett): each is Gamma(segments)
  std::vector<double> w;  // w_k, k = 0 .. n/2 [rad/time]
  std::vector<double> P;  // P_k [x^2 time]
  bool hann = false;      // P of the Hann-tapered record

  // End states, for the exact finite-record likelihood (docs/analysis.md section 3): each
  // segment's jump Delta = (Z, V)(first sample) - (Z, V)(sample after its last), as moments
  // with the ordinates. With X_k the (tapered) DFT and q = dt / (n * taper power) the scale of
  // P_k = q |X_k|^2: X_dZ[k] and X_dV[k] are the means over segments of q X_k dZ and q X_k dV,
  // and dZdZ, dZdV, dVdV those of q dZ^2, q dZ dV and q dV^2. Empty without a velocity record.
  std::vector<std::complex<double>> X_dZ, X_dV;
  double dZdZ = 0.0, dZdV = 0.0, dVdV = 0.0;
  bool has_end_states() const { return !X_dZ.empty(); }
  // With a second channel e (the kinetic energy E_K): the Hann-tapered periodograms of x and of
  // e and their cross periodogram q_h X_h,k conj(E_h,k), whatever the taper of P (the partial
  // spectrum they make has no end-state correction, and the taper keeps the end effect's leakage
  // out of it); empty without one.
  std::vector<double> P_xx_h, P_ee_h;
  std::vector<std::complex<double>> P_xe_h;
  bool has_cross() const { return !P_ee_h.empty(); }
};

// The largest length <= n that is `multiple_of` times a product of 2, 3, 5 and 7, or 0 if
// n < multiple_of. FFTW's cost depends on the length's prime factors, not only its size (a
// prime length costs several times a smooth one: docs/performance.md), and near n such lengths
// are a fraction of a percent apart, so cutting to one loses almost nothing.
std::size_t fft_length(std::size_t n, std::size_t multiple_of = 1);

// Hann taper optional (then scaled so that a white spectrum keeps its level). With the
// velocity v (v = dx/dt), also the end states: x[n] and v[n] must then exist, one sample past
// the n transformed.
// With e, also the Hann-tapered cross periodograms with e (e's mean removed).
Periodogram periodogram(const double* x, std::size_t n, double dt, bool hann = false, const double* v = nullptr,
                        const double* e = nullptr);
// Bartlett: the mean of the periodograms of `segments` consecutive non-overlapping segments of
// n / segments samples each (less variance per ordinate, coarser frequency grid).
Periodogram averaged_periodogram(const double* x, std::size_t n, double dt, int segments, bool hann = false,
                                 const double* v = nullptr, const double* e = nullptr);
// Adds `other` (same length and taper) into `sum` with weight w: P and the end-state moments,
// so that means over segments and replicas are one operation.
void accumulate(Periodogram& sum, const Periodogram& other, double w);

// Log-binned display spectrum: mean P (not mean log P) per bin, and the count of ordinates.
struct BinnedSpectrum {
  std::vector<double> w, P, P_err;  // bin centre (geometric mean of its ordinates), mean, mean / sqrt(count)
  std::vector<int> count;
};
BinnedSpectrum log_bin(const Periodogram& p, const std::vector<bool>& excluded, int bins_per_decade = 10);

// The same on a fixed grid, for a display that follows bin k over time: bin k holds the
// ordinates with w * w_scale in [10^(lo + k/b), 10^(lo + (k+1)/b)), b = bins_per_decade, for
// the decades lo..hi; w is the bin's geometric centre, P the mean of P / P_scale there (NaN
// where no ordinate falls), count the ordinates.
BinnedSpectrum grid_bin(const Periodogram& p, const std::vector<bool>& excluded, double w_scale, double P_scale,
                        int lo_decade, int hi_decade, int bins_per_decade = 10);

}  // namespace granular_langevin::analysis
