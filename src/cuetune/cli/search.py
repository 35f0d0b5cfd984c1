"""``cuetune optimise``, ``ladder`` and ``bound``: search the MTS; the achievable optimum and
the certified lower bound of the VMPE."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer
from rich.markup import escape
from rich.table import Table

from ..cli_options import RecordOptions, record_options
from ..errors import CuetuneError
from ._common import (
    _LIMIT_NOTE,
    _axes,
    _check_out,
    _guard,
    _inside,
    _interrupted_exit,
    _load_records,
    _pct,
    _search_session,
    app,
    console,
    err_console,
)
from ._mda import FAMILY_DEFAULT_BUDGET
from ._robust import (
    calibrate_sets,
    ladder_payload,
    optimise_payload,
    print_bounds,
    print_calibration,
    print_validation,
    training_and_validation,
    validate_sets,
    write_json,
)


def _print_before_after(result: Any) -> None:
    tab = result.table()
    t = Table(title="Before (start) and after (best), per record", title_justify="left")
    for h in ("record", "MTS", "VMPE %", "ρ", "worst limit %", "inside limits"):
        t.add_column(h, justify="left" if h in ("record", "MTS") else "right",
                     overflow="fold" if h == "record" else "ellipsis")
    for _, r in tab.iterrows():
        t.add_row(escape(str(r["record"])), r["mts"], f"{r['vmpe_nrmse_percent']:.2f}",
                  f"{r['correlation_mean']:.3f}", _pct(r["worst_limit_use_percent"]),
                  _inside(bool(r["within_limits"]), r["worst_limit_use_percent"]))
    console.print(t)
    axes = ("surge", "sway", "heave", "roll", "pitch", "yaw")
    t = Table(title="NRMSE per axis [%]", title_justify="left")
    for h in ("record", "MTS", *axes):
        t.add_column(h, justify="left" if h in ("record", "MTS") else "right",
                     overflow="fold" if h == "record" else "ellipsis")
    for _, r in tab.iterrows():
        t.add_row(escape(str(r["record"])), r["mts"],
                  *(f"{r[f'nrmse_{a}_percent']:.2f}" for a in axes))
    console.print(t)
    console.print("worst limit = highest use of any envelope or stroke limit on that record; "
                  + _LIMIT_NOTE, highlight=False)


_TRAIN_HELP = ("Training flights: a record, a quoted glob, a folder or a campaign folder "
               "(repeatable; adds to the arguments)")
_VALIDATE_HELP = ("Validation flights the optimiser never sees, reported per MTS: a record, a "
                  "quoted glob, a folder or a campaign folder (repeatable)")
_CALIBRATE_HELP = ("Calibration flights the optimiser never sees (a record, a quoted glob, a "
                   "folder or a campaign folder; repeatable): the tuned gains are scaled down "
                   "until each of them keeps 1 - margin of every limit (docs/robust.md)")
_QUANTILE_HELP = ("The limit constraint holds on this quantile of the training flights' peak "
                  "uses (0.5-1); default: on every flight (the worst)")
_BOUNDS_HELP = "TOML of search bounds per coefficient, \"surge.k\" = [0.1, 0.8]"
_JSON_HELP = ("Write the result JSON: the MTS(s), the bounds with at_bound, training and "
              "validation numbers")
_MARGIN_HELP = ("Share of every limit kept free: every envelope and stroke use stays at or below "
                "1 - margin (0.05: at most 95 %) [-]")
_BUDGET_HELP = "The most MTS evaluations of the whole search (every phase counted)"


@app.command()
@_guard
@record_options
def optimise(
    records: Annotated[list[Path] | None, typer.Argument(
        help="Training flight records (or --train)")] = None,
    mts: Annotated[str, typer.Option(help="MTS to start from: preset or TOML")] =
        "heliflight-r-baseline",
    platform: Annotated[str, typer.Option(help="Platform preset or TOML")] = "heliflight-r",
    method: Annotated[str, typer.Option(help="de (differential evolution) or cmaes")] = "de",
    budget: Annotated[int, typer.Option(help=_BUDGET_HELP)] = 20000,
    seed: Annotated[int, typer.Option(help="Random seed")] = 0,
    free: Annotated[list[str] | None, typer.Option(
        help="all, gains, frequencies, a channel or a coefficient (repeatable)")] = None,
    objective: Annotated[str, typer.Option(
        help="vmpe, rmse-translational or rmse-rotational")] = "vmpe",
    axes: Annotated[str | None, typer.Option(
        help="Comma-separated axes, or dominant (the records' dominant_axes); default all")]
        = None,
    robust: Annotated[str, typer.Option(help="mean or max over the records")] = "mean",
    margin: Annotated[float, typer.Option(help=_MARGIN_HELP)] = 0.05,
    out: Annotated[Path | None, typer.Option(help="Write the best MTS (TOML)")] = None,
    history: Annotated[Path | None, typer.Option(help="Write the convergence history (CSV)")]
        = None,
    name: Annotated[str | None, typer.Option(help="Name of the best MTS")] = None,
    train: Annotated[list[str] | None, typer.Option(help=_TRAIN_HELP)] = None,
    validate: Annotated[list[str] | None, typer.Option(help=_VALIDATE_HELP)] = None,
    calibrate: Annotated[list[str] | None, typer.Option(help=_CALIBRATE_HELP)] = None,
    limit_quantile: Annotated[float | None, typer.Option(help=_QUANTILE_HELP)] = None,
    bounds: Annotated[Path | None, typer.Option(help=_BOUNDS_HELP)] = None,
    json_out: Annotated[Path | None, typer.Option("--json", help=_JSON_HELP)] = None,
    family: Annotated[str, typer.Option(
        help="cwa (the MTS), or a motion drive family: optimal, adaptive, mpc (CMA-ES over the "
        "family's parameters from --mts or its heliflight-r-<family> preset; the default "
        "budget is then 300; docs/mda.md)")]
        = "cwa",
    *,
    ropts: RecordOptions,
) -> None:
    """Find the MTS that minimises VMPE inside the platform's envelope and stroke.

    Ctrl-C stops the search: the best MTS within the limits so far is written to --out (and
    the history so far to --history), exit code 130.
    """
    from ..optimise import SearchInterrupted
    from ..optimise import optimise as run_optimise
    from ..tuning import load_bounds

    _check_out(out, (".toml",), "--out")
    _check_out(history, (".csv",), "--history")
    _check_out(json_out, (".json",), "--json")
    if family != "cwa":
        from ._mda import refuse_cwa_only

        refuse_cwa_only(family, free=free, bounds=bounds, validate=validate,
                        calibrate=calibrate, limit_quantile=limit_quantile,
                        method=method != "de", objective=objective != "vmpe")
        _optimise_family(records, train, ropts, family, mts, platform, budget, seed, axes,
                         robust, margin, out, history, name, json_out)
        return
    bnds = load_bounds(bounds) if bounds else None
    recs, vals, cals = training_and_validation(records, train, validate, ropts, calibrate)
    if objective == "vmpe":
        from ..assess import check_vmpe_possible

        check_vmpe_possible(recs, platform, _axes(axes))
    try:
        with _search_session(f"{method} over {len(recs)} record(s)") as (bar, stop):
            result = run_optimise(recs, start=mts, platform=platform, method=method,
                                  budget=budget, seed=seed, free=free or "all",
                                  objective=objective, axes=_axes(axes), robust=robust,
                                  margin=margin, name=name, progress=bar.update, stop=stop,
                                  warn=lambda m: err_console.print(f"note: {escape(m)}",
                                                                   highlight=False),
                                  bounds=bnds, limit_quantile=limit_quantile)
    except SearchInterrupted as exc:
        _interrupted_exit(f"{exc}; nothing written")
    best_value = result.history["best_objective"].iloc[-1]
    if not result.interrupted:
        _print_search_summary(result, objective, robust, best_value)
    best, shown, calibrations = _calibrated(result, cals, margin)
    val = validate_sets(shown, recs, vals or None, result.problem)
    if not result.interrupted:
        print_validation(val, margin)
    if json_out:
        write_json(json_out, optimise_payload(result, val, calibrations))
    _write_best(best, out, history, result)
    if result.interrupted:
        where = f"written to {out}" if out else "printed above"
        _interrupted_exit(
            f"interrupted after {result.evaluations} evaluations in {result.seconds:.1f} s: "
            f"best MTS within the limits so far ({objective} {best_value:.4g}) {where}"
            + (f", history so far to {history}" if history else ""))


def _optimise_family(records: list[Path] | None, train: list[str] | None, ropts: Any,
                     family: str, mts: str, platform: str, budget: int, seed: int,
                     axes: str | None, robust: str, margin: float, out: Path | None,
                     history: Path | None, name: str | None, json_out: Path | None) -> None:
    """``optimise --family``: CMA-ES over a motion drive family's parameters (cli._mda)."""
    from ._mda import optimise_family

    recs, _, _ = training_and_validation(records, train, None, ropts)
    # one family evaluation runs whole records: the CWA's default budget would take hours
    fam_budget = FAMILY_DEFAULT_BUDGET if budget == 20000 else budget
    optimise_family(recs, family, mts, platform, fam_budget, seed, _axes(axes), robust,
                    margin, out, history, name, json_out)


