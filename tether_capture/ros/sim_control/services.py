"""The simulation-control table: the states, the features offered, the reset scopes, the
services and the action under the dynamics node's name (those of
ros-simulation/simulation_interfaces, mirrored in tether_capture_msgs), and their results."""
from __future__ import annotations

from .. import environment  # noqa: F401  (before rclpy)
from tether_capture_msgs.msg import Result, SimulationState, SimulatorFeatures
from tether_capture_msgs.srv import (GetSimulationState, GetSimulatorFeatures, LoadWorld, ResetSimulation,
                                     SetSimulationState, StepSimulation)

STOPPED, PLAYING, PAUSED, QUITTING = (SimulationState.STATE_STOPPED, SimulationState.STATE_PLAYING,
                                      SimulationState.STATE_PAUSED, SimulationState.STATE_QUITTING)
START_STATES = {"playing": PLAYING, "paused": PAUSED, "stopped": STOPPED}
STATE_NAMES = {STOPPED: "STOPPED", PLAYING: "PLAYING", PAUSED: "PAUSED", QUITTING: "QUITTING"}
# SIMULATION_RESET_TIME and _STATE are not offered: time and state reset together (RESET_SCOPES)
FEATURES = (SimulatorFeatures.SIMULATION_RESET, SimulatorFeatures.SIMULATION_STATE_GETTING,
            SimulatorFeatures.SIMULATION_STATE_SETTING, SimulatorFeatures.SIMULATION_STATE_PAUSE,
            SimulatorFeatures.STEP_SIMULATION_SINGLE, SimulatorFeatures.STEP_SIMULATION_MULTIPLE,
            SimulatorFeatures.STEP_SIMULATION_ACTION, SimulatorFeatures.WORLD_LOADING,
            SimulatorFeatures.WORLD_RESOURCE_STRING)
# ResetSimulation: time and state go back together (the flyby's state is defined at its time:
# a state of step k at the time of step 0, or the reverse, is no state of this scenario); there
# is nothing spawned to remove
RESET_SCOPES = (ResetSimulation.Request.SCOPE_DEFAULT, ResetSimulation.Request.SCOPE_ALL,
                ResetSimulation.Request.SCOPE_TIME | ResetSimulation.Request.SCOPE_STATE)

# the services, under the dynamics node's name (the action: simulate_steps)
SERVICES = (("step_simulation", StepSimulation), ("reset_simulation", ResetSimulation),
            ("get_simulation_state", GetSimulationState), ("set_simulation_state", SetSimulationState),
            ("get_simulator_features", GetSimulatorFeatures), ("load_world", LoadWorld))

WAKE_TOPIC = "_sim_control_wake"   # under the dynamics node's name; hidden (a leading underscore)
WAKE_NOW_NS = 1000       # a deferred request check runs after the executor's current callback
DIAGNOSTICS_S = 1.0      # free run: /diagnostics period (wall time)
FINISH_GRACE_S = 0.3     # QUITTING, LoadWorld: time for the response to leave before the run ends


def result_of(code: int = Result.RESULT_OK, message: str = "") -> Result:
    r = Result()
    r.result = code
    r.error_message = message
    return r



def not_stopped(state: int) -> Result:
    """LoadWorld refused: the simulation is not STOPPED."""
    return result_of(Result.RESULT_INCORRECT_STATE, f"LoadWorld needs STOPPED (the simulation is "
                     f"{STATE_NAMES.get(state)}): SetSimulationState to STATE_STOPPED first")
