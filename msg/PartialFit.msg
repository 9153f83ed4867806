# The Langevin model fitted to the part of the COM height that the bed's kinetic energy does not
# explain (the partial spectrum of Z given E_K; docs/analysis.md §5.3), in the first band: the
# analyzer's ~partial_fit with parameter ~partial, the same numbers as analyze_bag --partial's
# fits[0].partial. Hatted values in units of c/g. Published only where the fit stands, so that
# a plot's autoscale never meets a NaN.
Header header
uint32 band               # which band, from 1
float64 band_lo           # the band, in omega-hat
float64 band_hi
uint32 segments           # Bartlett segments the cross periodograms average
float64 coherence         # |S_ZE|^2 / (S_ZZ S_EE), mean over the band's ordinates
float64 mu_hat
float64 mu_hat_err
float64 omega_hat
float64 omega_hat_err
float64 amplitude         # A-hat of the partial spectrum, as LangevinFit's
float64 amplitude_err
float64 gof_chi2_per_dof  # ~1 when the model describes the partial spectrum, >> 1 not
float64 gof_p_value
string errors             # "sandwich" where the goodness of fit rejects the model, else "model"
