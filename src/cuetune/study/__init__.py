"""A study: flight records (conditions) × Motion Tuning Sets, assessed and reported.

Like Phase II of the seed paper (three wind-over-deck conditions × four MTSs, Figures 12-16):
every MTS is assessed on every record with :func:`cuetune.assess.assess`, which gives the
metrics and the full signals (for the figures and the Parquet files) from one pass of the
compiled loop; each record is prepared once for all MTSs.

A study file (TOML; paths relative to the file)::

    name = "deck landing, Phase II"
    platform = "heliflight-r"          # preset or file
    axes = ["surge", "sway", "heave", "roll", "pitch", "yaw"]   # optional
    ratings = "ratings.csv"            # optional: condition,mts,rating,scale (HMFR or OMFR)
    [[record]]
    path = "dl25.parquet"
    label = "25 kt"                    # optional (default: the record's name)
    start_s = 5.0                      # optional record options, as on the command line:
    pilot_offset_m = [1.295, 0, -0.279]  # columns, units, rate_hz, start_s, end_s, fmt,
                                       # source, check, omega_dot, pilot_offset_m, aircraft
    [[mts]]
    source = "heliflight-r-baseline"   # preset or TOML path
    label = "Benign"                   # optional (default: the MTS's name)
    ratings = "benign.csv"             # optional: this MTS's ratings (the mts column optional)
    [[mts]]
    source = "heliflight-r-optimal"    # a motion drive of another family (file or preset)
    label = "LQ"

An ``[[mts]]`` source may be a motion drive of any family (``family = "optimal" | "adaptive" |
"mpc"``, :func:`cuetune.mda.load_drive`; docs/mda.md): a classical washout MTS is assessed by
:func:`cuetune.assess.assess` as always, another family by :func:`cuetune.mda.assess_drive` on
the same prepared record (:func:`~cuetune.study.inputs.load_motion`), into the same columns.

A flight trial (Phase III, Figs 18-21) has flown runs instead of ``[[record]]`` tables: each run
is a record flown with one of the study's MTSs in one condition, optionally rated::

    name = "deck landing, flight trial"
    scale = "HMFR"                     # default rating scale of the runs (HMFR or OMFR)
    [[mts]]
    source = "benign.toml"
    label = "Benign"
    [[run]]
    record = "runs/45kt-benign.parquet"
    mts = "Benign"                     # an [[mts]] label
    condition = "45 kt"
    rating = 6                         # optional; `scale` per run overrides the default

Every MTS must be flown once in every condition (the VMPE tables compare them pair by pair);
each run is assessed with its own MTS. The trajectory and control-activity numbers of each run
(:mod:`cuetune.trial`) go into ``metrics.json``.

The package computes (it imports nothing from :mod:`cuetune.report`); the report draws from
its :class:`StudyResult` and :func:`metrics_json`, and :func:`cuetune.report.folder.write_study`
writes the study folder (``report.html``, figures, ``metrics.csv``, ``metrics.json``, signals).

The package, by job: :mod:`~cuetune.study.spec` (the specification and the study file's
parser), :mod:`~cuetune.study.run` (assessing the pairs or the flown runs),
:mod:`~cuetune.study.result` (:class:`StudyResult`), :mod:`~cuetune.study.tables` (the metrics
table, the ratings' correlations and ``metrics.json``), :mod:`~cuetune.study.inputs` (labels,
record hashes, ratings files) and :mod:`~cuetune.study.bounds` (``U`` and ``L`` of each
condition). Every name is re-exported here: ``from cuetune.study import X`` works as before.
"""

from .bounds import add_bounds
from .inputs import check_ratings, load_motion, motion_family, record_sha256, slug
from .result import Progress, StudyResult
from .run import run_study, run_trial
from .spec import StudySpec, load_study, study_spec
from .tables import (
    limit_status,
    metrics_json,
    metrics_row,
    rating_correlations,
    ratings_summary,
    run_summary,
)

__all__ = [
    "Progress",
    "StudyResult",
    "StudySpec",
    "add_bounds",
    "check_ratings",
    "limit_status",
    "load_motion",
    "load_study",
    "metrics_json",
    "metrics_row",
    "motion_family",
    "rating_correlations",
    "ratings_summary",
    "record_sha256",
    "run_study",
    "run_summary",
    "run_trial",
    "slug",
    "study_spec",
]
