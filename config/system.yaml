# Table 1 of the paper: common system parameters (SI units).
main_spacecraft_mass_kg: 8000.0
payload_mass_kg: 800.0
tether_length_m: 100000.0
tether_strength_pa: 4.0e9        # ultimate tensile strength sigma_ut
tether_density_kg_m3: 970.0      # rho
safety_factor: 1.5               # F
# Eq (37): specific impulse of the chemical alternative and standard gravity.
specific_impulse_s: 300.0
standard_gravity_m_s2: 9.81
# Table 1: initial true anomaly f0 = 30 deg - acos(-1/e), i.e. 30 deg inside the
# incoming asymptote; the flyby runs from f0 to -f0.
asymptote_margin_deg: 30.0
