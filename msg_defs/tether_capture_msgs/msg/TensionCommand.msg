# Tension to apply at the deployer, held constant over the next integration step.
std_msgs/Header header         # stamp: simulation time of the state it answers
uint64 step                    # the TetherState step it answers; step k+1 integrates with it
float64 tension                # N, > 0 (a slack tether is a fault)
bool saturated                 # the law asked for more or less than the clamp allowed
float64 unsaturated_tension    # N, what the law asked for before clamping
