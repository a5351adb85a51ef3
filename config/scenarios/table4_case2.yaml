# Table 4, case 2: non-spinning capture at Venus. 150 km, 0.371 kg/km (55.65 kg),
# theta0 = 180 deg, no initial rate. Tension-controlled length, eq (43) with
# k1 = 100, k2 = 10; nominal commanded length until an optimised profile is written.
/**:
  ros__parameters:
    planet: venus
    tether_length_m: 150000.0
    tether_mass_kg: 55.65
    theta0_deg: 180.0
    theta_rate0_deg_s: 0.0
    step_s: 1.0
    mode: lockstep
    controller: true
    k1: 100.0
    k2: 10.0
    length_profile: [1.0]
