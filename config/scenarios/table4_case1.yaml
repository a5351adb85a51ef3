# Table 4, case 1: spinning capture at Venus, initial conditions perturbed from the
# optimum (theta0 = 120 deg instead of 95 deg). 100 km, 0.371 kg/km (37.1 kg).
# Tension-controlled length, eq (43) with k1 = 100, k2 = 10. The commanded length
# is the nominal one here: without an optimised profile there is no capture
# (min e2 about 1.006). `tether-capture optimize-control` writes the profile.
/**:
  ros__parameters:
    planet: venus
    tether_length_m: 100000.0
    tether_mass_kg: 37.1
    theta0_deg: 120.0
    theta_rate0_deg_s: 0.16
    step_s: 1.0
    mode: lockstep
    controller: true
    k1: 100.0
    k2: 10.0
    length_profile: [1.0]
