# The tether is cut: published once (transient-local) by the release node.
std_msgs/Header header         # stamp: simulation time of the release
uint64 step                    # the TetherState step at which the tether is cut
float64 time_from_periapsis    # s
float64 true_anomaly           # rad, of the centre of mass
float64 tension_cm             # N, eq (29) at release
float64 control_tension        # N
string reason                  # "minimum_eccentricity", "first_crossing", "true_anomaly"
float64 payload_eccentricity   # 1, at release
OrbitalElements payload        # m2's orbit after release
OrbitalElements main_spacecraft  # m1's orbit after release
TetherState state              # the full state at release