def _print_search_summary(result: Any, objective: str, robust: str, best_value: float
                          ) -> None:
    """Before/after per record, the search's cost and best value, the bounds table."""
    _print_before_after(result)
    prob = result.problem
    console.print(f"{result.evaluations} evaluations in {result.seconds:.1f} s; best "
                  f"{objective} = {prob.objective_key} over {', '.join(prob.axes)} "
                  f"({robust} over records): {best_value:.4g} {prob.objective_unit}",
                  highlight=False)
    print_bounds(result.bounds_table())


def _calibrated(result: Any, cals: list[Any], margin: float
                ) -> tuple[Any, list[Any], list[Any]]:
    """The MTS to write, the MTSs to validate and the calibrations (none without flights):
    with calibration flights the calibrated optimum, shown beside the tuned one renamed."""
    if not cals:
        return result.best, [result.start, result.best], []
    calibrations = calibrate_sets([result.best], cals, result.problem.platform, margin)
    print_calibration(calibrations)
    best = calibrations[0].mts
    return best, [result.start, best, result.best.with_tuned(
        {}, name=f"{best.name} (uncalibrated)")], calibrations


def _write_best(best: Any, out: Path | None, history: Path | None, result: Any) -> None:
    """The best MTS to ``out`` (else printed) and the history CSV, atomically."""
    if out:
        best.save(out)
        if not result.interrupted:
            console.print(f"best MTS written to {escape(str(out))}", highlight=False,
                          soft_wrap=True)
    else:
        console.print(escape(best.to_toml()), highlight=False)
    if history:
        from ..fileio import write_atomically

        write_atomically(history, lambda tmp: result.history.to_csv(tmp, index=False))
        if not result.interrupted:
            console.print(f"history written to {escape(str(history))}", highlight=False,
                          soft_wrap=True)


