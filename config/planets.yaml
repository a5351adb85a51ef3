# Table 2 of the paper: arrival conditions for a Hohmann transfer from a 200-km LEO.
# SI units: gravitational parameter mu in m^3/s^2, hyperbolic excess speed in m/s,
# periapsis radius in m.
planets:
  venus:   {mu_m3_s2: 3.25e14, v_inf_m_s: 2710.0, periapsis_radius_m: 6.550e6}
  earth:   {mu_m3_s2: 3.99e14, v_inf_m_s: 2970.0, periapsis_radius_m: 6.878e6}
  mars:    {mu_m3_s2: 4.28e13, v_inf_m_s: 2650.0, periapsis_radius_m: 3.898e6}
  jupiter: {mu_m3_s2: 1.27e17, v_inf_m_s: 5640.0, periapsis_radius_m: 7.2300e7}
  saturn:  {mu_m3_s2: 3.79e16, v_inf_m_s: 5440.0, periapsis_radius_m: 6.1300e7}
  uranus:  {mu_m3_s2: 5.80e15, v_inf_m_s: 4660.0, periapsis_radius_m: 2.7400e7}
  neptune: {mu_m3_s2: 6.85e15, v_inf_m_s: 4050.0, periapsis_radius_m: 2.6000e7}
