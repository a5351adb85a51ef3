"""The next step and its state taken while state k is being answered (FlybyStepper.prepare_next,
which the lockstep's dynamics node calls after publishing a state): the step that takes it is
the unprepared step to the bit, its evaluations counted once, and a prepared step never outlives
a change of what it was taken from (a release, a reset, a fault that fires, another state or
model, a counter its state reports). The reference of each test is the same stepper's unprepared path: two paths that must
give the same bits."""
from pathlib import Path

from tether_capture.core import kernels as K
from tether_capture.lockstep import Lockstep
from tether_capture.scenario import load_scenario, make_stepper

SCENARIOS = Path(__file__).resolve().parents[2] / "config" / "scenarios"
MONITOR = "/release_monitor"
STEP_S = 200.0       # the Venus flyby in 57 steps


def _scen(name="table3_venus", **changes):
    return load_scenario(SCENARIOS / f"{name}.yaml").with_values(step_s=STEP_S, **changes)


def _counting(stepper):
    """The stepper with its span integrations counted (``calls[0]``)."""
    calls = [0]
    span = stepper._span

    def counted(*args):
        calls[0] += 1
        return span(*args)
    stepper._span = counted
    return calls


def _fly(scen, prepare: bool, release_at: int):
    """A lockstep run as the dynamics node drives it: after each state the span of the next step
    prepared (``prepare``), then the release monitor's answer (the release at ``release_at``), then
    the step. Returns (stepper, coordinator, states, prepare_next's answers, span integrations)."""
    st = make_stepper(scen)
    calls = _counting(st)
    ls = Lockstep(st, (MONITOR,))
    states, prepared = [st.state()], []
    while not st.done:
        if prepare:
            prepared.append(st.prepare_next())
        if st.k == release_at:
            ls.offer_release(st.k, (MONITOR,))
        else:
            ls.offer_ack(MONITOR, st.k)
        states.append(ls.advance(ls.tension()))
    return st, ls, states, prepared, calls[0]


def _acknowledged(scen, steps: int):
    """A stepper and its coordinator after ``steps`` steps, each acknowledged by the monitor."""
    st = make_stepper(scen)
    ls = Lockstep(st, (MONITOR,))
    for _ in range(steps):
        ls.offer_ack(MONITOR, st.k)
        ls.advance(ls.tension())
    return st, ls


def test_a_prepared_step_is_the_unprepared_step_to_the_bit_and_counted_once():
    scen = _scen()
    cut = 20
    ref, ref_ls, ref_states, _, ref_spans = _fly(scen, False, cut)
    st, ls, states, prepared, spans = _fly(scen, True, cut)
    assert ref_states[cut + 1].released and ref.n_steps == len(ref_states) - 1 > cut + 1
    assert states == ref_states and ls.release_state == ref_ls.release_state
    assert st.y.tobytes() == ref.y.tobytes() and st.rhs_evaluations == ref.rhs_evaluations
    # every state prepared its next step and that step took it: one span an attached step, and one
    # more for the step the release made void (never counted among the evaluations); a released
    # step integrates nothing, prepared or not
    assert prepared == [True] * len(prepared)
    assert ref_spans == cut and spans == cut + 1


def test_a_release_after_a_prepare_integrates_nothing_more_and_the_state_is_the_cuts():
    scen = _scen()
    st, ls = _acknowledged(scen, 10)
    y_cut, evaluations = st.y.tobytes(), st.rhs_evaluations
    assert st.prepare_next()
    assert ls.offer_release(st.k, (MONITOR,))
    after = ls.advance(ls.tension())
    assert after.released and after.step == 11 and st.release_step == 10
    assert st.y.tobytes() == y_cut and st.rhs_evaluations == evaluations
    assert ls.release_state.step == 10 and ls.release_state.nondimensional == tuple(
        float(v) for v in ref_y(scen, 10))
    # released: the next state is prepared too, without integrating, and is the unprepared one's
    ref = make_stepper(scen)
    for _ in range(10):
        ref.advance()
    ref.release()
    ref.advance()
    calls = _counting(st)
    assert st.prepare_next() and st.k == 11
    assert st.advance() == ref.advance() and calls[0] == 0 and st.k == ref.k == 12


def ref_y(scen, k):
    """The integrator's state at step ``k`` of an unprepared stepper."""
    st = make_stepper(scen)
    for _ in range(k):
        st.advance()
    return st.y


def test_a_reset_after_a_prepare_starts_from_step_0():
    """ResetSimulation gives the node a new stepper and the coordinator starts over on it
    (DynamicsNode.restart): the new run's first step is step 0's, not the old prepared one."""
    scen = _scen()
    st, ls = _acknowledged(scen, 5)
    assert st.prepare_next()
    fresh = make_stepper(scen)
    ls.restart(fresh)
    ls.offer_ack(MONITOR, 0)
    first = ls.advance(ls.tension())
    plain = make_stepper(scen)
    assert first == plain.advance() and fresh.rhs_evaluations == plain.rhs_evaluations