def _write_rungs(sets: list[Any], table: Any, out_dir: Path, calibrated: bool) -> None:
    """Save every rung as ``out_dir/NAME.toml`` and print the ladder's table."""
    from ..optimise import LADDER_TOLERANCE

    out_dir.mkdir(parents=True, exist_ok=True)
    first = table.iloc[0]
    t = Table(title=escape(f"Ladder: {first['objective_key']} [{first['objective_unit']}], "
                           f"rungs within {LADDER_TOLERANCE:g} of a step of their targets"
                           + (" (as tuned; the files hold the calibrated rungs)"
                              if calibrated else "")),
              title_justify="left")
    for h in ("rung", "name", f"objective [{first['objective_unit']}]", "VMPE_NRMSE %", "ρ",
              "worst limit %", "file"):
        t.add_column(escape(h), overflow="fold" if h == "file" else "ellipsis")
    for rung, (_, row) in zip(sets, table.iterrows(), strict=True):
        path = rung.save(out_dir / f"{row['name']}.toml")
        t.add_row(str(row["rung"]), row["name"], f"{row['objective']:.4g}",
                  f"{row['vmpe_nrmse_percent']:.2f}",
                  f"{row['correlation_mean']:.3f}", _pct(row["worst_limit_use_percent"]),
                  escape(str(path)))
    console.print(t)


