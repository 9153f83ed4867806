# Paper Fig. 6 geometry: 2D disks on a thermal wall, Lambda = k T0/(m g d) = 1000, L_hat = 10,
# nearly elastic (N = 200, r = 0.999, lambda = 0.79 < lambda_c). Units m = d = g = 1.
dimension: 2
N: 200
L_hat: 10
restitution: 0.999
duration: 2.0e4     # averaged simulated time (c/g ~ 40: about 500 c/g)
warmup: 2.0e3
seed: 1
boundary:
  type: thermal_wall
  Lambda: 1000
