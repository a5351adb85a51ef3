# Mirrored from ros-simulation/simulation_interfaces (Apache-2.0, https://github.com/ros-simulation/simulation_interfaces),
# the ROS simulation community's standard simulator-control interfaces (Gazebo implements them).
# Same name and fields, so that a client written against simulation_interfaces only changes the
# package name; that package is not on the registries this project installs from.
# Comments are ours and say what tether_dynamics does (ros/sim_control/, docs/interfaces.md).

string uri                # here: a scenario file (a params file, docs/scenarios.md), a path or file:// URI
string resource_string    # the scenario's YAML text itself; used when uri is empty
