"""Replay a recorded bag: re-run its embedded scenario and compare state by state."""
from __future__ import annotations

import math
from dataclasses import dataclass

from . import bag as bagmod
from .core import InputError

@dataclass
class Divergence:
    step: int
    field: str
    recorded: object
    replayed: object

    def __str__(self):
        return (f"step {self.step}: {self.field} recorded {self.recorded!r}, replayed {self.replayed!r}")


def compare_rows(recorded: list, replayed: list, rtol: float, atol: float,
                 truncated: bool = False) -> Divergence | None:
    """The first field of the first step where the two state streams differ beyond tolerance.
    ``truncated``: the recording stopped early (killed, or its disk filled), so fewer recorded
    states than replayed ones is what it holds, not a difference."""
    for i in range(min(len(recorded), len(replayed))):
        a, b = recorded[i], replayed[i]
        for key, va in a.items():
            if key not in b:    # a field the recording's definition has and the replaying one lacks
                return Divergence(int(a.get("step", i)), key, va, None)
            vb = b[key]
            if isinstance(va, float) or isinstance(vb, float):
                fa, fb = float(va), float(vb)
                if math.isnan(fa) and math.isnan(fb):
                    continue
                if math.isinf(fa) or math.isinf(fb):
                    same = fa == fb
                else:
                    same = abs(fa - fb) <= atol + rtol * abs(fa)
            else:
                same = va == vb
            if not same:
                return Divergence(int(a.get("step", i)), key, va, vb)
    if len(recorded) != len(replayed) and not (truncated and len(recorded) < len(replayed)):
        n = min(len(recorded), len(replayed))
        return Divergence(n, "number of states", len(recorded), len(replayed))
    return None


def replay(path, rtol: float = 1e-9, atol: float = 1e-12, progress=None, domain_id=None):
    """(divergence or None, recorded contents, replay result)."""
    from .core import schema
    from .ros.bringup import run_suite
    from .ros.convert import state_msg

    schema.ARGUMENTS["replay_rtol"].within(rtol, "rtol")
    schema.ARGUMENTS["replay_atol"].within(atol, "atol")
    contents = bagmod.read_bag(path)
    scen = bagmod.scenario_of(contents)
    if not contents.states:
        raise InputError("bag", str(path), "a bag with at least one tether_state message")
    options = contents.run_options or {}
    builtin = options.get("builtin_controller", True)
    extra = []
    if scen["controller"] and not builtin:
        from .ros.nodes.playback import TensionPlaybackNode
        commands = {m.step: (m.tension, m.saturated, m.unsaturated_tension)
                    for _, m in contents.messages.get("/tension_command", [])}
        extra.append(lambda ctx: TensionPlaybackNode(commands, sensor=scen["sensor"], context=ctx))
    result = run_suite(scen, keep_states=True, builtin_controller=builtin, extra_nodes=extra, progress=progress,
                       domain_id=domain_id)
    replayed = bagmod.state_rows([state_msg(s) for s in result.states])
    recorded = bagmod.state_rows(contents.states)
    return compare_rows(recorded, replayed, rtol, atol, truncated=contents.recovered), contents, result
