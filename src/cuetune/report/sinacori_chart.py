"""The Sinacori chart: every MTS's channels on the gain-phase plane at 1 rad/s, by axis.

One panel per motion axis (surge, sway, heave / roll, pitch, yaw) with the high, medium and low
fidelity regions shaded, and two narrower panels for the tilt-coordination low-passes, which
have no published region and a phase lag rather than a lead. Like Figure 14 of the seed paper.

The figure is built on :class:`matplotlib.figure.Figure` with the Agg canvas, not through
pyplot, so it neither needs a display nor changes the caller's backend.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..criteria.sinacori import (
    AXES,
    DEFAULT_CRITERION,
    REGIONS,
    SinacoriCriterion,
    SinacoriPoint,
    channel_kind,
    get_criterion,
    sinacori,
    sinacori_json,
)
from ..errors import CuetuneError
from ..fileio import write_atomically
from ..tuning import TILT, MotionTuningSet, load_mts

#: output formats the chart can be written in (by file extension)
CHART_FORMATS = (".png", ".svg", ".pdf")

_REGION_STYLE = {  # fill colour, legend label
    "high": ("#9fd89f", "High fidelity"),
    "medium": ("#fbe3a0", "Medium fidelity"),
    "low": ("#f4b9b2", "Low fidelity"),
}
_MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*", "h", "<")
#: one colour per MTS, in order: the palette of the OMCT plot and of the study figures
_COLOURS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2",
            "#17becf", "#7f7f7f", "#bcbd22")
_TITLES = {
    "surge": "Surge (x)", "sway": "Sway (y)", "heave": "Heave (z)",
    "roll": "Roll (φ)", "pitch": "Pitch (θ)", "yaw": "Yaw (ψ)",
    "tilt_pitch": "Tilt pitch (from surge)", "tilt_roll": "Tilt roll (from sway)",
}


#: marker size [pt] of a lone point, and the step by which coinciding markers grow
MARKER_PT = 9.0
RING_STEP_PT = 3.5


def coincident_sizes(xy: Sequence[tuple[float, float]], x_range: tuple[float, float],
                     y_range: tuple[float, float], tol: float = 0.02) -> list[float]:
    """Marker sizes [pt] that keep coinciding points visible at their true coordinates.

    Points closer than ``tol`` of the panel's range in both x and y to another point of a
    group belong to that group (single linkage); the markers of a group of ``n`` are drawn
    concentric, the first largest (``MARKER_PT + (n - 1) RING_STEP_PT``) and each next one
    :data:`RING_STEP_PT` smaller on top of it, so every MTS shows as a ring around the spot
    instead of being moved off it. A lone point gets :data:`MARKER_PT`.
    """
    sx = max(x_range[1] - x_range[0], 1e-12)
    sy = max(y_range[1] - y_range[0], 1e-12)
    n = len(xy)
    group = list(range(n))  # union-find over "close" pairs

    def root(i: int) -> int:
        while group[i] != i:
            group[i] = group[group[i]]
            i = group[i]
        return i

    for a in range(n):
        for b in range(a + 1, n):
            if (abs(xy[a][0] - xy[b][0]) / sx < tol and abs(xy[a][1] - xy[b][1]) / sy < tol):
                group[root(b)] = root(a)
    members: dict[int, list[int]] = {}
    for i in range(n):
        members.setdefault(root(i), []).append(i)
    out = [MARKER_PT] * n
    for g in members.values():
        for j, i in enumerate(g):
            out[i] = MARKER_PT + (len(g) - 1 - j) * RING_STEP_PT
    return out


def _fit_markers(fig, panels: Sequence[tuple[Any, list[Any]]]) -> None:
    """Widen each panel's limits until every marker lies wholly inside it (none clipped).

    Works in display space after the layout, so it holds for any figure and panel size;
    panels keep their lower limits at 0 unless a marker needs room below.
    """
    for _ in range(6):  # widening rescales the panel (and the layout): repeat until still
        fig.draw_without_rendering()
        moved = False
        for ax, arts in panels:
            box = ax.get_window_extent()
            (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
            ux, uy = (x1 - x0) / max(box.width, 1.0), (y1 - y0) / max(box.height, 1.0)
            lo_x, hi_x, lo_y, hi_y = x0, x1, y0, y1
            for art in arts:
                x, y = (float(v[0]) for v in art.get_data())
                r = (art.get_markersize() / 2 + art.get_markeredgewidth() + 2) * fig.dpi / 72
                lo_x, hi_x = min(lo_x, x - r * ux), max(hi_x, x + r * ux)
                lo_y, hi_y = min(lo_y, y - r * uy), max(hi_y, y + r * uy)
            if (lo_x, hi_x, lo_y, hi_y) != (x0, x1, y0, y1):
                ax.set_xlim(lo_x, hi_x)
                ax.set_ylim(lo_y, hi_y)
                moved = True
        if not moved:
            return


def _new_figure():
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(12.0, 7.6), layout="constrained")
    FigureCanvasAgg(fig)
    grid = fig.add_gridspec(2, 4, width_ratios=[1.0, 1.0, 1.0, 0.75])
    axes = [fig.add_subplot(grid[r, c]) for r in range(2) for c in range(3)]
    axes += [fig.add_subplot(grid[r, 3]) for r in range(2)]
    return fig, axes


def _shade_regions(ax, crit: SinacoriCriterion, xmax: float, ymax: float,
                   axis: str | None = None) -> None:
    from matplotlib.patches import Polygon, Rectangle

    # low is "everything else": the whole panel, with medium and high painted over it in turn
    # (beyond the panel on every side: the limits may widen to fit the markers)
    ax.add_patch(Rectangle((-xmax, -ymax), 3 * xmax, 3 * ymax,
                           facecolor=_REGION_STYLE["low"][0], edgecolor="none", zorder=0))
    for region in reversed(REGIONS):  # medium first, so that high lies on top of it
        ax.add_patch(Polygon(crit.polygons_for(axis)[region], closed=True,
                             facecolor=_REGION_STYLE[region][0], edgecolor="0.45",
                             linewidth=0.8, zorder=0.5))


def plot_sinacori(mts_list: Sequence[MotionTuningSet | str | Path],
                  criterion: str | SinacoriCriterion = DEFAULT_CRITERION,
                  ax_grid=None, regions_file: str | Path | None = None):
    """Plot MTSs on the Sinacori chart, one panel per axis, tilt channels beside them.

    Parameters
    ----------
    mts_list : sequence of MotionTuningSet, str or Path
        The tuning sets (or anything :func:`cuetune.tuning.load_mts` accepts); each gets its own
        marker, labelled with its name in the legend.
    criterion : str or SinacoriCriterion, default "schroeder1999"
        The regions to shade: ``"schroeder1999"`` or ``"sinacori1973"``.
    ax_grid : sequence of matplotlib Axes, optional
        Axes to draw in, in the order surge, sway, heave, roll, pitch, yaw and optionally
        tilt_pitch, tilt_roll (6 or 8 axes, any shape). Default: a new 2 × 3 grid with the two
        tilt panels in a fourth column.
    regions_file : str or Path, optional
        A regions TOML file of one's own.

    Returns
    -------
    matplotlib.figure.Figure
        x = phase distortion at 1 rad/s [deg], y = gain at 1 rad/s [-].

    References
    ----------
    .. [1] Sinacori, J. B., "A Practical Approach to Motion Simulation," AIAA Paper 73-931,
       AIAA Visual and Motion Simulation Conference, Palo Alto, CA, 1973.
    .. [2] Schroeder, J. A., "Helicopter Flight Simulation Motion Platform Requirements,"
       NASA/TP-1999-208766, NASA Ames Research Center, 1999.
    """
    crit = get_criterion(criterion, regions_file)
    mtss = [load_mts(m) for m in mts_list]
    if not mtss:
        raise CuetuneError("plot_sinacori: give at least one MTS")
    return plot_sinacori_points([sinacori(m, crit) for m in mtss], [m.name for m in mtss],
                                crit, ax_grid)


def plot_sinacori_points(points: Sequence[Mapping[str, Any]], names: Sequence[str],
                         criterion: str | SinacoriCriterion = DEFAULT_CRITERION,
                         ax_grid=None, regions_file: str | Path | None = None,
                         legend_title: str = "Motion Tuning Set"):
    """Plot given Sinacori points (one mapping per MTS or drive) on the chart.

    Parameters
    ----------
    points : sequence of mapping str -> SinacoriPoint or None
        Per MTS or drive, its points by channel (:func:`cuetune.criteria.sinacori.sinacori`,
        or :func:`cuetune.mda.frequency.drive_sinacori` for another family); a channel absent
        or ``None`` has no marker (a drive without tilt channels, an axis without a steady
        1-rad/s response).
    names : the legend's label of each
    criterion, ax_grid, regions_file : as :func:`plot_sinacori`
    legend_title : title of the legend of the markers

    Returns
    -------
    matplotlib.figure.Figure
    """
    crit = get_criterion(criterion, regions_file)
    if not points or len(points) != len(names):
        raise CuetuneError("plot_sinacori: give one name per set of points (at least one)")
    if ax_grid is None:
        fig, axes = _new_figure()
        own_figure = True
    else:
        axes = list(np.asarray(ax_grid, dtype=object).ravel())
        if len(axes) not in (len(AXES), len(AXES) + len(TILT)):
            raise CuetuneError(f"ax_grid: expected 6 or 8 axes, got {len(axes)}")
        fig = axes[0].figure
        own_figure = False
    channels = (AXES + TILT)[: len(axes)]

    colours = [_COLOURS[i % len(_COLOURS)] for i in range(len(points))]
    markers = [_MARKERS[i % len(_MARKERS)] for i in range(len(points))]
    ranges = _chart_ranges(points)
    drawn: list[tuple[Any, list[Any]]] = []
    for idx, (ax, ch) in enumerate(zip(axes, channels, strict=False)):
        xr, yr = _format_panel(ax, ch, idx, crit, ranges, own_figure)
        drawn.append((ax, _plot_points(ax, ch, points, colours, markers, xr, yr)))
    _fit_markers(fig, drawn)
    if own_figure:
        _legends(fig, crit, names, colours, markers, legend_title)
    return fig


def _chart_ranges(points: Sequence[Mapping[str, Any]]) -> tuple[float, float, float, float]:
    """One x and y range for all region panels, so that panels compare at a glance, and one
    for the tilt panels: ``(xmax, ymax, tmin, tmax)`` (deg, -, deg, rad per f/g)."""
    def have(chs: Sequence[str]) -> list[Any]:
        return [p[c] for p in points for c in chs if p.get(c) is not None]

    xmax = max(100.0, *(q.phase_deg + 20.0 for q in have(AXES)))
    ymax = max(1.1, *(q.gain + 0.06 for q in have(AXES)))
    tmin = min(-90.0, *(q.phase_deg - 20.0 for q in have(TILT)))
    tmax = max(1.1, *(q.gain + 0.06 for q in have(TILT)))
    return xmax, ymax, tmin, tmax


def _format_panel(ax: Any, ch: str, idx: int, crit: SinacoriCriterion,
                  ranges: tuple[float, float, float, float],
                  own_figure: bool) -> tuple[tuple[float, float], tuple[float, float]]:
    """One channel's panel: the regions shaded (a tilt panel has none), limits, labels, title
    and grid; returns its x and y ranges."""
    xmax, ymax, tmin, tmax = ranges
    is_tilt = ch in TILT
    if is_tilt:
        ax.set_facecolor("0.96")
        ax.set_xlim(tmin, 0.0)
        ax.set_ylim(0.0, tmax)
        if ch == TILT[-1] or not own_figure:
            ax.set_xlabel("Phase at 1 rad/s [deg]")
        ax.set_ylabel("Tilt gain at 1 rad/s [rad per f/g]")
        ax.text(0.03, 0.04, "low-pass (phase: a lag < 0):\nno fidelity region",
                transform=ax.transAxes,
                fontsize=8, color="0.35")
    else:
        _shade_regions(ax, crit, xmax, ymax, ch)
        ax.set_xlim(0.0, xmax)
        ax.set_ylim(0.0, ymax)
        # in our own grid, label only the outer panels (the ranges are shared)
        if idx >= 3 or not own_figure:
            ax.set_xlabel("Phase distortion at 1 rad/s [deg]")
        if idx % 3 == 0 or not own_figure:
            ax.set_ylabel("Gain at 1 rad/s [-]")
    own = not is_tilt and channel_kind(ch) in crit.by_kind
    ax.set_title(_TITLES[ch] + (f" ({channel_kind(ch)} regions)" if own else ""),
                 fontsize=11)
    ax.grid(True, color="0.6", linewidth=0.4, alpha=0.6)
    xr = (tmin, 0.0) if is_tilt else (0.0, xmax)
    yr = (0.0, tmax if is_tilt else ymax)
    return xr, yr


def _plot_points(ax: Any, ch: str, points: Sequence[Mapping[str, Any]], colours: list[str],
                 markers: list[str], xr: tuple[float, float],
                 yr: tuple[float, float]) -> list[Any]:
    """Each MTS's marker on one channel's panel; returns the marker artists."""
    is_tilt = ch in TILT
    # every marker at its true (phase, gain); coinciding ones concentric, largest first
    keep = [j for j, pts in enumerate(points) if pts.get(ch) is not None]
    sizes = coincident_sizes([(points[j][ch].phase_deg, points[j][ch].gain) for j in keep],
                             xr, yr)
    arts = []
    for j, size in zip(keep, sizes, strict=True):
        p, col, mk = points[j][ch], colours[j], markers[j]
        if is_tilt:  # open markers: no region applies; thick edges nest as rings
            style = dict(markeredgecolor=col, markeredgewidth=1.8, markerfacecolor="none")
        else:
            style = dict(markeredgecolor="k", markeredgewidth=0.9, markerfacecolor=col)
        arts += ax.plot(p.phase_deg, p.gain, linestyle="none", marker=mk, markersize=size,
                        zorder=3 + 0.01 * j, **style)
    return arts


def _legends(fig: Any, crit: SinacoriCriterion, names: Sequence[str],
             colours: list[str], markers: list[str],
             title: str = "Motion Tuning Set") -> None:
    """The regions' legend (titled with the criterion) above, the MTSs' legend below."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    regions = [Patch(facecolor=_REGION_STYLE[r][0], edgecolor="0.45",
                     label=_REGION_STYLE[r][1]) for r in ("high", "medium", "low")]
    regions.append(Line2D([], [], linestyle="none", marker="o", markersize=8,
                          markerfacecolor="none", markeredgecolor="0.3",
                          label="open marker: tilt channel (no region)"))
    # the criterion is the regions legend's title: a suptitle would collide with it
    fig.legend(handles=regions, loc="outside upper center", ncols=len(regions),
               frameon=False, fontsize=10, title_fontsize=12,
               title=f"{crit.title}: washout gain and phase at 1 rad/s (region boundaries "
                     "approximate, digitised from the published figure)")
    sets = [Line2D([], [], linestyle="none", marker=mk, markersize=9, markerfacecolor=col,
                   markeredgecolor="k", label=name)
            for name, col, mk in zip(names, colours, markers, strict=True)]
    fig.legend(handles=sets, loc="outside lower center", ncols=min(len(sets), 5),
               frameon=False, fontsize=10, title=title, title_fontsize=10)


