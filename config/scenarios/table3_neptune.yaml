# Table 3, Neptune: the optimum 100-km tether (40.9 kg) of the paper, released at
# the payload's minimum osculating eccentricity. Rigid length (no controller),
# lockstep, 1 s steps.
/**:
  ros__parameters:
    planet: neptune
    tether_length_m: 100000.0
    tether_mass_kg: 40.9
    theta0_deg: 190.0
    theta_rate0_deg_s: 0.21
    step_s: 1.0
    mode: lockstep
    controller: false
