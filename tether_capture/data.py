"""The paper's data (Tables 1 and 2) from config/, loaded and validated."""
from __future__ import annotations

import math
import re
import sys
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import yaml

from .core import Arrival, InputError, Material, TetherSystem
from .core import errors, schema



def __getattr__(name):
    """``PLANETS``: the planets of config/planets.yaml in file order (the one list; a planet added
    there is known everywhere)."""
    if name == "PLANETS":
        return planet_names()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def config_dir() -> Path:
    """config/ beside the package (checkout, editable install), else the installed share
    directory: ament_index's (a colcon workspace, AMENT_PREFIX_PATH), then this prefix's."""
    here = Path(__file__).resolve().parent.parent / "config"
    if (here / "planets.yaml").is_file():
        return here
    tried = [here]
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
        try:
            shared = Path(get_package_share_directory("tether_capture")) / "config"
            if (shared / "planets.yaml").is_file():
                return shared
            tried.append(shared)
        except (PackageNotFoundError, OSError):   # not indexed, or AMENT_PREFIX_PATH unset
            pass
    except ImportError:
        pass
    installed = Path(sys.prefix) / "share" / "tether_capture" / "config"
    if (installed / "planets.yaml").is_file():
        return installed
    tried.append(installed)
    raise FileNotFoundError("tether_capture config/ not found at " + ", ".join(map(str, tried)))


MAX_FILE_BYTES = 4_000_000      # a scenario, case or config file is a few kB


class _Loader(yaml.SafeLoader):
    """SafeLoader read as YAML 1.2's core schema, strictly.

    - 1e5 and 6.55e6 are floats (YAML 1.2), not strings;
    - ``yes``/``no``/``on``/``off`` are text, not booleans; ``0x5f``, ``0o17``, ``1_000`` and
      ``1:35`` (YAML 1.1's hex, octal, underscores, base 60) are text, not numbers; so are
      integers of more than 18 digits;
    - a key given twice is an error (not "last wins"), and so is an alias (``*name``: no
      billion-laughs expansion).
    """

    yaml_implicit_resolvers = {}

    def compose_node(self, parent, index):
        if self.check_event(yaml.events.AliasEvent):
            event = self.peek_event()
            raise yaml.composer.ComposerError(None, None, "aliases are not allowed", event.start_mark)
        return super().compose_node(parent, index)

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            seen = set()
            for key_node, _ in node.value:
                key = self.construct_object(key_node, deep=True)
                try:
                    dup = key in seen
                    seen.add(key)
                except TypeError:   # an unhashable key: the base class reports it
                    continue
                if dup:
                    raise yaml.constructor.ConstructorError(None, None, f"duplicate key {key!r}"[:80],
                                                            key_node.start_mark)
        return super().construct_mapping(node, deep)


_Loader.add_implicit_resolver("tag:yaml.org,2002:bool", re.compile(r"^(?:true|True|TRUE|false|False|FALSE)$"),
                              list("tTfF"))
_Loader.add_implicit_resolver("tag:yaml.org,2002:int", re.compile(r"^[-+]?[0-9]{1,18}$"),
                              list("-+0123456789"))
_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"""^(?:[-+]?(?:[0-9]+)\.[0-9]*(?:[eE][-+]?[0-9]+)?
    |[-+]?(?:[0-9]+)(?:[eE][-+]?[0-9]+)
    |[-+]?\.[0-9]+(?:[eE][-+]?[0-9]+)?
    |[-+]?\.(?:inf|Inf|INF)
    |\.(?:nan|NaN|NAN))$""", re.X),
    list("-+0123456789."))
_Loader.add_implicit_resolver("tag:yaml.org,2002:null", re.compile(r"^(?:~|null|Null|NULL|)$"),
                              ["~", "n", "N", ""])


