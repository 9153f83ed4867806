# Disk centres and velocities of a 2D scene at one instant; x in [0, width).
Header header             # stamp: simulated time
float64 width             # periodic width L [length]
float64[] x               # [length]
float64[] z               # [length]
float64[] v_x             # [length/time]
float64[] v_z             # [length/time]