# ----- the `cuetune sinacori` command ----------------------------------------------------------
#: what the JSON says of an axis of a motion drive whose 1-rad/s response is not a steady sinusoid
NO_STEADY_RESPONSE = "no steady sinusoidal response at 1 rad/s"


def drive_sinacori_json(points: Mapping[str, SinacoriPoint | None]) -> dict[str, dict]:
    """The JSON entry of a motion drive's simulated Sinacori points
    (:func:`cuetune.mda.frequency.drive_sinacori`).

    Returns
    -------
    dict
        Per axis ``surge ... yaw``: ``{"gain", "phase_deg", "region"}`` as
        :func:`cuetune.criteria.sinacori_json` gives a CWA's, and ``"method": "simulated"``;
        an axis without a steady sinusoidal response has ``None`` for the three numbers and
        ``"note"`` saying so. No tilt channels (a drive has none).
    """
    out: dict[str, dict] = {}
    for axis, p in points.items():
        if p is None:
            out[axis] = {"gain": None, "phase_deg": None, "region": None,
                         "method": "simulated", "note": NO_STEADY_RESPONSE}
        else:
            out[axis] = {"gain": float(p.gain), "phase_deg": float(p.phase_deg),
                         "region": p.region, "method": "simulated"}
    return out


def _sinacori_of_each(items: Sequence[Any], crit: SinacoriCriterion, platform: Any
                      ) -> tuple[dict, list[Mapping[str, Any]], list[str]]:
    """The JSON, the chart's points and its legend's names of MTSs and drives mixed: a CWA's
    analytic (its filters), another family's simulated on ``platform``."""
    from ..mda.frequency import drive_sinacori

    result: dict[str, dict] = {}
    points: list[Mapping[str, Any]] = []
    names: list[str] = []
    for m in items:
        if m.name in result:
            raise CuetuneError(f"two MTSs or drives are named {m.name!r}; give each a "
                               "distinct name")
        if isinstance(m, MotionTuningSet):
            result[m.name] = sinacori_json([m], crit)[m.name]
            points.append(sinacori(m, crit))
            names.append(m.name)
        else:
            pts = drive_sinacori(m, platform, crit)
            result[m.name] = drive_sinacori_json(pts)
            points.append(pts)
            names.append(f"{m.name} ({m.FAMILY}, simulated)")
    return result, points, names


