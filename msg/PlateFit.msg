# Plate scenes only: drive response and power injection (docs/physics.md §3.2), scalars.
Header header
float64 zeta              # lock-in COM response over A0, bias-corrected
float64 zeta_err
float64 theta             # phase [rad]
float64 theta_err
float64 P_b               # plate power [energy/time]
float64 P_b_err
float64 P_b_scaled        # P_b / (M g A0 omega)
float64 P_b_scaled_err
float64 sigma_hat         # zeta omega-hat (paper: 1.5)
float64 sigma_hat_err
float64 sigma_hat_P_b     # 2 P_b c / (M g A0^2 omega^2)
float64 sigma_hat_P_b_err
float64 zeta_bias_correction  # 4 S(omega) / T subtracted from (A0 zeta)^2, relative
float64 drive_omega_hat   # omega c / g
float64 A0_omega_over_c
float64 K_CM_over_E_K
float64 K_CM_over_E_K_err
float64 K_CM_over_E_K_model   # 1 + N m (A0 zeta omega)^2 / (4 E_K)
float64 K_CM_over_E_K_model_err
uint32 replicas              # independent replicas merged in this fit (1: one stream)
