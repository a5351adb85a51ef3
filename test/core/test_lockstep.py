"""The lockstep protocol without ROS (tether_capture/lockstep.py): what step k needs before step
k + 1 is integrated, what is refused and counted, and what the watchdog and free run hold.
docs/interfaces.md states the rules; the node suite and the in-core runner both use this class."""
from pathlib import Path

import pytest

from tether_capture.lockstep import NOT_YET, Lockstep, length_steps_of_tick
from tether_capture.scenario import load_scenario, make_stepper

SCENARIOS = Path(__file__).resolve().parents[2] / "config" / "scenarios"
MONITOR, OTHER = "/release_monitor", "/observer"


def _stepper(name="table4_case1", **changes):
    scen = load_scenario(SCENARIOS / f"{name}.yaml").with_values(step_s=1000.0, **changes)
    return make_stepper(scen)


def test_a_step_waits_for_every_participant_and_its_tension():
    st = _stepper()
    assert st.tension_controlled
    ls = Lockstep(st, (MONITOR, OTHER))
    assert ls.tension() is NOT_YET                       # nothing answered
    assert ls.offer_ack(MONITOR, 0) and ls.tension() is NOT_YET
    assert not ls.offer_ack("/stranger", 0)              # not a participant: no answer
    assert ls.offer_tension(0, 120.0, saturated=True) and ls.tension() is NOT_YET
    assert ls.offer_ack(OTHER, 0)
    assert ls.tension() == 120.0
    state = ls.advance(ls.tension())
    assert state.step == 1 and st.applied_tension == 120.0
    assert ls.saturated_steps == 1 and st.rejected_commands == 0
    assert ls.tension() is NOT_YET and ls.missing() == sorted((MONITOR, OTHER))   # step 1 starts over


@pytest.mark.parametrize("last", [0, 1, 7])
def test_every_steps_length_command_goes_once_and_before_its_state(last):
    """Over the ticks of a run, each step's length command goes exactly once, in step order,
    and never later than the tick of the step before it (a step ahead; step 0 with its own)."""
    sent = [(tick, k) for tick in range(last + 1) for k in length_steps_of_tick(tick, last)]
    assert [k for _, k in sent] == list(range(last + 1))
    assert all(tick == k - 1 or tick == k == 0 for tick, k in sent)


def test_stale_duplicate_and_future_answers_are_refused_and_counted():
    st = _stepper()
    ls = Lockstep(st, (MONITOR,))
    assert not ls.offer_tension(1, 100.0)                # from the future
    assert ls.offer_tension(0, 100.0)
    assert not ls.offer_tension(0, 200.0)                # a duplicate: the first one stands
    assert not ls.offer_ack(MONITOR, 1)                  # an ack of another step does not count
    assert st.rejected_commands == 2
    ls.offer_ack(MONITOR, 0)
    ls.advance(ls.tension())
    assert st.applied_tension == 100.0
    assert not ls.offer_tension(0, 100.0) and st.rejected_commands == 3   # stale


def test_a_tension_computed_from_another_length_is_refused():
    st = _stepper()
    ls = Lockstep(st, (), warn=(said := []).append)
    assert ls.offer_tension(0, 100.0, length=101.0)
    assert ls.tension() is NOT_YET                       # its length command has not come yet
    assert ls.offer_length(0, 100.0) is True             # it may complete the answers
    assert ls.tension() is NOT_YET                       # 101 m was never commanded: refused
    assert ls.wrong_length_commands == 1 and st.rejected_commands == 1 and "101.0" in said[0]
    assert ls.offer_tension(0, 90.0, length=100.0) and ls.tension() == 90.0


def test_the_release_event_cuts_the_tether_and_answers_for_its_publisher():
    st = _stepper()
    ls = Lockstep(st, (MONITOR,))
    assert not ls.offer_release(1, (MONITOR,)) and not st.released     # another step: refused
    assert ls.offer_release(0, (MONITOR,))
    assert st.released and ls.release_state.step == 0
    assert not ls.expects_tension and ls.tension() is None     # no tension after the cut, no ack needed


def test_the_watchdog_lets_max_stale_steps_through_then_ends_the_run():
    st = _stepper()
    ls = Lockstep(st, (MONITOR,), max_stale_steps=2)
    for k in range(2):
        assert not ls.stale()
        assert ls.held_tension() is None                 # no command came: the held tension, counted
        ls.advance(None, answered=False)
    assert ls.unanswered_steps == 2 and st.stale_commands == 2
    assert ls.stale()                                    # a third in a row: the run ends
    ls.offer_ack(MONITOR, st.k)
    ls.offer_tension(st.k, 50.0)
    ls.advance(ls.tension())
    assert ls.consecutive_stale == 0                     # an answered step starts the count again


def test_free_run_holds_the_latest_command():
    st = _stepper(mode="free_run")
    ls = Lockstep(st, (), lockstep=False, max_stale_steps=5)
    assert ls.hold() == (None, False) and st.stale_commands == 1      # nothing yet: stale
    ls.advance(None, answered=False)
    assert ls.offer_tension(1, 70.0, saturated=True) and ls.answered()
    assert not ls.offer_tension(1, 80.0) and not ls.offer_tension(0, 80.0)   # not newer: refused
    assert ls.hold() == (70.0, True) and ls.saturated_steps == 1
    ls.advance(70.0)
    assert ls.hold() == (70.0, False)                    # step 2 has no command of its own: held, stale
    assert st.stale_commands == 2


@pytest.mark.parametrize("name", ["table3_venus", "table4_case1"])
def test_the_in_core_run_goes_through_the_protocol(name, monkeypatch):
    """run_in_core integrates every step through Lockstep.advance, on the tension Lockstep gives."""
    from tether_capture import incore, lockstep

    scen = load_scenario(SCENARIOS / f"{name}.yaml").with_values(step_s=1000.0)
    advanced = []
    original = lockstep.Lockstep.advance

    def advance(self, tension, answered=True):
        advanced.append(tension)
        return original(self, tension, answered)
    monkeypatch.setattr(lockstep.Lockstep, "advance", advance)
    r = incore.run_in_core(scen)
    assert len(advanced) == r.steps and NOT_YET not in advanced
    assert (None not in advanced[:5]) == bool(scen["controller"])
