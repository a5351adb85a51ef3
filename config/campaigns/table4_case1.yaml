# Campaign: Table 4 case 1 (Venus, theta0 = 120 deg, 0.16 deg/s, 100 km, 37.1 kg) with the
# optimised commanded-length profile of config/montecarlo/table4_case1_controlled.yaml, flown
# through the node suite (lockstep) by the built-in tether_controller and by an
# outside controller in a process of its own (outside_eq43.py: the same law, written from
# docs/interfaces.md), on the same seeds: the paired difference is the two controllers' alone.
base:
  scenario: ../scenarios/table4_case1.yaml
  length_profile: [1.010279106981811, 1.0190351918487315, 1.0252003989626082, 1.028607285055371,
                   1.026965545974174, 1.0248894305076248, 1.0229585628779236, 0.9999999917943766,
                   1.0, 1.0, 1.0, 1.0, 1.0]
  # 5-s steps (2255 a flyby): the undispersed case captures as at 1 s (e2 0.99486 against
  # 0.99480), and a sample costs a fifth of a 1-s one (a 1-s sample is about 40 s of a shared
  # 2-core machine's wall time). The actuator's white noise is drawn per step: 2 N a 5-s step.
  step_s: 5.0
# config/montecarlo/table4_case1_controlled.yaml's dispersions, each onto the scenario entry of
# the same name and unit, with one difference: the cutter's release time is a delay after the
# monitor's decision (the normal of sigma 10 s truncated at 0: a cutter cannot fire before its
# command; docs/campaigns.md).
dispersions:
  theta0_deg: {dist: normal, sigma: 1.0}
  theta_rate0_deg_s: {dist: normal, sigma: 0.005}
  release_time_s: {dist: normal, sigma: 10.0, mean: 0.0, limits: [0.0, null]}
  tension_bias_n: {dist: normal, sigma: 0.5}
  tension_noise_n: {dist: normal, sigma: 2.0}
  tension_lag_s: {dist: normal, mean: 1.0, sigma: 0.3, limits: [0.0, null]}
  # the release monitor's e2 estimate from navigation (per sample of e2)
  release_e2_noise: {dist: normal, sigma: 1.0e-5}
samples: 200
seed: 1
chunk: 5
controllers:
  - builtin
  - {name: outside, command: ["{python}", outside_eq43.py]}
bags: 2
max_bags: 4
