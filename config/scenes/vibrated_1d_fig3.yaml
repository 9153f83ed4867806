# Paper Fig. 3: 1D column of N = 100 rods, r = 0.99, on a plate with Gamma = 160.
# Units: m = d = g = 1 and omega = 1, so A0 = Gamma g / omega^2 = 160 and one period is 2 pi.
dimension: 1
N: 100
restitution: 0.99
duration: 2.0e6      # averaged simulated time (about 3.2e5 plate periods)
warmup: 2.0e4
seed: 1
boundary:
  type: vibrating_plate
  Gamma: 160
  omega: 1.0
  restitution: 1.0   # e_w: the paper does not state it
