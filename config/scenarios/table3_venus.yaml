# Table 3, Venus: the optimum 100-km tether (37.1 kg) of the paper, released at
# the payload's minimum osculating eccentricity. Rigid length (no controller),
# lockstep, 1 s steps.
/**:
  ros__parameters:
    planet: venus
    tether_length_m: 100000.0
    tether_mass_kg: 37.1
    theta0_deg: 95.0
    theta_rate0_deg_s: 0.16
    step_s: 1.0
    mode: lockstep
    controller: false
