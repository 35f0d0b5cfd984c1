"""What ``optimise`` and ``ladder`` print and write about bounds and validation flights."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pandas as pd
from rich.markup import escape
from rich.table import Table

from ..errors import CuetuneError
from ..provenance import versions
from ..recordsets import disjoint, expand_record_paths
from ..validation import Validation, exceedance_probability
from ._common import _load_records, _pct, console


def training_and_validation(records: list[Path] | None, train: list[str] | None,
                            validate: list[str] | None, ropts: Any,
                            calibrate: list[str] | None = None
                            ) -> tuple[list[Any], list[Any], list[Any]]:
    """Load the training records (positional and ``--train``), the ``--validate`` ones and the
    ``--calibrate`` ones; no flight may be in two of the sets."""
    train_paths = expand_record_paths([*(records or []), *(train or [])], "--train")
    if not train_paths:
        raise CuetuneError("give the training flights: record files, globs, folders or a "
                           "campaign folder (as arguments or with --train)")
    val_paths = expand_record_paths(validate or [], "--validate")
    cal_paths = expand_record_paths(calibrate or [], "--calibrate")
    disjoint(train_paths, val_paths)
    disjoint(train_paths, cal_paths, "calibration")
    disjoint(cal_paths, val_paths, "validation", first="calibration")
    recs = _load_records(train_paths, ropts)
    vals = _load_records(val_paths, ropts, say_offset=False) if val_paths else []
    cals = _load_records(cal_paths, ropts, say_offset=False) if cal_paths else []
    return recs, vals, cals


def calibrate_sets(sets: list[Any], flights: list[Any], platform: Any, margin: float
                   ) -> list[Any]:
    """Each MTS calibrated on the flights (prepared once): :func:`cuetune.calibration.calibrate`.
    """
    from ..calibration import calibrate, prepare_calibration

    prepared = prepare_calibration(flights, platform)
    return [calibrate(m, prepared, margin=margin) for m in sets]


def print_calibration(cals: list[Any]) -> None:
    """Per MTS: its gain scale and the calibration flights' worst limit use before and after."""
    n = len(cals[0].flights)
    t = Table(title=escape(f"Calibration on {n} flight(s) the optimiser never saw: every gain "
                           f"k times the scale, each flight at most "
                           f"{100 * cals[0].limit:.0f} % of every limit"),
              title_justify="left")
    for h in ("MTS", "gain scale", "worst use as tuned %", "worst use calibrated %",
              "worst flight"):
        t.add_column(h, justify="left" if h in ("MTS", "worst flight") else "right")
    for c in cals:
        d = c.to_dict()
        t.add_row(escape(c.mts.name), f"{c.gain_scale:.4f}", _pct(d["worst_use_tuned_percent"]),
                  _pct(d["worst_use_percent"]), escape(d["worst_flight"]))
    console.print(t)
    console.print(
        f"a new flight of the task (exchangeable with the calibration flights) goes beyond "
        f"{100 * cals[0].limit:.0f} % of a limit with probability at most 1/({n}+1) = "
        f"{cals[0].exceedance_bound:.3f} (split conformal, docs/robust.md)", highlight=False)


def print_bounds(table: pd.DataFrame) -> None:
    """The free coefficients with their bounds; those at a bound flagged."""
    t = Table(title=escape("Free coefficients and their search bounds (k [-], wn [rad/s])"),
              title_justify="left")
    for h in ("coefficient", "start", "best", "lower", "upper", "at bound"):
        t.add_column(h, justify="left" if h in ("coefficient", "at bound") else "right")
    for _, r in table.iterrows():
        flag = f"[dark_orange]{r['at_bound'].upper()}[/]" if r["at_bound"] else ""
        t.add_row(r["name"], f"{r['start']:.4g}", f"{r['best']:.4g}", f"{r['lower']:.4g}",
                  f"{r['upper']:.4g}", flag)
    console.print(t)
    at = table[table["at_bound"] != ""]
    if len(at):
        console.print(
            f"{len(at)} coefficient(s) ended on a search bound ({', '.join(at['name'])}): the "
            "bound, not the flights, set them; widen it with --bounds FILE if the physics "
            "allows (tuning.BOUND_REASONS says why each default is where it is)",
            highlight=False)