@app.command()
@_guard
@record_options
def ladder(
    records: Annotated[list[Path] | None, typer.Argument(
        help="Training flight records (or --train)")] = None,
    out_dir: Annotated[Path | None, typer.Option(help="Folder for the rung MTS files")] = None,
    mts: Annotated[str, typer.Option(
        help="MTS to start from: preset or TOML; or a motion drive family's file or preset "
             "(its rungs then run in the family's unit cube; docs/mda.md)")] =
        "heliflight-r-baseline",
    rungs: Annotated[int, typer.Option(help="Number of MTSs (4: benign..optimised)")] = 4,
    optimum: Annotated[str | None, typer.Option(
        help="Use this MTS (or tuned drive of --mts's family) as the optimum instead of "
             "optimising")] = None,
    platform: Annotated[str, typer.Option(help="Platform preset or TOML")] = "heliflight-r",
    method: Annotated[str, typer.Option(help="de or cmaes")] = "de",
    budget: Annotated[int, typer.Option(help=_BUDGET_HELP)] = 20000,
    seed: Annotated[int, typer.Option(help="Random seed")] = 0,
    robust: Annotated[str, typer.Option(help="mean or max over the records")] = "mean",
    margin: Annotated[float, typer.Option(help=_MARGIN_HELP)] = 0.05,
    free: Annotated[list[str] | None, typer.Option(
        help="all, dominant (the channels of the records' dominant axes), gains, frequencies, "
        "a channel or a coefficient (repeatable)")] = None,
    axes: Annotated[str | None, typer.Option(
        help="Comma-separated axes, or dominant; default all")] = None,
    train: Annotated[list[str] | None, typer.Option(help=_TRAIN_HELP)] = None,
    validate: Annotated[list[str] | None, typer.Option(help=_VALIDATE_HELP)] = None,
    calibrate: Annotated[list[str] | None, typer.Option(help=_CALIBRATE_HELP)] = None,
    limit_quantile: Annotated[float | None, typer.Option(help=_QUANTILE_HELP)] = None,
    bounds: Annotated[Path | None, typer.Option(help=_BOUNDS_HELP)] = None,
    json_out: Annotated[Path | None, typer.Option("--json", help=_JSON_HELP)] = None,
    *,
    ropts: RecordOptions,
) -> None:
    """Derive N feasible MTSs from the start to the optimum with evenly spaced VMPE.

    Ctrl-C stops the search: the ladder is built on the best MTS within the limits so far and
    written, exit code 130.
    """
    from ..optimise import SearchInterrupted
    from ..optimise import ladder as run_ladder
    from ..tuning import MotionTuningSet, load_bounds, load_mts

    if out_dir is None:
        raise CuetuneError("give --out-dir, the folder for the rung MTS files")
    if out_dir.exists() and not out_dir.is_dir():
        raise CuetuneError(f"{out_dir}: exists and is not a folder")
    _check_out(json_out, (".json",), "--json")
    from ..mda import load_mts_or_drive

    start = load_mts_or_drive(mts)
    if not isinstance(start, MotionTuningSet):
        from ._mda import refuse_cwa_only

        refuse_cwa_only(start.FAMILY, free=free, bounds=bounds, validate=validate,
                        calibrate=calibrate, limit_quantile=limit_quantile,
                        method=method != "de")
        recs, _, _ = training_and_validation(records, train, None, ropts)
        _ladder_family(recs, start, optimum, platform, rungs,
                       FAMILY_DEFAULT_BUDGET if budget == 20000 else budget, seed, robust,
                       margin, _axes(axes), out_dir, json_out)
        return
    bnds = load_bounds(bounds) if bounds else None
    recs, vals, cals = training_and_validation(records, train, validate, ropts, calibrate)
    from ..assess import check_vmpe_possible

    check_vmpe_possible(recs, platform, _axes(axes))
    opt = load_mts(optimum) if optimum else None
    kw: dict[str, Any] = {"robust": robust, "margin": margin, "free": free or "all",
                          "axes": _axes(axes), "bounds": bnds, "limit_quantile": limit_quantile}
    result = None
    if opt is None:
        kw.update(method=method, budget=budget, seed=seed)
        try:
            with _search_session(f"{method} over {len(recs)} record(s)") as (bar, stop):
                sets, table, result = run_ladder(recs, mts, platform, rungs=rungs,
                                                 progress=bar.update, stop=stop, **kw)
        except SearchInterrupted as exc:
            _interrupted_exit(f"{exc}; no ladder written")
    else:
        sets, table, _ = run_ladder(recs, mts, platform, rungs=rungs, optimum=opt, **kw)
    from ..optimise import make_problem

    keep = {k: kw[k] for k in ("free", "axes", "robust", "margin", "bounds", "limit_quantile")}
    prob = result.problem if result is not None else make_problem(recs, mts, platform, **keep)
    calibrations = calibrate_sets(sets, cals, prob.platform, margin) if cals else []
    if calibrations:
        sets = [c.mts for c in calibrations]
    _write_rungs(sets, table, out_dir, calibrated=bool(calibrations))
    console.print(_LIMIT_NOTE, highlight=False)
    if result is not None and not result.interrupted:
        print_bounds(result.bounds_table())
    if calibrations:
        print_calibration(calibrations)
    val = validate_sets(sets, recs, vals or None, prob)
    print_validation(val, margin)
    if json_out:
        write_json(json_out, ladder_payload(sets, table, result, val, calibrations))
    if result is not None and result.interrupted:
        _interrupted_exit(
            f"interrupted after {result.evaluations} evaluations in {result.seconds:.1f} s: "
            f"the ladder is built on the best MTS within the limits so far; rungs written to "
            f"{out_dir}")


