# COM power spectrum of the analysed record (two-sided, angular; docs/physics.md §0).
# Raw arrays are the periodogram ordinates k >= 1, averaged in consecutive blocks of
# `block` ordinates when the record is long (block = 1: raw). Scaled: w-hat = w c/g and
# P / (c^5 / (N g^3)). The display spectrum is log-binned (mean P per bin, with its count).
Header header
uint64 samples            # samples behind the moments; the periodogram uses a few fewer (fft_length)
float64 sim_time_c_over_g
float64 c                 # thermal velocity sqrt(2 E_K / m) used for the scaling [length/time]
float64 psd_scale         # c^5 / (N g^3)
uint32 block
float64[] omega           # [rad/time]
float64[] power           # [length^2 time]
float64[] w_hat               # omega c / g
float64[] power_scaled
float64[] display_w_hat
float64[] display_power   # scaled
float64[] display_error   # mean / sqrt(count)
uint32[] display_count
float64[] model_power     # first band's fitted model at display_w_hat (scaled)
float64[] display_power_kcm  # thermal-wall scenes: Eq. (pscmhsc-2d_2), I / (4 (c/g)^3 K_CM / M)
# The same on a fixed log grid in w-hat, 10 bins a decade from 1e-3 to 1e3 whatever the
# record: grid_power[k] is the same w-hat at every update (rqt_plot /analyzer/spectrum/grid_power[30]
# is w-hat = 1.12); NaN where no ordinate falls yet.
float64[] grid_w_hat
float64[] grid_power      # scaled, mean per bin
uint32[] grid_count
