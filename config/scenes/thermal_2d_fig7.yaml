# Paper Fig. 7 geometry: 2D disks on a thermal wall, Lambda = 1000, L_hat = 10, large
# inelasticity (N = 500, r = 0.99, lambda = 6.2 > lambda_c: a dense cluster floats above a hot
# dilute layer). Units m = d = g = 1.
dimension: 2
N: 500
L_hat: 10
restitution: 0.99
duration: 2.0e3     # averaged simulated time (c/g ~ 10)
warmup: 5.0e2
seed: 1
boundary:
  type: thermal_wall
  Lambda: 1000
