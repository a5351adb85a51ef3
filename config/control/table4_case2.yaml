# Table 4, case 2: non-spinning capture at Venus, 150 km, theta0 = 180 deg.
planet: venus
tether_length_m: 150000.0
tether_line_density_kg_m: 0.000371
theta0_deg: 180.0
theta_rate0_deg_s: 0.0
nodes: 33
k1: 100.0
k2: 10.0
# The paper bounds no node. A box of [0.9, 1.1] would be active in both variants:
# uncapped the nodes sat at 1.1 (J = 13.0 m/s; 5.7 m/s without it), capped at 157.7 km at 0.9
# (32.28 m/s; 30.02 without it). This box is not reached by either optimum.
node_bounds: [0.6, 1.3]
capture_eccentricity: 0.995
optimizer: dual_annealing
seed: 1
max_evaluations: 60000
time_limit_s: 300.0