def _ladder_family(recs: list[Any], start: Any, optimum: str | None, platform: str,
                   rungs: int, budget: int, seed: int, robust: str, margin: float,
                   axes: Any, out_dir: Path, json_out: Path | None) -> None:
    """``ladder --mts FAMILY``: :func:`cuetune.mda.ladder.drive_ladder`, rungs written."""
    from ..mda import load_drive
    from ..mda.ladder import drive_ladder
    from ..provenance import versions

    if optimum is None:
        console.print(f"CMA-ES over the {len(start.names)} parameters of family "
                      f"{start.FAMILY!r} (start {escape(start.name)}) on {len(recs)} "
                      f"record(s), budget {budget}", highlight=False)
    drives, table, res = drive_ladder(recs, start, platform, rungs=rungs,
                                      optimum=None if optimum is None else load_drive(optimum),
                                      axes=axes, margin=margin, robust=robust, budget=budget,
                                      seed=seed)
    _write_rungs(drives, table, out_dir, calibrated=False)
    console.print(_LIMIT_NOTE, highlight=False)
    if json_out:
        write_json(json_out, {"family": start.FAMILY, "start": start.name,
                              "rungs": table.to_dict(orient="records"),
                              "tuning_evaluations": None if res is None else res.evaluations,
                              "versions": versions()})