def parse_yaml(text: str, what: str, source: str = "<text>"):
    try:
        return yaml.load(text, Loader=_Loader)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        problem = getattr(exc, "problem", None)
        why = f": {problem}" if problem and ("duplicate" in problem or "alias" in problem) else ""
        raise InputError(what, source, f"valid YAML (parse error{where}{why})") from None
    except RecursionError:
        raise InputError(what, source, "YAML nested less deeply") from None
    except (ValueError, OverflowError, TypeError):   # e.g. an unhashable key, a bad timestamp
        raise InputError(what, source, "valid YAML (a value that cannot be read)") from None


def read_text_file(path, what: str, limit: int = MAX_FILE_BYTES) -> str:
    """A small regular UTF-8 text file's contents; anything else is refused with one line.

    Checked before opening: a FIFO would block forever, /dev/zero would fill the memory.
    """
    import os
    import stat

    try:
        st = os.stat(path)
        if not stat.S_ISREG(st.st_mode):
            kind = "a directory" if stat.S_ISDIR(st.st_mode) else "not a regular file"
            raise InputError(what, str(path), f"a regular file ({kind})")
        if st.st_size > limit:
            raise InputError(what, str(path), f"a file of at most {limit} bytes ({st.st_size})")
        with open(path, "rb") as fh:
            raw = fh.read(limit + 1)
    except OSError as exc:
        raise InputError(what, str(path), f"a readable file ({exc.strerror})") from None
    if len(raw) > limit:
        raise InputError(what, str(path), f"a file of at most {limit} bytes")
    if b"\0" in raw:
        raise InputError(what, str(path), "a text file (this one is binary)")
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(what, str(path), f"UTF-8 text (byte {exc.start} is not)") from None


def load_yaml(path: Path, what: str):
    return parse_yaml(read_text_file(path, what), what, str(path))


@dataclass(frozen=True)
class PaperSystem:
    """Table 1 plus eq (37)'s constants."""

    main_mass: float
    payload_mass: float
    length: float
    material: Material
    specific_impulse: float
    standard_gravity: float
    asymptote_margin_rad: float

    def system(self, length: float | None = None, tether_mass: float = 0.0) -> TetherSystem:
        return TetherSystem(self.main_mass, self.payload_mass,
                            self.length if length is None else length, tether_mass)


@lru_cache(maxsize=None)
def paper_system() -> PaperSystem:
    raw = load_yaml(config_dir() / "system.yaml", "system_file")
    def get(key):
        if key not in raw:
            raise InputError(key, None, "present in config/system.yaml")
        return raw[key]
    return PaperSystem(
        errors.positive("main_spacecraft_mass_kg", get("main_spacecraft_mass_kg")),
        errors.positive("payload_mass_kg", get("payload_mass_kg")),
        errors.positive("tether_length_m", get("tether_length_m")),
        Material(get("tether_strength_pa"), get("tether_density_kg_m3"), get("safety_factor")),
        errors.positive("specific_impulse_s", get("specific_impulse_s")),
        errors.positive("standard_gravity_m_s2", get("standard_gravity_m_s2")),
        math.radians(schema.SCENARIO["asymptote_margin_deg"].within(get("asymptote_margin_deg"))),
    )


def paper_flyby(planet: str, theta0: float = 0.0, theta_rate0: float = 0.0, phi0: float = 0.0,
                phi_rate0: float = 0.0, *, length: float | None = None, tether_mass: float = 0.0,
                system: TetherSystem | None = None, arrival_conditions: Arrival | None = None,
                margin_rad: float | None = None, control=None):
    """THE builder: the flyby of the paper's case at ``planet``, as everything builds it (scenarios,
    control cases, the command line, the analyses, the tests).

    Angles in rad and rates in rad/s (the in-plane rate relative to the local vertical, as Table 3
    tabulates it); SI otherwise. Unset parts come from the paper: Table 1's system (``length`` and
    ``tether_mass`` change it, or ``system`` replaces it), Table 2's arrival (``arrival_conditions``
    replaces it), config/system.yaml's asymptote margin (``margin_rad``). An arrival and tether that
    cannot be a flyby at ``planet`` are refused (core.capture.check_flyby). ``control``: a
    LengthControl, or a function of the uncontrolled flyby returning one.
    """
    from .core import Flyby, InitialConditions
    from .core.capture import check_flyby

    ps = paper_system()
    arr = arrival(planet) if arrival_conditions is None else arrival_conditions
    sys_ = ps.system(length, tether_mass) if system is None else system
    check_flyby(heliocentric(planet), arr.mu, arr.v_infinity, arr.periapsis_radius, sys_.length)
    fb = Flyby.hyperbolic(arr, sys_,
                          InitialConditions(theta0, theta_rate0, phi0, phi_rate0),
                          ps.asymptote_margin_rad if margin_rad is None else margin_rad)
    if control is None:
        return fb
    return fb.with_control(control(fb) if callable(control) else control)