def run_sinacori_cli(mts_sources: list[str], out: Path | None, json_out: Path | None,
                     criterion: str = DEFAULT_CRITERION,
                     regions_file: Path | None = None,
                     platform_source: str | None = None) -> dict:
    """What ``cuetune sinacori MTS... [--out chart.png|.svg|.pdf] [--json OUT]`` does.

    Parameters
    ----------
    mts_sources : list of str
        MTS files or preset names, or motion drives of any family (a family file or preset,
        :func:`cuetune.mda.load_mts_or_drive`). A CWA's points are analytic, from its filters
        (:func:`cuetune.criteria.sinacori.sinacori`), and with CWAs only the JSON and the chart
        are what they always were; another family's are simulated at 1 rad/s
        (:func:`cuetune.mda.frequency.drive_sinacori`; JSON as :func:`drive_sinacori_json`,
        labelled "(family, simulated)" on the chart, no tilt channel, no marker on an axis
        without a steady sinusoidal response).
    out : Path, optional
        Chart file; its extension (.png, .svg, .pdf) chooses the format.
    json_out : Path, optional
        JSON file with the points (the shape of :func:`cuetune.criteria.sinacori_json`).
    criterion : str, default "schroeder1999"
        ``"schroeder1999"`` or ``"sinacori1973"`` (or one defined in ``regions_file``).
    regions_file : Path, optional
        A regions TOML file of one's own.
    platform_source : str, optional
        Platform preset or TOML file the drives of other families are simulated on (default
        ``"heliflight-r"``); a CWA's points do not depend on it.

    Returns
    -------
    dict
        The :func:`~cuetune.criteria.sinacori_json` result (a drive's entry as
        :func:`drive_sinacori_json`), for the CLI to print.

    Raises
    ------
    CuetuneError
        For no MTS, an unknown chart extension, a missing output directory, an unknown criterion
        or a bad regions file, two MTSs or drives of one name; a
        :class:`~cuetune.errors.TuningError` for an MTS or family file that does not load, a
        :class:`~cuetune.errors.PlatformError` for a platform that does not. Nothing is
        written then.
    """
    from ..mda import load_mts_or_drive
    from ..platform import load_platform

    if not mts_sources:
        raise CuetuneError("sinacori: give at least one MTS (file or preset name)")
    if out is not None and Path(out).suffix.lower() not in CHART_FORMATS:
        raise CuetuneError(
            f"{out}: unknown chart format {Path(out).suffix or '(none)'!r}; "
            f"use one of {', '.join(CHART_FORMATS)}"
        )
    # validate everything before writing anything
    crit = get_criterion(criterion, regions_file)
    plat = load_platform(platform_source or "heliflight-r")
    items = [load_mts_or_drive(s) for s in mts_sources]
    cwa_only = all(isinstance(m, MotionTuningSet) for m in items)
    if cwa_only:  # as the command always did
        result = sinacori_json(items, crit)
    else:
        result, points, names = _sinacori_of_each(items, crit, plat)
    if out is not None:
        fig = (plot_sinacori(items, crit) if cwa_only else
               plot_sinacori_points(points, names, crit, legend_title="MTS or motion drive"))
        fmt = Path(out).suffix.lower().lstrip(".")
        write_atomically(Path(out), lambda tmp: fig.savefig(tmp, format=fmt, dpi=150))
    if json_out is not None:
        text = json.dumps(result, indent=2) + "\n"
        write_atomically(Path(json_out), lambda tmp: tmp.write_text(text))
    return result
