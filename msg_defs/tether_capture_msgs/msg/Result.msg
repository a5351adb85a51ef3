# Mirrored from ros-simulation/simulation_interfaces (Apache-2.0, https://github.com/ros-simulation/simulation_interfaces),
# the ROS simulation community's standard simulator-control interfaces (Gazebo implements them).
# Same name and fields, so that a client written against simulation_interfaces only changes the
# package name; that package is not on the registries this project installs from.
# Comments are ours and say what tether_dynamics does (ros/sim_control/, docs/interfaces.md).

# Outcome of a simulation-control call. Calls define their own extra codes above 100.
uint8 RESULT_FEATURE_UNSUPPORTED   = 0    # not supported here (see GetSimulatorFeatures)
uint8 RESULT_OK                    = 1
uint8 RESULT_NOT_FOUND             = 2    # the named thing (a scenario file) does not exist
uint8 RESULT_INCORRECT_STATE       = 3    # not allowed in the current SimulationState
uint8 RESULT_OPERATION_FAILED      = 4    # supported and well formed, but it failed: see error_message

uint8 result                              # one of RESULT_* (or a call's own code above 100)
string error_message                      # why, when result is not RESULT_OK