def print_validation(val: Validation, margin: float) -> None:
    """Training and validation VMPE (mean ± spread) and limit use per MTS."""
    for title, df in (("training", val.training), ("validation", val.validation)):
        if df is None:
            continue
        t = Table(title=f"{title.capitalize()} flights: VMPE_NRMSE [%] (Eqn 14) and limits",
                  title_justify="left")
        for h in ("MTS", "flights", "VMPE mean", "± std", "min-max", "ρ", "inside limits",
                  "worst stroke %", "worst envelope %"):
            t.add_column(h, justify="left" if h in ("MTS", "inside limits") else "right")
        for _, r in df.iterrows():
            inside = f"{r['inside_count']}/{r['flights']}"
            colour = "red" if r["inside_share"] < 0.95 else "green"
            t.add_row(escape(str(r["mts"])), str(r["flights"]), f"{r['vmpe_mean']:.2f}",
                      f"{r['vmpe_std']:.2f}", f"{r['vmpe_min']:.2f}-{r['vmpe_max']:.2f}",
                      f"{r['correlation_mean']:.3f}", f"[{colour}]{inside}[/]",
                      f"{_pct(r['worst_stroke_use_percent'])} "
                      f"({escape(r['worst_stroke_flight'])})",
                      f"{_pct(r['worst_envelope_use_percent'])} "
                      f"({escape(r['worst_envelope_limit'])}, "
                      f"{escape(r['worst_envelope_flight'])})")
        console.print(t)
    n = int(val.training["flights"].iloc[0])
    console.print(
        f"tuned to {100 * (1 - margin):.0f} % of every limit on {n} training flight(s); the "
        f"optimiser fits them, so only validation flights (--validate) tell how the next "
        f"flight of the task does (for an MTS chosen without them, 1/(N+1) = "
        f"{exceedance_probability(n):.3f} would bound a new flight's chance to exceed them)",
        highlight=False)


def write_json(path: Path, payload: dict[str, Any]) -> None:
    """The optimise/ladder JSON (atomically)."""
    from ..fileio import write_text_atomically

    write_text_atomically(path, json.dumps(payload, indent=2, default=_plain) + "\n")
    console.print(f"results written to {escape(str(path))}", highlight=False, soft_wrap=True)


def _plain(v: Any) -> Any:
    if hasattr(v, "item"):
        return v.item()
    raise TypeError(f"not JSON: {type(v)}")


def validate_sets(sets: list[Any], training: list[Any], validation: list[Any] | None,
                  prob: Any) -> Validation:
    """:func:`cuetune.validation.validate` on the problem's platform and axes."""
    from ..validation import validate

    return validate(sets, training, validation, prob.platform, prob.axes)


def _limit_rule(prob: Any) -> dict[str, Any]:
    return {"margin": prob.margin, "limit_quantile": prob.limit_quantile,
            "training_flights": len(prob.preps),
            "exceedance_probability_of_worst": exceedance_probability(len(prob.preps))}


def optimise_payload(result: Any, val: Validation, calibrations: list[Any] | None = None
                     ) -> dict[str, Any]:
    """JSON of ``optimise``: best MTS, bounds with ``at_bound``, calibration (when asked),
    training/validation numbers and the versions of what computed them."""
    bt = result.bounds_table()
    return {"best": result.best.name, "start": result.start.name,
            "interrupted": result.interrupted, "evaluations": result.evaluations,
            "seconds": result.seconds, "limit_constraint": _limit_rule(result.problem),
            "coefficients": bt.to_dict(orient="records"),
            "at_bound": result.at_bound(),
            "calibration": [c.to_dict() for c in calibrations or []] or None,
            "mts": val.to_dict(), "versions": versions()}


def ladder_payload(sets: list[Any], table: pd.DataFrame, result: Any | None,
                   val: Validation, calibrations: list[Any] | None = None) -> dict[str, Any]:
    """JSON of ``ladder``: the rungs, the optimum's bounds, the rungs' calibration (when asked),
    training/validation numbers and the versions."""
    out: dict[str, Any] = {"rungs": table.to_dict(orient="records"), "mts": val.to_dict(),
                           "calibration": [c.to_dict() for c in calibrations or []] or None,
                           "versions": versions()}
    if result is not None:
        out.update(limit_constraint=_limit_rule(result.problem),
                   coefficients=result.bounds_table().to_dict(orient="records"),
                   at_bound=result.at_bound(), interrupted=result.interrupted)
    return out
