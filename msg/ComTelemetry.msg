# A batch of consecutive centre-of-mass samples of the sample stream (simulated time).
# Sample k of the batch is at t_first + k * sample_interval and has index first_sample + k;
# index 0 is the end of the warm-up. A consumer proves it lost nothing when each batch's
# first_sample equals the previous first_sample + its length.
Header header             # stamp: simulated time of the last sample in the batch
uint64 first_sample       # stream index of the first sample
float64 t_first           # simulated time of the first sample [time]
float64 sample_interval   # [time]
float64[] Z               # COM height [length]
float64[] V_z             # COM vertical velocity [length/time]
float64[] E_K             # kinetic energy per particle, all components [energy]