def test_a_prepared_span_is_dropped_when_its_state_or_model_changes():
    """The span is taken only for the inputs it was integrated from: the state, the parameter
    vector, the step and its initial step size, compared as values when the step goes."""
    scen = _scen()
    for change in (lambda s: setattr(s, "y", s.y * (1.0 + 1e-6)),
                   lambda s: s.p.__setitem__(K.P_MODE, K.MODE_HELD_TENSION) or K.set_held_tension(s.p, 3.0e3),
                   lambda s: setattr(s, "_h", s._h * 0.5)):
        st, ref = make_stepper(scen), make_stepper(scen)
        for s in (st, ref):
            for _ in range(3):
                s.advance()
        assert st.prepare_next()
        calls = _counting(st)
        change(st)
        change(ref)
        assert st.advance() == ref.advance()
        assert st.y.tobytes() == ref.y.tobytes() and st.rhs_evaluations == ref.rhs_evaluations
        assert calls[0] == 1          # integrated again from the changed inputs


def test_a_fault_schedule_prepares_only_once_nothing_is_left_to_fire():
    """With faults pending nothing is prepared (a fault may change the model before the step);
    once they have fired the run prepares again; a sever that fires after a prepare leaves the
    step unintegrated, as without the prepare."""
    t_late = 15 * STEP_S
    scen = _scen(faults=[{"kind": "release_delay", "at_s": 5 * STEP_S, "delay_s": 2 * STEP_S},
                         {"kind": "tether_severed", "at_s": t_late}])
    ref, _, ref_states, _, _ = _fly(scen, False, release_at=-1)
    st, ls, states, prepared, _ = _fly(scen, True, release_at=-1)
    assert st.faults.fired == ref.faults.fired and [f["step"] for f in st.faults.fired] == [5, 15]
    assert states == ref_states and st.rhs_evaluations == ref.rhs_evaluations
    assert ls.release_state is not None and ls.release_state.step == 15 and states[16].released
    assert prepared[:16] == [False] * 16 and all(prepared[16:])      # released, nothing pending
    # a schedule whose last fault has fired prepares again: the delay alone fires at step 5
    scen = _scen(faults=[{"kind": "release_delay", "at_s": 5 * STEP_S, "delay_s": 2 * STEP_S}])
    ref, _, ref_states, _, _ = _fly(scen, False, release_at=30)
    st, ls, states, prepared, _ = _fly(scen, True, release_at=30)
    assert states == ref_states and st.rhs_evaluations == ref.rhs_evaluations
    assert ls.release_state.step == 32 == st.release_step      # decided at 30, cut 2 steps later
    assert prepared[:6] == [False] * 6 and all(prepared[6:])
    # a fault that fires between the prepare and the step (scheduled after the prepare)
    st, ls = _acknowledged(_scen(), 8)
    y_cut, evaluations = st.y.tobytes(), st.rhs_evaluations
    assert st.prepare_next()
    st.faults.pending = [{"kind": "tether_severed", "at_s": st.sim_time()}]
    ls.offer_ack(MONITOR, st.k)
    after = ls.advance(ls.tension())
    assert st.faults.fired == [{"kind": "tether_severed", "t_s": 8 * STEP_S, "step": 8}]
    assert after.released and ls.release_state.step == 8
    assert st.y.tobytes() == y_cut and st.rhs_evaluations == evaluations


def test_a_controlled_step_is_never_prepared():
    st = make_stepper(_scen("table4_case1"))
    assert st.tension_controlled and not st.prepare_next()


def test_a_prepared_state_reports_the_counters_as_they_are_when_the_step_goes():
    """A refused command or a stale step counted after the prepare is in the next state, as
    without the prepare: the prepared step is dropped and taken again."""
    scen = _scen()
    for count in (lambda s: s.reject(), lambda s: setattr(s, "stale_commands", s.stale_commands + 1)):
        st, ref = make_stepper(scen), make_stepper(scen)
        for s in (st, ref):
            for _ in range(4):
                s.advance()
        assert st.prepare_next()
        count(st)
        count(ref)
        got = st.advance()
        assert got == ref.advance() and got.rejected_commands + got.stale_commands == 1
        assert st.rhs_evaluations == ref.rhs_evaluations


def test_preparing_leaves_the_stepper_at_its_step():
    """Between the prepare and the step the stepper still is at step k: its state is state k."""
    st = make_stepper(_scen())
    for _ in range(6):
        st.advance()
    before = st.state()
    values = (st.k, st.f, st.y.tobytes(), st._h, st.rhs_evaluations, st.longest_length)
    assert st.prepare_next()
    assert st.state() == before and (st.k, st.f, st.y.tobytes(), st._h, st.rhs_evaluations,
                                     st.longest_length) == values
