"""Bode plots of the Objective Motion Cueing Test, and the ``cuetune omct`` command.

One panel pair (gain above phase, log frequency axis) per OMCT test, several MTSs overlaid, with
optional user-supplied boundaries (:func:`cuetune.criteria.omct.load_omct_boundaries`; none are
shipped). Frequencies where a limiter acted in a simulated run are ringed. The figure is built on
:class:`matplotlib.figure.Figure` with the Agg canvas, not through pyplot, so it neither needs a
display nor changes the caller's backend.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..criteria.omct import (
    ALL_TESTS,
    METHODS,
    OmctBoundary,
    OmctResult,
    check_tests,
    load_omct_boundaries,
    omct,
    omct_json,
)
from ..errors import CuetuneError
from ..fileio import write_atomically
from ..tuning import MotionTuningSet

#: output formats the figure can be written in (by file extension)
PLOT_FORMATS = (".png", ".svg", ".pdf")

_COLOURS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2",
            "#17becf", "#7f7f7f", "#bcbd22")
_MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*", "h", "<")
_TITLE = {"roll": "Roll", "pitch": "Pitch", "yaw": "Yaw", "surge": "Surge", "sway": "Sway",
          "heave": "Heave"}
# the gain definitions of cuetune.criteria.omct.OMCT_TESTS, in mathtext
_SYM = {"roll": r"\varphi", "pitch": r"\theta", "yaw": r"\psi", "surge": "x", "sway": "y",
        "heave": "z"}
_CROSS_GAIN = {
    "pitch->surge": r"$f_{x,\mathrm{sim}}\,/\,(g\,\theta_\mathrm{ac})$",
    "roll->sway": r"$f_{y,\mathrm{sim}}\,/\,(-g\,\varphi_\mathrm{ac})$",
    "surge->pitch": r"$\theta_\mathrm{sim}\,/\,(f_{x,\mathrm{ac}}/g)$",
    "sway->roll": r"$\varphi_\mathrm{sim}\,/\,(-f_{y,\mathrm{ac}}/g)$",
}


def _sub(axis: str, who: str) -> str:
    """Mathtext of an angle or specific force with its subscript, e.g. ``f_{x,sim}``."""
    if axis in ("surge", "sway", "heave"):
        return rf"f_{{{_SYM[axis]},\mathrm{{{who}}}}}"
    return rf"{_SYM[axis]}_\mathrm{{{who}}}"


def _title(test: str) -> str:
    src, dst = test.split("->")
    if test in _CROSS_GAIN:
        gain = _CROSS_GAIN[test]
    else:
        gain = rf"${_sub(dst, 'sim')}\,/\,{_sub(src, 'ac')}$"
    return f"{_TITLE[src]} → {_TITLE[dst].lower()}\ngain = {gain}"


def _num(v: float, _pos: Any = None) -> str:
    """Tick label as a plain number (0.1, 1, 10, 0.02 ...)."""
    return f"{v:g}"


def _minor_num(v: float, _pos: Any = None) -> str:
    """Minor log-tick label: only the 2s and 5s, so that a short axis still has numbers."""
    mant = v / 10.0 ** math.floor(math.log10(v) + 1e-9)
    return f"{v:g}" if round(mant) in (2, 5) and abs(mant - round(mant)) < 1e-6 else ""


def _shade(ax, f: np.ndarray, lo: np.ndarray | None, hi: np.ndarray | None, label: str) -> None:
    style = dict(color="0.45", lw=1.0, ls="--", zorder=1)
    if lo is not None and hi is not None:
        ax.fill_between(f, lo, hi, color="0.88", zorder=0, label=label)
        ax.plot(f, lo, **style)
        ax.plot(f, hi, **style)
    else:
        for curve in (lo, hi):
            if curve is not None:
                ax.plot(f, curve, label=label, **style)


def plot_omct(results_by_mts: Mapping[str, Mapping[str, OmctResult]],
              tests: Sequence[str] | None = None,
              boundaries: Mapping[str, OmctBoundary] | None = None,
              ncols: int | None = None) -> Any:
    """Bode-style OMCT figure: gain and phase against frequency per test, MTSs overlaid.

    Parameters
    ----------
    results_by_mts : mapping of str to (mapping of str to OmctResult)
        ``{mts_name: cuetune.criteria.omct(...)}``; each MTS gets one colour and marker.
    tests : sequence of str, optional
        Tests to show, in this order; default every test present in the results.
    boundaries : mapping of str to OmctBoundary, optional
        From :func:`~cuetune.criteria.omct.load_omct_boundaries`; shaded between lower and
        upper curves (or drawn dashed where only one is given).
    ncols : int, optional
        Test panels per row (default up to 5); the report uses 3, so that the figure is about
        1,300 px wide and its text stays readable at the report's width.

    Returns
    -------
    matplotlib.figure.Figure
        Gain [-] on a log axis (its definition per test in the panel title), phase [deg],
        frequency [rad/s] on a log axis; frequencies where a limiter acted are ringed.

    Raises
    ------
    CuetuneError
        No results, an unknown test, or a test missing from some MTS's results.

    References
    ----------
    .. [1] ICAO Doc 9625, Manual of Criteria for the Qualification of Flight Simulation Training
       Devices, Attachment F.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    tests = _plotted_tests(results_by_mts, tests)
    n = len(tests)
    ncols = min(ncols or 5, n)
    nrows = math.ceil(n / ncols)
    fig = Figure(figsize=(3.9 * ncols + 0.6, 5.3 * nrows + 1.0), layout="constrained")
    FigureCanvasAgg(fig)
    outer = fig.add_gridspec(nrows, ncols)
    any_limited = False
    any_boundary = False
    for k, test in enumerate(tests):
        cell = outer[k // ncols, k % ncols].subgridspec(2, 1, height_ratios=[1.0, 1.0], hspace=0)
        ax_g = fig.add_subplot(cell[0])
        ax_p = fig.add_subplot(cell[1], sharex=ax_g)
        b = (boundaries or {}).get(test)
        if b is not None:
            _shade(ax_g, b.frequency_rad_s, b.gain_lower, b.gain_upper, "boundary")
            _shade(ax_p, b.frequency_rad_s, b.phase_lower_deg, b.phase_upper_deg, "boundary")
            any_boundary = True
        any_limited |= _plot_test(ax_g, ax_p, results_by_mts, test)
        _format_panel(ax_g, ax_p, test)

    handles = _legend_handles(results_by_mts, any_limited, any_boundary)
    fig.legend(handles=handles, loc="outside lower center",
               ncols=min(len(handles), 4 if ncols >= 4 else 2),
               frameon=False, fontsize=10, title="Motion Tuning Set", title_fontsize=10)
    sep = ": " if ncols >= 4 else "\n"
    fig.suptitle(f"Objective Motion Cueing Test (ICAO 9625 Att. F){sep}simulator response at "
                 "the pilot's head per aircraft input", fontsize=12)
    return fig


def _plotted_tests(results_by_mts: Mapping[str, Mapping[str, OmctResult]],
                   tests: Sequence[str] | None) -> list[str]:
    """The tests to plot (default every test in the results, in :data:`ALL_TESTS` order),
    checked: known, and in every MTS's results."""
    if not results_by_mts:
        raise CuetuneError("omct plot: no results to plot")
    if tests is None:
        present = {t for res in results_by_mts.values() for t in res}
        tests = [t for t in ALL_TESTS if t in present]
    tests = list(check_tests(tests))
    for name, res in results_by_mts.items():
        missing = [t for t in tests if t not in res]
        if missing:
            raise CuetuneError(f"omct plot: MTS {name!r} has no result for {missing[0]!r}")
    return tests


def _plot_test(ax_g: Any, ax_p: Any, results_by_mts: Mapping[str, Mapping[str, OmctResult]],
               test: str) -> bool:
    """Each MTS's gain and phase of one test (solid analytic, dashed simulated), the
    frequencies where a limiter acted ringed; returns whether a limiter acted."""
    any_limited = False
    for i, res in enumerate(results_by_mts.values()):
        r = res[test]
        col, mk = _COLOURS[i % len(_COLOURS)], _MARKERS[i % len(_MARKERS)]
        ls = "-" if r.method == "analytic" else "--"
        gain = np.where(r.gain > 0, r.gain, np.nan)  # log axis: no zeros
        kw = dict(color=col, marker=mk, ms=4.5, lw=1.4, ls=ls, zorder=3)
        ax_g.plot(r.frequency_rad_s, gain, **kw)
        ax_p.plot(r.frequency_rad_s, r.phase_deg, **kw)
        if np.any(r.limited):
            any_limited = True
            lim = np.asarray(r.limited, dtype=bool)
            ring = dict(s=110, facecolors="none", edgecolors="k", lw=1.2, zorder=4)
            ax_g.scatter(r.frequency_rad_s[lim], gain[lim], **ring)
            ax_p.scatter(r.frequency_rad_s[lim], r.phase_deg[lim], **ring)
    return any_limited


def _format_panel(ax_g: Any, ax_p: Any, test: str) -> None:
    """Log axes, labels, grids and ticks of one test's gain and phase panels; at least one
    decade of gain and 20 deg of phase shown."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    ax_g.set_xscale("log")
    ax_g.set_yscale("log")
    ax_g.set_title(_title(test), fontsize=10.5)
    ax_g.set_ylabel("gain [-]")
    ax_p.set_ylabel("phase [deg]")
    ax_p.set_xlabel("frequency [rad/s]")
    ax_g.tick_params(labelbottom=False)
    for ax in (ax_g, ax_p):
        ax.grid(True, which="major", color="0.82", lw=0.7)
        ax.grid(True, which="minor", axis="x", color="0.93", lw=0.5)
        ax.xaxis.set_major_locator(LogLocator(base=10.0))
        ax.xaxis.set_major_formatter(FuncFormatter(_num))
        ax.xaxis.set_minor_formatter(NullFormatter())
    lo_p, hi_p = ax_p.get_ylim()
    if hi_p - lo_p < 20.0:  # keep a flat phase readable rather than magnifying noise
        mid = 0.5 * (lo_p + hi_p)
        ax_p.set_ylim(mid - 10.0, mid + 10.0)
    lo_g, hi_g = ax_g.get_ylim()
    if hi_g / lo_g < 10.0:  # show at least one decade of gain
        mid = math.sqrt(lo_g * hi_g)
        ax_g.set_ylim(mid / math.sqrt(10.0), mid * math.sqrt(10.0))
    lo_g, hi_g = ax_g.get_ylim()
    ax_g.yaxis.set_major_formatter(FuncFormatter(_num))
    # under three decades the major ticks alone leave the axis almost unnumbered
    ax_g.yaxis.set_minor_formatter(
        FuncFormatter(_minor_num) if hi_g / lo_g < 1000.0 else NullFormatter())


def _legend_handles(results_by_mts: Mapping[str, Mapping[str, OmctResult]],
                    any_limited: bool, any_boundary: bool) -> list[Any]:
    """The legend: one entry per MTS (with its method), then the limiter ring and the
    boundary when drawn."""
    from matplotlib.lines import Line2D

    handles = []
    for i, (name, res) in enumerate(results_by_mts.items()):
        method = next(iter(res.values())).method
        handles.append(Line2D([], [], color=_COLOURS[i % len(_COLOURS)],
                              marker=_MARKERS[i % len(_MARKERS)], ms=5,
                              ls="-" if method == "analytic" else "--",
                              label=f"{name} ({method})"))
    if any_limited:
        # cuetune.mda.frequency flags a drive's response that was not steady or sinusoidal
        reasons = {x for res in results_by_mts.values() for r in res.values()
                   for x in r.limiters}
        words = {"not steady": "not steady", "distorted": "not sinusoidal"}
        odd = [words[x] for x in sorted(reasons & set(words))]
        parts = ((["limiter acted"] if reasons - set(words) else [])
                 + (["response " + " or ".join(odd)] if odd else []))
        label = ", or ".join(parts or ["limiter acted"]) + " (simulated)"
        handles.append(Line2D([], [], ls="none", marker="o", ms=9, mfc="none", mec="k",
                              label=label))
    if any_boundary:
        from matplotlib.patches import Patch

        handles.append(Patch(facecolor="0.88", edgecolor="0.45", ls="--",
                             label="boundary (user file)"))
    return handles


# ----- the `cuetune omct` command --------------------------------------------------------------
def drive_omct_method(family: str, method: str) -> str:
    """How ``cuetune omct --method METHOD`` measures a motion drive of another family than the
    CWA (:func:`cuetune.mda.frequency.drive_omct`): always simulated through its trajectory,
    ``"analytic"`` (the default) as the study's report does (one run per test with every
    frequency at once for the families of
    :data:`cuetune.report.figures.MULTISINE_FAMILIES`, the MPC, whose sines would cost about
    half an hour; one run per test and frequency otherwise), ``"simulated"`` one run per test
    and frequency whatever the family."""
    from .figures import MULTISINE_FAMILIES

    if method == "analytic" and family in MULTISINE_FAMILIES:
        return "multisine"
    return "sines"


def run_omct_cli(mts_sources: list[str], platform_source: str | None, amplitude: float | None,
                 method: str, out: Path | None, json_out: Path | None,
                 tests: list[str] | None, boundaries: Path | None) -> dict:
    """What ``cuetune omct MTS... [--platform] [--amplitude] [--method] [--out] [--json]`` does.

    Parameters
    ----------
    mts_sources : list of str
        MTS TOML files or preset names, or motion drives of any family (a family file or
        preset, :func:`cuetune.mda.load_mts_or_drive`). A CWA's OMCT is ``method``'s, and with
        CWAs only the JSON and the figure are what they always were; another family's is
        simulated through its trajectory (:func:`cuetune.mda.frequency.drive_omct`, as
        :func:`drive_omct_method` says; ``method`` "simulated" or "simulated multisine" in the
        JSON and the legend, dashed, a frequency whose response was not steady or not
        sinusoidal flagged in ``limited`` with the reason in ``limiters``, ringed).
    platform_source : str or None
        Platform preset name or TOML file; ``None`` = ``"heliflight-r"``.
    amplitude : float or None
        Input amplitude of the simulated sines: deg for rotational-input tests, m/s² for
        translational-input tests; ``None`` = the defaults (0.5 deg, 0.05 m/s²).
    method : {"analytic", "simulated"}
        A CWA's: its linearised chain, or its compiled loop run; another family's: as
        :func:`drive_omct_method`.
    out : Path, optional
        Figure file; its extension (.png, .svg, .pdf) chooses the format.
    json_out : Path, optional
        JSON file in the shape of :func:`cuetune.criteria.omct.omct_json`.
    tests : list of str, optional
        Test names (default all).
    boundaries : Path, optional
        User boundary file (TOML or CSV) drawn on the figure.

    Returns
    -------
    dict
        The :func:`~cuetune.criteria.omct.omct_json` result, for the CLI to print.

    Raises
    ------
    CuetuneError
        No MTS, an unknown figure extension, a missing output directory, an unknown method or
        test, an amplitude <= 0, a malformed boundary file; :class:`~cuetune.errors.TuningError`
        for an MTS or family file that does not load, :class:`~cuetune.errors.PlatformError`
        for a platform that does not. Everything is validated before anything is computed or
        written.
    """
    if not mts_sources:
        raise CuetuneError("omct: give at least one MTS (file or preset name)")
    if out is not None and Path(out).suffix.lower() not in PLOT_FORMATS:
        raise CuetuneError(
            f"{out}: unknown figure format {Path(out).suffix or '(none)'!r}; "
            f"use one of {', '.join(PLOT_FORMATS)}"
        )
    if method not in METHODS:
        raise CuetuneError(f"omct: unknown method {method!r}; use one of {', '.join(METHODS)}")
    names = check_tests(tests)
    if amplitude is not None and not (math.isfinite(float(amplitude)) and float(amplitude) > 0):
        raise CuetuneError(f"omct: amplitude must be finite and > 0, got {amplitude!r}")
    bounds = load_omct_boundaries(boundaries) if boundaries is not None else None
    from ..mda import load_mts_or_drive
    from ..mda.frequency import drive_omct
    from ..platform import load_platform

    plat = load_platform(platform_source or "heliflight-r")
    items = [load_mts_or_drive(s) for s in mts_sources]
    results: dict[str, dict[str, OmctResult]] = {}
    for m in items:
        key, i = m.name, 2
        while key in results:  # two files with the same MTS name stay apart
            key, i = f"{m.name} ({i})", i + 1
        if isinstance(m, MotionTuningSet):
            results[key] = omct(m, plat, tests=names, method=method, amplitude=amplitude)
        else:
            results[key] = drive_omct(m, plat, tests=names, amplitude=amplitude,
                                      method=drive_omct_method(m.FAMILY, method))
    data = omct_json(results)
    if out is not None:
        fig = plot_omct(results, names, bounds)
        fmt = Path(out).suffix.lower().lstrip(".")
        write_atomically(Path(out), lambda tmp: fig.savefig(tmp, format=fmt, dpi=150))
    if json_out is not None:
        text = json.dumps(data, indent=2, ensure_ascii=False) + "\n"
        write_atomically(Path(json_out), lambda tmp: tmp.write_text(text, encoding="utf-8"))
    return data
