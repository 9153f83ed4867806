# 3D spheres on a thermal wall, periodic in x and y (a 10 x 10 base), unbounded in height:
# N = 1000, r = 0.99, Lambda = k T0/(m g d) = 100. Units m = d = g = 1.
dimension: 3
N: 1000
L_hat: 10
restitution: 0.99
duration: 2.0e4     # averaged simulated time
warmup: 2.0e3
seed: 1
boundary:
  type: thermal_wall
  Lambda: 100
