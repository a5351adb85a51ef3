"""The lockstep protocol without ROS: when step k+1 may be integrated, and on which tension.

State k is answered when it has its tension command (if the length is tension-controlled and
the tether not yet cut; a command that states its length must match a length command seen for
step k) and an acknowledgement from every participant; a release event answers for the
participants that publish it. ``Lockstep`` keeps these answers for the stepper's current step,
refuses stale, duplicate and future ones (``stepper.reject``), counts what the run's JSON
reports (saturated, unanswered and wrong-length steps) and tells the owner when the step may
go: ``tension()`` is the tension to integrate on, or ``NOT_YET``. In free run the latest valid
command is held instead (``hold``) and a step that finds its command missing is stale.

The owner supplies the transport and the clock: tether_dynamics (ros/nodes/dynamics.py) feeds
it the messages of its topics and asks it from its timers; the in-core runner (incore.py) feeds
it the release monitor's and the tension law's answers directly. Both integrate the same steps.
"""
from __future__ import annotations

from .core.stepper import FlybyStepper, StepState

MAX_LENGTHS_KEPT = 1000       # length commands remembered for the length check (a flood cannot grow it)
NOT_YET = object()            # tension(): step k is not answered yet


def length_steps_of_tick(k: int, last_step: int) -> tuple:
    """The steps whose LengthCommand a length publisher sends when it sees the /clock tick of
    step ``k`` (``last_step``: the run's last): one step ahead, steps 0 and 1 at tick 0, then
    k+1, none beyond the last. The commanded length is a function of the time line alone, so the
    command for step k+1 can go out while step k is being answered: the controller then holds it
    when state k+1 arrives, and a controlled step waits for two crossings between processes (the
    state, the tension) instead of three (the clock, the length, the tension)."""
    first = k if k == 0 else k + 1
    return tuple(range(first, min(k + 1, last_step) + 1))


