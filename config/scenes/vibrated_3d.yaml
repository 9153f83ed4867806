# 3D spheres on a sinusoidally vibrating plate, periodic in x and y (a 10 x 10 base), unbounded
# in height: N = 1000, r = 0.95, Gamma = 40, omega = 1 (A0 = 40). Units m = d = g = 1; one
# period is 2 pi. Plate restitution is 1: riding the plate (e_w < 1) is modelled in 1D only.
dimension: 3
N: 1000
L_hat: 10
restitution: 0.95
duration: 2.0e4     # averaged simulated time (about 3.2e3 plate periods)
warmup: 2.0e3
seed: 1
boundary:
  type: vibrating_plate
  Gamma: 40
  omega: 1.0
  restitution: 1.0
