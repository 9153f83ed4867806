# 1D elastic rods on a thermal wall: exact equilibrium (docs/physics.md §4.1).
# <Z> = l + N d / 2 = 6, Var Z = l^2 / N = 0.1, K_CM = E_K = k T0 / 2 = 0.5, pair flux 45.
dimension: 1
N: 10
restitution: 1.0
duration: 2.0e5
warmup: 1.0e3
seed: 1
boundary:
  type: thermal_wall
  temperature: 1.0    # k_B T0 [m g d]
