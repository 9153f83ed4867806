# A lab-sized bed in SI units: 100 glass beads of d = 1 mm (m = 1.3 mg) as disks in a cell 10 cm
# wide (L_hat = 100, periodic in x), on a shaker at 25 Hz and Gamma = 8 (A0 = 3.2 mm), r = 0.9.
# Lengths in m, masses in kg, times in s: real_time_factor 1 plays it at the bed's own speed
# (its COM oscillates about once a second). Plate restitution is 1: riding the plate (e_w < 1)
# is modelled in 1D only.
dimension: 2
N: 100
L_hat: 100
restitution: 0.9
diameter: 0.001       # [m]
mass: 1.3e-6          # [kg]
gravity: 9.81         # [m/s^2]
duration: 600         # averaged time [s]
warmup: 60            # [s]
seed: 1
boundary:
  type: vibrating_plate
  Gamma: 8
  omega: 157.07963267948966   # 2 pi x 25 Hz [rad/s]
  restitution: 1.0
