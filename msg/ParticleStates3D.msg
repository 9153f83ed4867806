# Sphere centres and velocities of a 3D scene at one instant; x in [0, width), y in [0, depth).
Header header             # stamp: simulated time
float64 width             # periodic width L_x [length]
float64 depth             # periodic depth L_y [length]
float64[] x               # [length]
float64[] y               # [length]
float64[] z               # [length]
float64[] v_x             # [length/time]
float64[] v_y             # [length/time]
float64[] v_z             # [length/time]
