# Table 4, case 1: spinning capture at Venus from perturbed initial conditions
# (theta0 = 120 deg, 0.16 deg/s; uncontrolled min e2 about 1.006).
planet: venus
tether_length_m: 100000.0
tether_line_density_kg_m: 0.000371
theta0_deg: 120.0
theta_rate0_deg_s: 0.16
nodes: 13
k1: 100.0
k2: 10.0
node_bounds: [0.9, 1.1]
capture_eccentricity: 0.995
optimizer: dual_annealing
seed: 1
max_evaluations: 20000
time_limit_s: 60.0
