# Osculating orbital elements of one point mass about the planet, SI units.
# Frame: planet-centred inertial ("planet_inertial"): x toward the periapsis of the
# centre of mass's approach conic, z along that conic's angular momentum.
float64 semi_major_axis    # m; negative when unbound (hyperbolic), eq (19)
float64 eccentricity       # 1, magnitude of the eccentricity vector, eq (20)
float64 inclination        # rad, from the angular momentum h = r x v (not eq 21)
float64 periapsis_radius   # m
float64 apoapsis_radius    # m; +inf when unbound
float64 specific_energy    # J/kg, eq (18)
geometry_msgs/Vector3 position   # m, planet_inertial
geometry_msgs/Vector3 velocity   # m/s, planet_inertial
