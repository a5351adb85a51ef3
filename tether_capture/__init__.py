"""tether_capture: tethered planetary capture, a physics core and a ROS 2 node suite."""
__version__ = "0.1.0"
