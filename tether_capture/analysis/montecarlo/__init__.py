"""Monte Carlo dispersions and robust sizing, locally or on a Dask cluster.

A dispersion file (YAML) names a base case and distributions of the errors a
mission meets: the arrival (v_inf, periapsis radius), the tether's initial
state (theta0, its rate, phi0, its rate), the release time (and, on the stepped
closed loop, noise on the release monitor's e2 estimate), the tension actuator
(bias, noise, first-order lag; controlled cases) and the material strength.
Every sample is one flyby through the core; the statistics are the capture
probability (bound orbit, e2 < 1, with its 95 % Wilson interval), the design
margin fraction (e2 < 0.995), quantiles of e2 and of the peak tension, and the
tether mass that holds the peak tension in a given fraction of the samples.

Two evaluation paths, both on the compiled integrator:
- rigid length (a Table 3 point, or a scenario without controller): one
  continuous trajectory per sample (with a fixed length the libration does not
  depend on the tether mass, so that one trajectory serves the sizing too,
  ``core.size_tether``); the release is at the minimum of e2 plus the release
  time error, read on the dense output.
- controlled (a scenario with ``controller: true`` and its commanded-length
  profile): the closed loop the node suite runs (``core.loop``): the
  scenario's tension law evaluated at every step, the tension held over the
  step, here passed through the actuator model (bias, first-order lag, white
  noise) in the compiled loop; the release monitor of ``core.release`` decides
  the cut on the (possibly noisy) e2 samples. With no dispersion it is
  ``incore.run_in_core`` step for step.

Reproducible: sample i draws from ``SeedSequence(seed, spawn_key=(i, stream))``
(the children ``SeedSequence(seed).spawn`` would give), so the result of a
sample does not depend on where, with what else, or in which order it ran.
Chunks of samples go through ``analysis.search.run_chunks`` (finished chunks on
disk, a rerun resumes).

One idea a module: ``dispersions`` (the file's checks, the study, the base case's flyby), ``study``
(a file read into a checked study), ``sample`` (one sample: its draws and its run), ``chunks``
(the samples in resumable chunks, locally or on Dask), ``summary`` (the statistics), ``figures``
(the files written), ``report`` (the report's section).
"""
import importlib

# Lazy (PEP 562), as tether_capture.core is: a dispersion file is read and checked before numba,
# scipy or the compiled core are imported, so a refusal answers at once.
_WHERE = {
    **dict.fromkeys(("BASE_POINT_KEYS", "BASE_SCENARIO_KEYS", "DEFAULT_RELIABILITY", "DIST_KEYS", "MAX_SAMPLES",
                     "PARAMETERS", "SCALARS", "STREAM_SCALARS", "STREAM_TENSION_NOISE",
                     "TOP_KEYS", "Distribution", "Study", "_material", "base_flyby", "check_cost", "parse_study",
                     "variants"), ".dispersions"),
    **dict.fromkeys(("load_study", "study_from_dict"), ".study"),
    **dict.fromkeys(("FAIL_CLEARANCE", "FAIL_IMPACT", "FAIL_INTEGRATION", "FAIL_INVALID", "FAIL_NO_RELEASE",
                     "FAIL_SLACK", "FAIL_SPHERE", "FIELDS", "INVALID_OUTCOMES", "OK", "REASONS", "_si_values",
                     "draw", "evaluate_sample", "noise_seed", "sample_stream"), ".sample"),
    **dict.fromkeys(("Progress", "Result", "chunk_specs", "evaluate_chunk", "run"), ".chunks"),
    **dict.fromkeys(("INTERVAL_METHOD", "RULE_TEXT", "Z95", "captured_mask", "influence", "margin_mask",
                     "mass_for_reliability", "rule_mask", "statistics", "summary_text", "wilson_interval"),
                    ".summary"),
    **dict.fromkeys(("LABELS", "_clean", "figures", "write_outputs"), ".figures"),
    **dict.fromkeys(("REPORT_STUDY", "report_section"), ".report"),
    "_ANOMALIES": "...core.loop",      # the step anomalies shared by the samples of a conic
    **dict.fromkeys(("InputError", "Material"), "...core"),
}


def __getattr__(name):
    if name not in _WHERE:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(_WHERE[name], __name__), name)
    globals()[name] = value
    return value


__all__ = sorted(n for n in _WHERE if not n.startswith("_"))


def __dir__():
    return sorted(set(globals()) | set(_WHERE))
