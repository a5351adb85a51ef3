# Campaign: Table 4 case 1 (Venus, theta0 = 120 deg, 0.16 deg/s, 100 km, 37.1 kg) with the
# optimised commanded-length profile of config/montecarlo/table4_case1_controlled.yaml, flown
# through the node suite (lockstep, 1-s steps) by the built-in tether_controller and by an
# outside controller in a process of its own (outside_eq43.py: the same law, written from
# docs/interfaces.md), on the same seeds: the paired difference is the two controllers' alone.
base:
  scenario: ../scenarios/table4_case1.yaml
  length_profile: [1.010279106981811, 1.0190351918487315, 1.0252003989626082, 1.028607285055371,
                   1.026965545974174, 1.0248894305076248, 1.0229585628779236, 0.9999999917943766,
                   1.0, 1.0, 1.0, 1.0, 1.0]
dispersions:
  # the Monte Carlo file's tether state at the start of the flyby
  theta0_deg: {dist: normal, sigma: 1.0}
  theta_rate0_deg_s: {dist: normal, sigma: 0.005}
samples: 200
seed: 1
chunk: 5
controllers:
  - builtin
  - {name: outside, command: ["{python}", outside_eq43.py]}
bags: 2
