# Table 3, Saturn: the optimum 100-km tether (67.2 kg) of the paper, released at
# the payload's minimum osculating eccentricity. Rigid length (no controller),
# lockstep, 1 s steps.
/**:
  ros__parameters:
    planet: saturn
    tether_length_m: 100000.0
    tether_mass_kg: 67.2
    theta0_deg: 25.0
    theta_rate0_deg_s: 0.28
    step_s: 1.0
    mode: lockstep
    controller: false
