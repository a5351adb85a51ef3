"""A dispersion file read into a checked ``Study``: every check first (dispersions.parse_study),
then what integrates (a controlled base's nominal mass is its undispersed closed loop's, the
compiled loop of ``sample``, imported only then, so that a refusal answers at once)."""
from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from ... import data
from .dispersions import Study, parse_study


def study_from_dict(raw, source: str = "<dict>", source_dir: Path | None = None) -> Study:
    """The study of a dispersion file's mapping (dispersions.parse_study), a controlled base's
    nominal eq-30 mass that of its undispersed closed loop."""
    study = parse_study(raw, source, source_dir)
    if study.controlled:
        from .sample import evaluate_sample    # the compiled loop: after every check of the file

        nominal = evaluate_sample(replace(study, dispersions={}), 0)
        study.base["nominal_mass_kg"] = nominal["required_mass_kg"]
    return study


def load_study(path) -> Study:
    path = Path(path)
    raw = data.load_yaml(path, "dispersion_file")
    return study_from_dict(raw, str(path), path.resolve().parent)
