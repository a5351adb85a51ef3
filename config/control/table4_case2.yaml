# Table 4, case 2: non-spinning capture at Venus, 150 km, theta0 = 180 deg.
planet: venus
tether_length_m: 150000.0
tether_line_density_kg_m: 0.000371
theta0_deg: 180.0
theta_rate0_deg_s: 0.0
nodes: 33
k1: 100.0
k2: 10.0
node_bounds: [0.9, 1.1]
capture_eccentricity: 0.995
optimizer: dual_annealing
seed: 1
max_evaluations: 60000
time_limit_s: 300.0