class Lockstep:
    """The answers to the stepper's current step. ``participants``: the names whose
    acknowledgement every step needs (fully qualified node names for the suite);
    ``lockstep`` False: free run (the latest command is held, nothing is waited for);
    ``max_stale_steps``: unanswered steps in a row that the watchdog lets through;
    ``warn(text)``: where a refused command is said (the node's logger)."""

    def __init__(self, stepper: FlybyStepper, participants=(), *, lockstep: bool = True,
                 max_stale_steps: int = 0, warn=None):
        self.participants = frozenset(participants)
        self.lockstep = lockstep
        self.max_stale_steps = max_stale_steps
        self.warn = warn if warn is not None else (lambda _text: None)
        self.restart(stepper)

    def restart(self, stepper: FlybyStepper):
        """A new run (the start, a ResetSimulation) on ``stepper``: nothing answered, nothing counted."""
        self.stepper = stepper
        self.release_state: StepState | None = None
        self.acks: set = set()
        self.command = None                # lockstep: this step's command, (tension, saturated, length)
        self.latest = None                 # free run: the latest valid command, (step, tension, saturated)
        self.lengths: dict = {}            # step -> set of commanded lengths seen for it
        self.consecutive_stale = 0
        self.saturated_steps = 0           # steps integrated with a command flagged saturated
        self.unanswered_steps = 0          # steps the watchdog integrated without every answer
        self.wrong_length_commands = 0     # tensions refused: computed from another step's length command
        self.dropped = False               # the sensor model lost this step's measurement (core/sensor.py)

    @property
    def expects_tension(self) -> bool:
        return self.stepper.expects_tension

    # --- answers --------------------------------------------------------------------------------
    def offer_tension(self, step: int, tension: float, saturated: bool = False, length: float = 0.0) -> bool:
        """A tension command for ``step`` (its value already checked, FlybyStepper.check_tension),
        computed from the commanded ``length`` (0: not stated). True: kept (the step may go now)."""
        k = self.stepper.k
        if self.lockstep:
            if step != k or self.command is not None:
                self.stepper.reject()       # stale, duplicate or from the future
                return False
            self.command = (tension, saturated, length)
            return True
        if step > k or (self.latest is not None and step <= self.latest[0]):
            self.stepper.reject()
            return False
        if self._length_mismatch(step, length) is True:
            return False
        self.latest = (step, tension, saturated)
        return True

    def offer_length(self, step: int, length: float) -> bool:
        """A length command for ``step``; True when it may complete the current step's answers."""
        if step < self.stepper.k or len(self.lengths) >= MAX_LENGTHS_KEPT:
            return False
        self.lengths.setdefault(step, set()).add(length)
        return self.lockstep and self.command is not None and step == self.stepper.k

    def offer_ack(self, who: str, step: int) -> bool:
        """``who``'s acknowledgement of ``step``; True when it counts (a participant, this step)."""
        if step == self.stepper.k and who in self.participants:
            self.acks.add(who)
            return True
        return False

    def offer_release(self, step: int, publishers=()) -> bool:
        """The release event for ``step``: the tether is cut before the next step, and the event
        answers for the participants among its ``publishers``. False: refused (another step)."""
        if self.lockstep and step != self.stepper.k:
            self.stepper.reject()
            return False
        # the cutter: now, later (a delay) or never (a failure), core/faults.py
        self.release_state = self.stepper.faults.request_release(self.stepper)
        self.acks |= self.participants & set(publishers)
        return True

    def _length_mismatch(self, step: int, length: float):
        """True: the command states a length no length command for its step had (refused and
        counted); None: not known yet (lockstep waits for the length command); False: fine or not stated."""
        if length == 0.0:
            return False
        seen = self.lengths.get(step)
        if seen is None:
            return None if self.lockstep else False
        if length in seen:
            return False
        self.wrong_length_commands += 1
        self.stepper.reject()
        self.warn(f"tension for step {step} was computed from length {length!r} m, but the "
                  f"length command for step {step} is {sorted(seen)!r} m: refused")
        return True

    # --- when the step goes ------------------------------------------------------------------
    def tension(self):
        """Lockstep: the tension to integrate the next step on (None: no tension command), once
        the current step is answered; ``NOT_YET`` before."""
        if self.expects_tension and not self.dropped:
            if self.command is None:
                return NOT_YET
            mismatch = self._length_mismatch(self.stepper.k, self.command[2])
            if mismatch is None:
                return NOT_YET           # its length command has not arrived yet
            if mismatch:
                self.command = None      # refused: another answer, or the watchdog
                return NOT_YET
        if not self.participants <= self.acks:
            return NOT_YET
        return self.command[0] if self.expects_tension and not self.dropped else None

    def drop_measurement(self):
        """The controller never saw the current state (its measurement was lost): the step goes on
        the tension held from the step before once the participants have answered."""
        self.dropped = True

    def answered(self) -> bool:
        """Free run: the current state has its tension command (if one is expected) and every ack."""
        if self.expects_tension and not self.dropped and (self.latest is None or self.latest[0] < self.stepper.k):
            return False
        return self.participants <= self.acks

    def advance(self, tension, answered: bool = True) -> StepState:
        """Integrate the next step on ``tension``; the answers start over for it."""
        command = self.command
        if answered:
            self.consecutive_stale = 0
            if command is not None and command[1] and self.lockstep and self.expects_tension:
                self.saturated_steps += 1
        self.acks.clear()
        self.command = None
        self.dropped = False
        if self.lengths:
            self.lengths = {k: v for k, v in self.lengths.items() if k > self.stepper.k}
        faults = self.stepper.faults
        faults.before_step(self.stepper)      # a delayed cut due, the faults that fire (core/faults.py)
        state = self.stepper.advance(tension)
        if self.release_state is None:
            self.release_state = faults.cut_state
        return state

    def stale(self) -> bool:
        """A step goes without every answer: counted; True when that is more than
        ``max_stale_steps`` in a row (the watchdog then ends the run instead)."""
        if self.consecutive_stale >= self.max_stale_steps:
            return True
        self.consecutive_stale += 1
        self.unanswered_steps += 1
        return False

    def held_tension(self):
        """Lockstep, the watchdog's step: this step's command if it came and is valid, else None
        (a stale step on the held tension, counted)."""
        fresh = None
        if self.expects_tension and self.command is not None and \
                self._length_mismatch(self.stepper.k, self.command[2]) is False:
            fresh = self.command[0]
        if self.expects_tension and fresh is None:
            self.stepper.stale_commands += 1
        return fresh

    def missing(self) -> list:
        """The participants that have not answered the current step."""
        return sorted(self.participants - self.acks)

    def hold(self):
        """Free run, a step due: (tension, answered), the latest command held; None when the
        step finds its command missing past ``max_stale_steps`` (the watchdog ends the run)."""
        tension, answered = None, True
        if self.expects_tension:
            if (self.latest is None or self.latest[0] < self.stepper.k) and not self.dropped:
                if self.stale():
                    return None
                self.stepper.stale_commands += 1
                answered = False
            elif self.latest[2]:
                self.saturated_steps += 1
            if self.latest is not None:
                tension = self.latest[1]
        return tension, answered
