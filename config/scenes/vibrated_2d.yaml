# 2D disks on a sinusoidally vibrating plate, periodic in x (L_hat = 10), unbounded in height.
# N = 100, r = 0.99, Gamma = 40, omega = 1 (A0 = 40). Units m = d = g = 1; one period is 2 pi.
# Plate restitution is 1: riding the plate (e_w < 1) is modelled in 1D only.
dimension: 2
N: 100
L_hat: 10
restitution: 0.99
duration: 1.0e5     # averaged simulated time (about 1.6e4 plate periods)
warmup: 2.0e3
seed: 1
boundary:
  type: vibrating_plate
  Gamma: 40
  omega: 1.0
  restitution: 1.0
