"""How Motion Tuning Sets do on many flights: VMPE spread and limit use over a set of records.

A tuning is only as good as its next flight. :func:`flight_table` scores every MTS on every
record (one compiled batch call per record, every MTS a candidate of the batch) and
:func:`summarise` reduces that to one row per MTS: the VMPE's mean and spread over the flights,
the share of flights inside every limit, and the worst stroke and envelope use with the flight
where it happened. The optimiser's robust tuning (:func:`cuetune.optimise.optimise` with many
training flights) is judged by these numbers on validation flights it never saw.

A distribution-free fact frames the numbers (order statistics of exchangeable samples): when
the flights of a task are exchangeable and the MTS was chosen without them, a new flight's
peak limit use exceeds the largest of ``N`` flights with probability ``1/(N + 1)``
(:func:`exceedance_probability`). An MTS the optimiser tuned on those flights fits them (with
16 coefficients it can move its peaks off theirs), so the bound does not carry over to it:
held-out validation flights are the measure.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from . import kernel as K
from .assess import prepare_record
from .errors import CuetuneError
from .metrics import DOFS, KINDS, summarise_sums
from .platform import Platform, load_platform
from .records import FlightRecord
from .tuning import MotionTuningSet, load_mts


def exceedance_probability(n_flights: int) -> float:
    """Probability that a new exchangeable flight exceeds the largest of ``n_flights``.

    For ``N`` exchangeable continuous samples and one more, each of the ``N + 1`` is equally
    likely to be the largest, so ``P(new > max of N) = 1 / (N + 1)`` whatever the distribution.
    """
    if n_flights < 1:
        raise CuetuneError("exceedance_probability needs at least one flight")
    return 1.0 / (n_flights + 1)


def flight_table(mts: Sequence[MotionTuningSet | str], records: Sequence[FlightRecord],
                 platform: Platform | str = "heliflight-r",
                 axes: Sequence[str] | None = None) -> pd.DataFrame:
    """Every MTS on every record: one row per (MTS, record).

    Columns: ``mts, record, vmpe_nrmse_percent, vmpe`` (the VMPE of the axes' kind),
    ``correlation_mean``, ``worst_limit_use_percent`` (the highest use of any envelope or stroke
    limit), ``max_stroke_use_percent``, ``max_envelope_use_percent``, ``envelope_limit`` (the
    envelope limit of that use, e.g. ``"heave displacement"``), ``env_time_beyond_s``,
    ``leg_time_beyond_s`` [s] and ``within_limits`` (no sample beyond any limit).
    """
    if not records:
        raise CuetuneError("no records to validate on")
    sets = [load_mts(m) for m in mts]
    if not sets:
        raise CuetuneError("no MTS to validate")
    plat = platform if isinstance(platform, Platform) else load_platform(platform)
    params = np.stack([m.to_params() for m in sets])
    rows = []
    for rec in records:
        prep = prepare_record(rec, plat)
        s = summarise_sums(K.evaluate_batch(params, prep), prep, axes)
        rows.extend(flight_row(m.name, rec.name, s, i) for i, m in enumerate(sets))
    return pd.DataFrame(rows)


def flight_row(mts_name: str, record_name: str, s: dict, i: int = 0) -> dict:
    """One row of :func:`flight_table`: candidate ``i`` of a
    :func:`cuetune.metrics.summarise_sums` summary ``s`` (any family's, e.g.
    :func:`cuetune.mda.score.drive_flight_table`)."""
    env = s["env_use"].reshape(len(s["leg_use"]), -1)
    j = int(np.argmax(env[i]))
    d, k = divmod(j, len(KINDS))
    stroke = float(np.max(s["leg_use"][i]))
    return {
        "mts": mts_name, "record": record_name,
        "vmpe_nrmse_percent": float(s["vmpe_nrmse_percent"][i]),
        "vmpe": float(s["vmpe"][i]),
        "correlation_mean": float(s["correlation_mean"][i]),
        "worst_limit_use_percent": 100.0 * max(float(env[i, j]), stroke),
        "max_stroke_use_percent": 100.0 * stroke,
        "max_envelope_use_percent": 100.0 * float(env[i, j]),
        "envelope_limit": f"{DOFS[d]} {KINDS[k]}",
        "env_time_beyond_s": float(s["env_time_beyond_s"][i]),
        "leg_time_beyond_s": float(s["leg_time_beyond_s"][i]),
        "within_limits": bool(s["env_time_beyond_s"][i] == 0
                              and s["leg_time_beyond_s"][i] == 0),
    }


def summarise(table: pd.DataFrame) -> pd.DataFrame:
    """One row per MTS (in the table's order) from :func:`flight_table`.

    Columns: ``flights``; ``vmpe_mean, vmpe_std, vmpe_min, vmpe_max`` [%] (Eqn 14 over the
    flights, ``std`` with ``ddof = 1``, 0 for one flight); ``correlation_mean``;
    ``inside_count`` and ``inside_share`` (flights inside every limit); ``worst_stroke_use_percent``
    and ``worst_stroke_flight``; ``worst_envelope_use_percent``, ``worst_envelope_limit`` and
    ``worst_envelope_flight``.
    """
    out = []
    for name, g in table.groupby("mts", sort=False):
        v = g["vmpe_nrmse_percent"].to_numpy()
        js = int(np.argmax(g["max_stroke_use_percent"].to_numpy()))
        je = int(np.argmax(g["max_envelope_use_percent"].to_numpy()))
        inside = int(g["within_limits"].sum())
        out.append({
            "mts": name, "flights": len(g),
            "vmpe_mean": float(np.mean(v)),
            "vmpe_std": float(np.std(v, ddof=1)) if len(v) > 1 else 0.0,
            "vmpe_min": float(np.min(v)), "vmpe_max": float(np.max(v)),
            "correlation_mean": float(g["correlation_mean"].mean()),
            "inside_count": inside, "inside_share": inside / len(g),
            "worst_stroke_use_percent": float(g["max_stroke_use_percent"].iloc[js]),
            "worst_stroke_flight": str(g["record"].iloc[js]),
            "worst_envelope_use_percent": float(g["max_envelope_use_percent"].iloc[je]),
            "worst_envelope_limit": str(g["envelope_limit"].iloc[je]),
            "worst_envelope_flight": str(g["record"].iloc[je]),
        })
    return pd.DataFrame(out)


@dataclass
class Validation:
    """Training and validation numbers of a list of MTSs (see :func:`validate`)."""

    training: pd.DataFrame
    validation: pd.DataFrame | None
    training_flights: pd.DataFrame
    validation_flights: pd.DataFrame | None

    def to_dict(self) -> dict:
        """JSON-ready: per MTS its training and validation summaries."""
        def rows(df: pd.DataFrame | None) -> dict:
            if df is None:
                return {}
            return {r["mts"]: {k: v for k, v in r.items() if k != "mts"}
                    for r in df.to_dict(orient="records")}
        tr, va = rows(self.training), rows(self.validation)
        names = list(tr) + [n for n in va if n not in tr]  # + drives scored on validation only
        return {name: {"training": tr.get(name), "validation": va.get(name)} for name in names}


def validate(mts: Sequence[MotionTuningSet | str], training: Sequence[FlightRecord],
             validation: Sequence[FlightRecord] | None = None,
             platform: Platform | str = "heliflight-r",
             axes: Sequence[str] | None = None) -> Validation:
    """Score ``mts`` on the training flights and on held-out validation flights."""
    tf = flight_table(mts, training, platform, axes)
    vf = flight_table(mts, validation, platform, axes) if validation else None
    return Validation(training=summarise(tf), validation=summarise(vf) if vf is not None
                      else None, training_flights=tf, validation_flights=vf)

