"""Core states <-> messages. No physics here: only unit-free copying."""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from builtin_interfaces.msg import Time
from tether_capture_msgs.msg import OrbitalElements, TetherState

if TYPE_CHECKING:   # annotations only: the stepper's module loads numba, which a release monitor does not need
    from ..core.stepper import BodyState, StepState

FRAME_ID = "planet_inertial"


def stamp(sim_time: float) -> Time:
    ns = int(round(sim_time * 1e9))
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def stamp_seconds(t: Time) -> float:
    return t.sec + t.nanosec * 1e-9


def elements_msg(b: BodyState, m: OrbitalElements | None = None) -> OrbitalElements:
    m = OrbitalElements() if m is None else m
    m.semi_major_axis = b.semi_major_axis
    m.eccentricity = b.eccentricity
    m.inclination = b.inclination
    m.periapsis_radius = b.periapsis_radius
    m.apoapsis_radius = b.apoapsis_radius
    m.specific_energy = b.specific_energy
    m.position.x, m.position.y, m.position.z = b.position
    m.velocity.x, m.velocity.y, m.velocity.z = b.velocity
    return m


def state_msg(s: StepState, m: TetherState | None = None) -> TetherState:
    """The message of a state; refills ``m`` when given (cheaper than a new one)."""
    m = TetherState() if m is None else m
    m.header.stamp = stamp(s.sim_time)
    m.header.frame_id = FRAME_ID
    m.step = s.step
    m.true_anomaly = s.true_anomaly
    m.time_from_periapsis = s.time_from_periapsis
    m.radius = s.radius
    m.radial_rate = s.radial_rate
    m.true_anomaly_rate = s.true_anomaly_rate
    m.theta = s.theta
    m.theta_rate = s.theta_rate
    m.phi = s.phi
    m.phi_rate = s.phi_rate
    m.length = s.length
    m.length_rate = s.length_rate
    m.nominal_length = s.nominal_length
    m.control_tension = s.control_tension
    m.tension_cm = s.tension_cm
    m.zero_acceleration_tension = s.zero_acceleration_tension
    m.tension_per_unit_u = s.tension_per_unit_u
    elements_msg(s.payload, m.payload)
    elements_msg(s.main_spacecraft, m.main_spacecraft)
    m.released = s.released
    m.length_mode = TetherState.LENGTH_MODE_TENSION if s.tension_controlled else TetherState.LENGTH_MODE_RIGID
    m.fault = s.fault
    m.stale_commands = s.stale_commands
    m.rejected_commands = s.rejected_commands
    m.finished = s.finished
    return m


def nondimensional_state(m: TetherState) -> np.ndarray:
    """(theta, theta', phi, phi', lambda, lambda') from a published state: ' is d/df."""
    fd = m.true_anomaly_rate
    L = m.nominal_length
    return np.array([m.theta, m.theta_rate / fd, m.phi, m.phi_rate / fd, m.length / L, m.length_rate / (L * fd)])
