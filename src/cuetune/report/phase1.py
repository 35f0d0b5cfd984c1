"""Phase I's figures and HTML (:mod:`cuetune.phase1` computes; this module draws and writes).

The figures: each task's rungs on the Sinacori chart (the seed's Fig. 10,
:func:`cuetune.report.sinacori_chart.plot_sinacori`) and, for a rated task, its VMPE and mean
OMFR per rung (the seed's Fig. 11). The HTML: the Phase I results as a fragment
(:func:`section_html`, figures embedded) and as a stand-alone page (:func:`page_html`).

The tasks are :class:`cuetune.phase1.TaskResult` objects (``task``, ``record``, ``mts``,
``table``, ``ratings``); the ladder's facts come in a :class:`Phase1Facts`, so that this layer
needs nothing from the job above it.
"""

from __future__ import annotations

import base64
import html
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..fileio import write_atomically
from .figures import _figure
from .sinacori_chart import plot_sinacori

#: the background colours of the OMFR bands, best first
_BAND_COLOURS = ("#d9f0d3", "#fff2cc", "#f4cccc", "#d9d9d9")


@dataclass(frozen=True)
class Phase1Facts:
    """What the Phase I report says about its ladders.

    Attributes
    ----------
    rungs : int
        MTSs per ladder.
    start_mts : str
        The preset every ladder starts from.
    platform : str
        The platform preset.
    ladder_tolerance : float
        How far a rung may be from its target, in steps [-].
    bands : tuple of (float, float, str)
        The OMFR bands (lowest rating, highest rating, label), best first.
    bands_source : str
        Where the bands come from.
    """

    rungs: int
    start_mts: str
    platform: str
    ladder_tolerance: float
    bands: tuple[tuple[float, float, str], ...]
    bands_source: str


# ----- figures ------------------------------------------------------------------------------
def figures(results: Sequence[Any], out: Path, facts: Phase1Facts) -> dict[str, Path]:
    """Draw and write (PNG, into ``out``) each task's Sinacori chart and, for a rated task, its
    VMPE-and-OMFR figure; returns the files by key (``sinacori-<task>``, ``omfr-<task>``)."""
    paths: dict[str, Path] = {}
    for tr in results:
        fig = plot_sinacori(tr.mts)
        paths[f"sinacori-{tr.task}"] = save_png(fig, out / f"sinacori-{tr.task}.png")
        if tr.ratings is not None and len(tr.ratings):
            fig = omfr_figure(tr, facts.bands)
            paths[f"omfr-{tr.task}"] = save_png(fig, out / f"omfr-{tr.task}.png")
    return paths


def omfr_figure(tr: Any, bands: Sequence[tuple[float, float, str]]) -> Any:
    """One task's VMPE (in its unit, left axis) and mean OMFR (right axis, inverted, over the
    bands) per rung: the seed's Fig. 11."""
    fig = _figure(6.4, 4.0)
    ax = fig.add_subplot(1, 1, 1)
    x = np.arange(len(tr.mts))
    unit = tr.table["objective_unit"].iloc[0]
    ax.plot(x, tr.table["objective"], "o-", color="#1f77b4", label=f"VMPE [{unit}]")
    ax.set_xticks(x, [m.name for m in tr.mts])
    ax.set_ylabel(f"VMPE, mean RMSE of {', '.join(tr.record.meta['dominant_axes'])} "
                  f"[{unit}]")
    ax2 = ax.twinx()
    for (lo, hi, lab), col in zip(bands, _BAND_COLOURS, strict=True):
        ax2.axhspan(lo, hi, color=col, alpha=0.5, zorder=0, label=lab)
    ax2.plot(x, tr.table["omfr_mean"], "s--", color="#d62728", label="OMFR (mean)")
    ax2.set_ylim(bands[-1][1], bands[0][0])
    ax2.set_ylabel("OMFR (Jones scale; bands assumed)")
    ax.set_zorder(ax2.get_zorder() + 1)
    ax.patch.set_visible(False)
    ax.legend(loc="upper left", fontsize=8)
    ax2.legend(loc="lower right", fontsize=7)
    ax.set_title(f"{tr.task}: VMPE and OMFR per MTS (seed Fig. 11)")
    return fig


def save_png(fig: Any, path: Path) -> Path:
    """Write ``fig`` as a PNG (100 dpi) atomically; returns ``path``."""
    # tight: the chart's long title would be cut at the figure's edge
    return write_atomically(path, lambda tmp: fig.savefig(tmp, format="png", dpi=100,
                                                          bbox_inches="tight"))


# ----- HTML ---------------------------------------------------------------------------------
def _img(path: Path) -> str:
    return (f'<img alt="{html.escape(path.stem)}" style="max-width:100%" src="data:image/png;'
            f'base64,{base64.b64encode(path.read_bytes()).decode()}">')


