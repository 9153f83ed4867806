# Plate scenes only: decimated plate scalars for rqt_plot.
Header header
float64 phase             # omega t mod 2 pi [rad]
float64 work              # cumulative plate work since the first sample [energy]
float64 power             # work / streamed time: the running P_b [energy/time]
