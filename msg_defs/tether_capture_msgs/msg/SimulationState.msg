# Mirrored from ros-simulation/simulation_interfaces (Apache-2.0, https://github.com/ros-simulation/simulation_interfaces),
# the ROS simulation community's standard simulator-control interfaces (Gazebo implements them).
# Same name and fields, so that a client written against simulation_interfaces only changes the
# package name; that package is not on the registries this project installs from.
# Comments are ours and say what tether_dynamics does (ros/sim_control/, docs/interfaces.md).

uint8 STATE_STOPPED          = 0   # at the scenario's initial state, no step taken (LoadWorld leaves it here)
uint8 STATE_PLAYING          = 1   # stepping: lockstep as fast as the participants answer, free run at real_time_factor
uint8 STATE_PAUSED           = 2   # holding the current step (sim time stands still); StepSimulation advances it
uint8 STATE_QUITTING         = 3   # ending the run: tether_dynamics publishes a last state and exits
uint8 STATE_NO_WORLD         = 4   # (not used by tether_dynamics: a scenario is always loaded)
uint8 STATE_LOADING_WORLD    = 5   # (not used by tether_dynamics: LoadWorld completes within the call)

uint8 state
