"""Simulation control of tether_dynamics, and free-run deadline accounting.

The services and the action are those of ros-simulation/simulation_interfaces (mirrored in
tether_capture_msgs, same names and fields), under the dynamics node's name:
``<node>/step_simulation``, ``<node>/simulate_steps`` (action), ``<node>/reset_simulation``,
``<node>/get_simulation_state``, ``<node>/set_simulation_state``,
``<node>/get_simulator_features``, ``<node>/load_world``. docs/interfaces.md says what each does.

How it is built. rclpy's EventsExecutor, which runs the suite, calls a service callback once
and sends what it returns: it cannot wait for steps that need other nodes' answers (coroutine
callbacks and guard conditions are not supported by it, and a timer reset from another thread
blocks while it spins). So the endpoints live on helper nodes spun in threads of their own (the
services on an EventsExecutor, one call at a time; the action on a MultiThreadedExecutor, which
takes a cancel while a goal runs); a call there becomes a request in a queue and a message on
the dynamics node's hidden ``<node>/_sim_control_wake`` topic, whose callback takes the request
up in the dynamics node's thread at once (no polling), while the caller's thread waits for the
answer. Everything that changes the run happens in the dynamics node's thread. The helper nodes
take no command-line arguments (``use_global_arguments=False``) and serve no parameters: a
``-r __node:=NAME`` renames the dynamics node alone, the helpers are ``NAME_sim_control`` and
``NAME_sim_control_action`` beside it.

``FreeRunMeter`` is the free run's schedule and its account: step n after an anchor (the start,
a resume, a reset) is due at anchor + n * step_s / real_time_factor, whenever the steps before
it ran, so a suite that fell behind runs its late steps back to back until it is on time again.
It measures how late each step starts, how many are late (more than ``LATE_FRACTION`` of a
period), how many missed their deadline (started a whole period or more after it was due), how
many were caught up, and the real-time factor achieved. It goes out on /diagnostics
(diagnostic_msgs/DiagnosticArray, about once a second and at the end) and into the run's JSON.

The package: ``services`` (the table: states, features, reset scopes, the services, results),
``endpoints`` (the helper node and its thread), ``control`` (``SimControl``, the dynamics node's
side), ``free_run`` (``FreeRunMeter``).
"""
from .control import SimControl
from .free_run import FreeRunMeter
from .services import SERVICES

__all__ = ["SERVICES", "FreeRunMeter", "SimControl"]
