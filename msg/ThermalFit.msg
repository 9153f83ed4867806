# Thermal-wall scenes only: equipartition ratios and the Bromberg-Livne-Meerson lambda.
Header header
float64 K_CM_over_kT_half
float64 K_CM_over_kT_half_err
float64 K_CM_over_Kz      # K_CM / (m <v_z^2> / 2)
float64 K_CM_over_Kz_err
float64 lambda            # 2D: (sqrt(pi)/2) (N / L-hat) sqrt(1 - r^2); 0 in 1D and 3D
float64 lambda_c          # 1.0656859208 (0 in 1D and 3D)
float64 kcm_rescale       # m c^2 / (4 K_CM): the display spectrum times it compares with mu-hat / D-hat
uint32 replicas           # independent replicas merged in this fit (1: one stream)
