# Strongly inelastic rods on a plate: they collapse at t = 408 (flagged), well before the end.
dimension: 1
N: 100
restitution: 0.8
duration: 5000
warmup: 10
seed: 1
boundary: {type: vibrating_plate, Gamma: 160, omega: 1}