def page_html(results: Sequence[Any], figs: Mapping[str, Path], phase2: str | None,
              facts: Phase1Facts) -> str:
    """The stand-alone Phase I report: :func:`section_html` in a page of its own, with a link
    to the Phase II report at ``phase2`` (relative) when given."""
    link = ""
    if phase2:
        link = (f"<p>Phase II (deck landing ladder): <a href='{html.escape(phase2)}'>report</a>"
                ".</p>")
    return ("<!doctype html><html><head><meta charset='utf-8'><title>cuetune Phase I</title>"
            "<style>body{font-family:sans-serif;max-width:1100px;margin:auto}table{border-"
            "collapse:collapse}td,th{border:1px solid #ccc;padding:2px 6px;text-align:right}"
            "td:first-child,th:first-child{text-align:left}</style></head><body>"
            + link + section_html(results, figs, facts) + "</body></html>")


def table_cell(value: object) -> str:
    """One HTML table cell: a float to 4 significant digits (``-0.0`` as ``0``), else text."""
    if isinstance(value, float):
        return f"<td>{value + 0.0:.4g}</td>"  # + 0.0 turns -0.0 into 0.0
    return f"<td>{html.escape(str(value))}</td>"


def section_html(results: Sequence[Any], figs: Mapping[str, Path], facts: Phase1Facts) -> str:
    """The Phase I results as an HTML fragment (figures embedded), for a page or a report."""
    e = html.escape
    parts = [
        "<h1>Phase I (pre-validation): dominant-axis ladders on the land-based tasks</h1>",
        f"<p>Each task flown by the scenario pilot on JSBSim's AH-1S; a ladder of {facts.rungs} "
        f"MTSs from <code>{e(facts.start_mts)}</code> that moves only the channels of the "
        f"task's dominant axes (<code>cuetune ladder --free dominant --axes dominant</code>); "
        f"the VMPE of a task is the mean RMSE of its dominant axes (seed Eqns 10, 11), its "
        f"rungs within {facts.ladder_tolerance:g} of a step of evenly spaced targets. Platform "
        f"<code>{facts.platform}</code>.</p>",
    ]
    for tr in results:
        parts += _task_standard_html(tr)
        parts += _rungs_table_html(tr)
        parts.append(f"<p>The rungs on the Sinacori chart (seed Fig. 10): only "
                     f"{e(', '.join(tr.record.meta['dominant_axes']))} move.</p>")
        for key in (f"sinacori-{tr.task}", f"omfr-{tr.task}"):
            if key in figs:
                parts.append(f"<p>{_img(figs[key])}</p>")
    parts.append(f"<p>OMFR bands: {e(facts.bands_source)}.</p>")
    return "\n".join(parts)


def _task_standard_html(tr: Any) -> list[str]:
    """A task's heading, its ADS-33 verdict and the table of its task-performance measures."""
    e = html.escape
    ts = tr.record.meta["task_standard"]
    verdict = ("desired" if ts["desired_met"] else "adequate" if ts["adequate_met"]
               else "NOT adequate")
    parts = [f"<h2>{e(tr.task)}</h2><p>{e(ts['standard'])}: <b>{verdict}</b> "
             f"performance (limits: {e(ts['source_note'])}). Dominant axes: "
             f"{e(', '.join(tr.record.meta['dominant_axes']))}.</p><table><tr>"
             "<th>measure</th><th>value</th><th>unit</th><th>desired</th>"
             "<th>adequate</th></tr>"]
    for k, m in ts["measures"].items():
        v = "never" if m["value"] is None else f"{m['value']:.2f}"
        parts.append(f"<tr><td>{e(k)}</td><td>{v}</td><td>{e(m['unit'])}</td>"
                     f"<td>{m['desired']:g}</td><td>{m['adequate']:g}</td></tr>")
    parts.append("</table>")
    return parts


def _rungs_table_html(tr: Any) -> list[str]:
    """A task's ladder table: VMPE, spacing error, NRMSE VMPE, worst limit use, the dominant
    channels' Sinacori regions and the mean OMFR per rung."""
    e = html.escape
    unit = tr.table["objective_unit"].iloc[0]
    cols = ["name", "objective", "spacing_error", "vmpe_nrmse_percent",
            "worst_limit_use_percent"] + [c for c in tr.table.columns
                                          if c.startswith("sinacori_") and c.split("_")[1]
                                          in tr.record.meta["dominant_axes"]]
    if "omfr_mean" in tr.table:
        cols.append("omfr_mean")
    heads = {"objective": f"VMPE [{unit}]", "spacing_error": "spacing error [step]",
             "vmpe_nrmse_percent": "VMPE_NRMSE [%]",
             "worst_limit_use_percent": "worst limit use [%]", "omfr_mean": "OMFR"}
    parts = ["<table><tr>" + "".join(f"<th>{e(heads.get(c, c))}</th>" for c in cols)
             + "</tr>"]
    for _, row in tr.table.iterrows():
        parts.append("<tr>" + "".join(table_cell(row[c]) for c in cols) + "</tr>")
    parts.append("</table>")
    return parts
