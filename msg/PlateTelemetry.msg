# Plate scenes only: plate phase and cumulative plate work for the samples of the ComTelemetry
# batch with the same first_sample. Thermal-wall and floor scenes publish none.
Header header
uint64 first_sample
float64[] phase           # omega t mod 2 pi [rad]
float64[] work            # plate work sum J v0 since the first sample [energy]