# ---- bound (issues 15, 21): the achievable optimum U and the certified lower bound L -------
@app.command()
@_guard
@record_options
def bound(
    records: Annotated[list[Path], typer.Argument(help="Flight records")],
    platform: Annotated[str, typer.Option(help="Platform preset or TOML")] = "heliflight-r",
    axes: Annotated[str | None, typer.Option(
        help="Comma-separated axes of the objective (default all six)")] = None,
    objective: Annotated[str, typer.Option(
        help="vmpe (Eqn 14) or rmse (mean RMSE of one channel's axes)")] = "vmpe",
    mts: Annotated[str | None, typer.Option(
        help="MTS (or MDA file or preset of any family) to compare: its share of the "
             "achievable gain (with U) and its gap to the lower bound (with L); U starts from "
             "its own platform trajectory")] = None,
    start_mts: Annotated[str, typer.Option(
        help="MTS (or MDA file or preset) the gain is measured from")] =
        "heliflight-r-baseline",
    margin: Annotated[float, typer.Option(
        help="Fraction of every limit the achievable optimum keeps free (as optimise)")] =
        0.05,
    knot_every: Annotated[int, typer.Option(
        help="Record samples between the knots of the optimum's correction (1: every "
             "sample, the record's whole bandwidth)")] = 1,
    rounds: Annotated[int, typer.Option(help="Linearise-solve rounds of the optimum at "
                                             "most")] = 4,
    ends: Annotated[str, typer.Option(
        help="free, rest or neutral: the optimum's correction at the record's ends")] =
        "free",
    lower_only: Annotated[bool, typer.Option(
        help="Compute only the lower bound L (fast)")] = False,
    json_out: Annotated[Path | None, typer.Option("--json", help="Write the results JSON")] =
        None,
    signals: Annotated[Path | None, typer.Option(
        help="Write the optimum's trajectory and signals (.parquet or .csv)")] = None,
    *,
    ropts: RecordOptions,
) -> None:
    """Achievable optimum U (non-causal optimal control from an MTS's trajectory, re-simulated)
    and certified lower bound L (convex relaxation) of the VMPE of each record."""
    from ..mda import load_mts_or_drive
    from ..ocp.cli_support import print_bounds, run_bounds

    _check_out(json_out, (".json",), "--json")
    _check_out(signals, (".parquet", ".pq", ".csv"), "--signals")
    if lower_only and signals:
        raise CuetuneError("--signals writes the optimum's trajectory, which --lower-only "
                           "does not compute; drop one of them")
    the_mts = None if mts is None else load_mts_or_drive(mts)
    the_start = load_mts_or_drive(start_mts)
    recs = _load_records(records, ropts)
    results = run_bounds(recs, platform, axes=_axes(axes), objective=objective, mts=the_mts,
                         start=the_start, margin=margin, knot_every=knot_every,
                         max_rounds=rounds, ends=ends, compute_optimum=not lower_only,
                         say=lambda m: err_console.print(escape(m), highlight=False))
    key = "lower_bound_objective" if lower_only else "optimum_objective"
    for r in results:  # a value that is not a number is an error, never a null with exit 0
        if r.to_dict()[key] is None:
            what = "lower bound" if lower_only else "achievable optimum"
            raise CuetuneError(f"{r.record.name}: the {what}'s objective is not a finite number "
                               "(no axis of it moves, the signals overflow, or no motion inside "
                               "the limits was found; see the notes above); nothing written")
    print_bounds(results, console)
    if signals and any(r.trajectory is None for r in results):
        raise CuetuneError("no achievable optimum inside the limits was found for "
                           + ", ".join(r.record.name for r in results if r.trajectory is None)
                           + ": no signals to write (see the notes above); nothing written")
    if json_out:
        from ..ocp.cli_support import save_json

        save_json(results, json_out)
        console.print(f"results written to {escape(str(json_out))}", highlight=False)
    if signals:
        from ..ocp.cli_support import save_signals

        save_signals(results, signals)
        console.print(f"signals written to {escape(str(signals))}", highlight=False)
