"""Controller campaigns: the Monte Carlo's dispersions and seeds flown through the node suite.

A campaign file is a dispersion file (``base``, ``dispersions``, ``samples``, ``seed``, ``chunk``:
analysis/montecarlo's one schema, sampler and seeding) plus ``controllers`` (one or two: the
built-in ``tether_controller``, or an outside controller's command line), ``faults`` (the
scenario's fault entries, core/schema.py) and what to keep (``bags``). Each sample is a full
lockstep run of the node suite in this process (``ros.bringup.run_suite``) under a namespace of
its own; an outside controller is started per sample in that namespace, matched (its
``tension_command`` publisher seen in the graph), stopped and reaped here. Two controllers fly the
same seeds, so their per-sample differences are paired.

One idea a module: ``plan`` (the file and the per-sample scenario), ``sample`` (one suite run and its
row), ``chunks`` (the samples in the Monte Carlo's resumable chunks, local processes or Dask),
``scorecard`` (per controller, and the paired comparison), ``outputs`` (tables, figures, bags).
"""
from .plan import Campaign, Controller, load_campaign, campaign_from_dict, sample_scenario  # noqa: F401
from .sample import FIELDS, run_sample, sample_row  # noqa: F401
from .chunks import Result, chunk_specs, evaluate_chunk, run  # noqa: F401
from .scorecard import paired, scorecard, scorecards, summary_text  # noqa: F401
from .outputs import figures, keep_bags, write_outputs  # noqa: F401