@lru_cache(maxsize=None)
def _planet_table() -> dict:
    raw = load_yaml(config_dir() / "planets.yaml", "planets_file")
    table = {}
    for name, row in raw["planets"].items():
        table[name] = Arrival(row["mu_m3_s2"], row["v_inf_m_s"], row["periapsis_radius_m"])
    return table


def planet_radius(planet: str) -> float:
    """The planet's mean radius (m, config/planets.yaml): no periapsis may lie inside it."""
    return heliocentric(planet).planet_radius


def arrival_table() -> list:
    """Table 2 for every planet: arrival conditions, eq (35)'s e, eq (36)'s dv, eq (37)'s propellant."""
    ps = paper_system()
    rows = []
    for name in planet_names():
        arr = arrival(name)
        rows.append({"planet": name, "mu_m3_s2": arr.mu, "v_inf_km_s": arr.v_infinity / 1e3,
                     "periapsis_radius_km": arr.periapsis_radius / 1e3, "e": arr.eccentricity,
                     "delta_v_km_s": arr.capture_delta_v / 1e3,
                     "m_prop_kg": arr.propellant_mass(ps.payload_mass, ps.specific_impulse, ps.standard_gravity)})
    return rows


def planet_names() -> tuple:
    return tuple(_planet_table())


def arrival(planet: str) -> Arrival:
    """Table 2's arrival for ``planet`` (lower-case name)."""
    table = _planet_table()
    key = str(planet).strip().lower()
    if key not in table:
        raise InputError("planet", planet, "one of " + ", ".join(table))
    return table[key]


@lru_cache(maxsize=None)
def _heliocentric_table() -> dict:
    from .core.hill import Heliocentric

    raw = load_yaml(config_dir() / "planets.yaml", "planets_file")
    sun = raw.get("sun") or {}
    if "mass_kg" not in sun:
        raise InputError("sun.mass_kg", None, "present in config/planets.yaml")
    g = sun.get("gravitational_constant_m3_kg_s2", 6.6743e-11)
    table = {}
    for name, row in raw["planets"].items():
        for key in ("semi_major_axis_m", "mass_kg", "radius_m", "atmosphere_margin_m"):
            if key not in row:
                raise InputError(f"{name}.{key}", None, "present in config/planets.yaml")
        table[name] = Heliocentric(errors.positive(f"{name}.semi_major_axis_m", row["semi_major_axis_m"]),
                                   errors.positive(f"{name}.mass_kg", row["mass_kg"]),
                                   errors.positive("sun.mass_kg", sun["mass_kg"]),
                                   errors.positive(f"{name}.radius_m", row["radius_m"]),
                                   errors.positive("sun.gravitational_constant_m3_kg_s2", g),
                                   errors.non_negative(f"{name}.atmosphere_margin_m",
                                                       row["atmosphere_margin_m"]))
    return table


def heliocentric(planet: str):
    """The planet's heliocentric orbit and masses (core.hill.Heliocentric)."""
    arrival(planet)   # unknown planet -> InputError
    return _heliocentric_table()[str(planet).strip().lower()]


def hill_radius(planet: str) -> float:
    """a_p (m_p / 3 M_sun)^(1/3) of ``planet``, m."""
    return heliocentric(planet).hill_radius
