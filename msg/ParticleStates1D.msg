# Rod centres and velocities of a 1D column at one instant (no x in 1D).
Header header             # stamp: simulated time
float64[] z               # [length]
float64[] v_z             # [length/time]
