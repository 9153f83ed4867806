# The elastic hard-sphere fluid: N = 4000 spheres in a periodic cube (19.11 d a side) at packing
# fraction 0.3, no gravity and no bottom, kT = 1 (units m = d = 1). simulate reports its pressure
# P / (n kT) and collision rate against Carnahan-Starling, Kolafa and Enskog (docs/physics.md
# section 4.6); it has no centre of mass, so no stream, bag or Langevin analysis.
dimension: 3
N: 4000
L_hat: 19.11
restitution: 1
duration: 200       # averaged simulated time, ~4e6 collisions (a few wall seconds)
warmup: 20          # the FCC start melts in ~20 collisions a sphere
seed: 1
initial_temperature: 1
boundary:
  type: periodic_box
  packing_fraction: 0.3
