# Langevin fit of the COM in one band and the moments it rests on: every field a scalar for
# rqt_plot (e.g. /analyzer/fit/mu_hat). Hatted values are in units of c/g; errors are standard
# errors (batch means, or the inverse Hessian of -ln L of the Whittle fit). Published only when
# the band's fit is made (the first band on ~fit, band k on ~band<k>_fit), so that a plot's
# autoscale never meets a NaN; until then ~progress says why not and how long it takes. Only
# the FDT-constrained fit's fields can be NaN, where that fit alone fails.
Header header
bool ok
string reason             # why not ok ("" when ok): the analysis's (e.g. not a steady state)
uint32 band               # which band, from 1
uint64 samples
float64 sim_time_c_over_g
uint64 gaps               # sequence gaps seen in the telemetry (each restarts the record)
uint64 lost_samples
float64 c
float64 E_K
float64 E_K_err
float64 K_CM
float64 K_CM_err
float64 Z_mean
float64 Z_mean_err
float64 Z_var
float64 Z_var_err
float64 band_lo           # the band, in omega-hat
float64 band_hi
float64 mu_hat
float64 mu_hat_err
float64 omega_hat         # Omega-hat, the fitted restoring frequency
float64 omega_hat_err
float64 amplitude         # A-hat = (I / M^2) N / (c g), the noise intensity
float64 amplitude_err
float64 fdr_ratio         # I / (2 M mu kT): 1 when the FDT holds
float64 fdr_ratio_err
float64 gof_chi2_per_dof  # goodness of fit in the band: ~1 when the model describes it, >> 1 not
float64 gof_p_value       # P(chi^2 >= it) under the model
int8 model_ok             # 1: the Langevin model describes the band; 0: rejected (p < 1e-3; model_note); -1: cannot tell
string model_note         # why not, and what the numbers then are
float64 mu_hat_fdt        # FDT-constrained fit (amplitude fixed by kT)
float64 mu_hat_fdt_err
float64 omega_hat_fdt
float64 omega_hat_fdt_err
int8 steady               # 1 steady, 0 not (steady_note says why), -1 too few blocks to tell
string steady_note
bool refused              # a collapsed stream: not analysed (reason says why)
uint32 replicas           # independent replicas merged in this fit (1: one stream)
