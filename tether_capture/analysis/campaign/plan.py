"""A campaign file: the Monte Carlo study it holds (parsed by analysis/montecarlo, the one
dispersion schema), its controllers and faults, and the scenario each sample flies.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, replace
from pathlib import Path

from ... import data
from ...core import InputError, errors, schema
from ..montecarlo import PARAMETERS, STREAM_TENSION_NOISE, Study, draw, sample_stream, study_from_dict

# the file's keys beside the dispersion file's (analysis/montecarlo's TOP_KEYS it passes on)
STUDY_KEYS = ("base", "dispersions", "samples", "seed", "chunk")
# and the structured ones: controllers (builtin, or {name, command}: one or two), faults (the
# scenario's fault entries, added to every sample)
CAMPAIGN_KEYS = set(STUDY_KEYS) | set(schema.CAMPAIGN) | {"controllers", "faults"}

BUILTIN = "builtin"
NAME_PATTERN = re.compile(r"[a-z][a-z0-9_]*")     # REP-144 tokens: a controller's name is a column
PYTHON = "{python}"                                # in a command: this interpreter


@dataclass(frozen=True)
class Controller:
    """``builtin`` (the suite's tether_controller) or an outside controller's command line, started
    per sample with ``--ros-args -r __ns:=NS -r /clock:=NS/clock --params-file SAMPLE.yaml`` after it,
    in ``cwd`` (the campaign file's directory)."""

    name: str
    command: tuple = ()
    cwd: str = "."

    @property
    def builtin(self) -> bool:
        return not self.command

    def as_dict(self) -> dict:
        return {"name": self.name, "command": list(self.command) or None}


@dataclass(frozen=True)
class Campaign:
    study: Study                 # base, dispersions, samples, seed, chunk (the Monte Carlo's)
    controllers: tuple           # of Controller, one or two
    faults: tuple = ()           # the scenario's faults: entries, as the file gives them
    bags: int = 2                # worst samples kept as bags per controller (and every failed one, up to max_bags)
    max_bags: int = 10
    start_timeout_s: float = 60.0
    source: str = "<dict>"

    def manifest(self) -> dict:
        """What the chunks on disk depend on (not the sample count, nor what is kept as bags)."""
        return {"study": self.study.manifest(), "controllers": [c.as_dict() for c in self.controllers],
                "faults": list(self.faults), "format": 1}


# the dispersions the suite flies, onto the scenario parameter of the same name and unit
def suite_parameters() -> dict:
    """dispersion name -> scenario parameter: those whose name the scenario takes as it is (initial
    angles and rates in degrees; the actuator's tension_bias_n, tension_lag_s, release_time_s, and
    tension_noise_n, whose sigma the scenario's actuator draws from its noise_seed);
    ``strength_pa`` only enters the break load."""
    return {name: name for name in PARAMETERS if name in schema.SCENARIO}


def _controllers(raw, source_dir: Path) -> tuple:
    if raw is None:
        raw = [BUILTIN]
    if not isinstance(raw, list) or not 1 <= len(raw) <= 2:
        raise InputError("controllers", raw, "a list of one or two: builtin or {name: ..., command: [...]}")
    out = []
    for i, c in enumerate(raw):
        where = f"controllers[{i}]"
        if c == BUILTIN:
            out.append(Controller(BUILTIN))
            continue
        if not isinstance(c, dict) or set(c) - {"name", "command"} or "command" not in c:
            raise InputError(where, c, "builtin or a mapping {name: NAME, command: [PROGRAM, ARG, ...]}")
        name = c.get("name")
        if not isinstance(name, str) or not NAME_PATTERN.fullmatch(name) or name == BUILTIN:
            raise InputError(f"{where}.name", name, "a name of lower-case letters, digits and _ (not builtin)")
        cmd = c["command"]
        if not isinstance(cmd, list) or not cmd or not all(isinstance(a, str) and a for a in cmd):
            raise InputError(f"{where}.command", cmd, "a non-empty list of strings (the program and its arguments)")
        out.append(Controller(name, tuple(cmd), str(source_dir)))
    names = [c.name for c in out]
    if len(set(names)) != len(names):
        raise InputError("controllers", names, "distinct names")
    return tuple(out)


def campaign_from_dict(raw, source: str = "<dict>", source_dir: Path | None = None) -> Campaign:
    if not isinstance(raw, dict):
        raise InputError("campaign_file", source, "a mapping with base:, dispersions: and controllers:")
    for k in raw:
        if k not in CAMPAIGN_KEYS:
            raise InputError(str(k), raw[k], "one of " + ", ".join(sorted(CAMPAIGN_KEYS)))
    source_dir = source_dir or Path.cwd()
    controllers = _controllers(raw.get("controllers"), source_dir)     # checked before the study's nominal run
    faults = raw.get("faults") or []
    if not isinstance(faults, list):
        raise InputError("faults", faults, "a list of fault entries (docs/scenarios.md)")
    kept = {k: schema.CAMPAIGN[k].check(raw.get(k, schema.CAMPAIGN[k].default))
            for k in ("bags", "max_bags", "start_timeout_s")}
    study_raw = {k: raw[k] for k in STUDY_KEYS if k in raw}
    study_raw.setdefault("chunk", schema.CAMPAIGN["chunk"].default)
    study_raw["scale_study"] = {"samples": 0}        # a campaign flies the main study only
    study = study_from_dict(study_raw, source, source_dir)
    if not study.controlled:
        raise InputError("base.scenario", study.base.get("scenario_file", "a Table 3 point"),
                         "a scenario with controller: true (a campaign compares controllers)")
    flown = suite_parameters()
    for name in study.dispersions:
        if name not in flown and name != "strength_pa":
            raise InputError(f"dispersions.{name}", raw["dispersions"][name],
                             "a dispersion the node suite flies: one of " + ", ".join(sorted(flown) + ["strength_pa"]))
    d = study.dispersions.get("release_time_s")
    if d is not None and d.lowest < 0.0:
        # the suite's cutter fires release_time_s after the monitor's decision: an actuator cannot fire
        # before its command, so the campaign's release timing error is a delay (an early cut is a
        # release threshold of its own, not a timing error)
        raise InputError("dispersions.release_time_s", raw["dispersions"]["release_time_s"],
                         "a delay >= 0 s after the monitor's decision (limits: [0, null] for a normal)")
    c = Campaign(study, controllers, tuple(faults), kept["bags"], kept["max_bags"], kept["start_timeout_s"], source)
    sample_scenario(c, None)     # the base with the faults is a scenario (the one schema checks it)
    return c


def load_campaign(path) -> Campaign:
    path = Path(path)
    raw = data.load_yaml(path, "campaign_file")
    return campaign_from_dict(raw, str(path), path.resolve().parent)


def with_samples(c: Campaign, samples: int | None = None, seed: int | None = None) -> Campaign:
    """The campaign with --samples / --seed (in range already: cli/_common's OPTION_RANGES)."""
    study = c.study
    if samples is not None:
        study = replace(study, samples=samples)
        errors.cost("samples", samples, samples, schema.ARGUMENTS["study_samples"].high, "samples")
    if seed is not None:
        study = replace(study, seed=seed)
    return replace(c, study=study)


def sample_scenario(c: Campaign, index: int | None):
    """The scenario sample ``index`` flies: the base scenario with the sample's drawn values (the
    Monte Carlo's draw: the same seed gives the same values) and the campaign's faults; ``None``:
    the base with the faults, nothing drawn."""
    from ...scenario import scenario_from_dict

    drawn = {} if index is None else draw(c.study, index)
    for name, d in c.study.dispersions.items():
        if index is not None and PARAMETERS[name][3] == "process":     # a white noise: its sigma, the draws the scenario's
            drawn[name] = d.sigma
    flown = suite_parameters()
    values = dict(c.study.base["scenario"])
    values.update({flown[k]: v for k, v in drawn.items() if k in flown})
    # the sample's own noise (actuator, clock jitter; a sensor's too), the same for every controller
    # below 2**31: a larger integer reaches the nodes as text through the params file (rcl_yaml)
    seed = int(sample_stream(c.study.seed, index or 0, STREAM_TENSION_NOISE).integers(0, 2**31 - 1))
    values["noise_seed"] = seed
    if values.get("sensor"):
        values["sensor"] = dict(values["sensor"], seed=seed)
    if c.faults:
        values["faults"] = list(values.get("faults") or []) + list(c.faults)
    return scenario_from_dict(values, c.study.base["scenario_file"]), drawn


def break_load(c: Campaign, drawn: dict) -> float:
    """sigma_ut A of the flown tether (N): its area from its mass, density and nominal length."""
    base = c.study.base
    area = base["design_mass_kg"] / (base["density_kg_m3"] * base["length_m"])
    return drawn.get("strength_pa", base["strength_pa"]) * area if area > 0 else math.nan
