# Commanded tether length for the tension law of eq (43), SI units.
std_msgs/Header header         # stamp: simulation time it was computed at
uint64 step                    # the TetherState step it answers
float64 length                 # m, commanded length l_c (> 0)
