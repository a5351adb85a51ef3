# Table 2 of the paper: arrival conditions for a Hohmann transfer from a 200-km LEO.
# SI units: gravitational parameter mu in m^3/s^2, hyperbolic excess speed in m/s,
# periapsis radius in m.
#
# Heliocentric data (not in the paper; used for the Hill radius a_p (m_p / 3 M_sun)^(1/3),
# the stable-capture criterion and the Sun-planet restricted three-body check):
#   semi_major_axis_m  heliocentric semi-major axis, from NASA GSFC Planetary Fact Sheets
#                      (D. R. Williams, nssdc.gsfc.nasa.gov/planetary/factsheet/, "Semimajor
#                      axis (10^6 km)"), which agree with the IAU/JPL mean elements
#                      (Standish & Williams, J2000) to the digits given.
#   mass_kg            planet mass (planet alone, no satellites), same fact sheets
#                      ("Mass (10^24 kg)"); consistent with the IAU 2015 nominal GM values.
#   radius_m           volumetric mean radius, same fact sheets: no periapsis may lie inside it,
#                      and the three-body propagation flags an impact below it.
#   atmosphere_margin_m  height above radius_m that no part of the tether, no end mass and no
#                      payload orbit may go below (core/capture.py's validity; the reasons for
#                      each value: docs/beyond_the_paper.md, "What captured means").
planets:
  venus:   {mu_m3_s2: 3.25e14, v_inf_m_s: 2710.0, periapsis_radius_m: 6.550e6,
            semi_major_axis_m: 1.0821e11, mass_kg: 4.8673e24, radius_m: 6.0518e6,
            atmosphere_margin_m: 1.5e5}
  earth:   {mu_m3_s2: 3.99e14, v_inf_m_s: 2970.0, periapsis_radius_m: 6.878e6,
            semi_major_axis_m: 1.49598e11, mass_kg: 5.9722e24, radius_m: 6.3710e6,
            atmosphere_margin_m: 2.0e5}
  mars:    {mu_m3_s2: 4.28e13, v_inf_m_s: 2650.0, periapsis_radius_m: 3.898e6,
            semi_major_axis_m: 2.27956e11, mass_kg: 6.4169e23, radius_m: 3.3895e6,
            atmosphere_margin_m: 1.5e5}
  jupiter: {mu_m3_s2: 1.27e17, v_inf_m_s: 5640.0, periapsis_radius_m: 7.2300e7,
            semi_major_axis_m: 7.78479e11, mass_kg: 1.89813e27, radius_m: 6.9911e7,
            atmosphere_margin_m: 1.5e6}
  saturn:  {mu_m3_s2: 3.79e16, v_inf_m_s: 5440.0, periapsis_radius_m: 6.1300e7,
            semi_major_axis_m: 1.432041e12, mass_kg: 5.6832e26, radius_m: 5.8232e7,
            atmosphere_margin_m: 1.5e6}
  uranus:  {mu_m3_s2: 5.80e15, v_inf_m_s: 4660.0, periapsis_radius_m: 2.7400e7,
            semi_major_axis_m: 2.867043e12, mass_kg: 8.6811e25, radius_m: 2.5362e7,
            atmosphere_margin_m: 1.0e6}
  neptune: {mu_m3_s2: 6.85e15, v_inf_m_s: 4050.0, periapsis_radius_m: 2.6000e7,
            semi_major_axis_m: 4.514953e12, mass_kg: 1.02409e26, radius_m: 2.4622e7,
            atmosphere_margin_m: 1.0e6}
# The Sun: mass from the NASA Sun Fact Sheet (1,988,500 x 10^24 kg), i.e. the IAU 2015
# nominal solar GM 1.3271244e20 m^3/s^2 divided by G = 6.6743e-11 (CODATA 2018).
sun:
  mass_kg: 1.9885e30
  gravitational_constant_m3_kg_s2: 6.6743e-11
