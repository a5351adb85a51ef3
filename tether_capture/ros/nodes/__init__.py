"""The suite's nodes, one per file (tether_dynamics, tether_controller, length_profile,
release_monitor, bag_recorder; the playback nodes and the live view's markers). Each is a thin
shell on the core and on the transport below it (ros/qos.py, wire.py, guards.py, raw_tap.py,
parameters.py, executable.py); ros/bringup.py composes them into a suite in one process."""
