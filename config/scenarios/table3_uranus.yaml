# Table 3, Uranus: the optimum 100-km tether (95.5 kg) of the paper, released at
# the payload's minimum osculating eccentricity. Rigid length (no controller),
# lockstep, 1 s steps.
/**:
  ros__parameters:
    planet: uranus
    tether_length_m: 100000.0
    tether_mass_kg: 95.5
    theta0_deg: 225.0
    theta_rate0_deg_s: 0.33
    step_s: 1.0
    mode: lockstep
    controller: false
