# 2D scenes only: the horizontal part of E_K for the samples of the ComTelemetry batch with the
# same first_sample (E_K_z = E_K - E_K_x). 1D scenes have no x and publish none.
Header header
uint64 first_sample
float64[] E_K_x           # horizontal kinetic energy per particle [energy]
