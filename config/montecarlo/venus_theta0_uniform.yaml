# Monte Carlo with a known answer: the Venus optimum's rate (0.16 deg/s) with theta0
# uniform over a full turn and nothing else dispersed. The captured fraction (e2 < 1)
# is the width of Fig. 12a's capture window divided by 360 deg (50 .. 108 deg, 16 %);
# the design margin fraction (e2 < 0.995) that of the 0.995 window (56.5 .. 97 deg, 11 %).
base:
  planet: venus
  theta0_deg: 95.0
  theta_rate0_deg_s: 0.16
dispersions:
  theta0_deg: {dist: uniform, range: [0.0, 360.0]}
samples: 10000
# A 95 % interval misses the true value for about 1 seed in 20 (seeds 1 and 2026 do; 7 does
# not): test_montecarlo runs this file for the per-sample verdicts and checks the interval's
# coverage over 400 seeds, not on this one.
seed: 7
scale_study: {samples: 0}
