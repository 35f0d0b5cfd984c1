"""Validation flights in the report: the per-condition table and the fidelity envelope.

The fidelity envelope is drawn like the seed paper's SHOL diagram (its Fig. 2): wind over deck
as a polar plot, azimuth round the circle (0° = from ahead, positive from starboard) and wind
speed along the radius, one panel per MTS. Each condition flown is a marker coloured by the
validation VMPE (mean over its flights) and ringed green where at least
:data:`INSIDE_SHARE_REQUIRED` of its flights stayed inside every limit, red where fewer did.
Conditions that were not flown are left blank: the envelope claims nothing there.
"""

from __future__ import annotations

import html
import math
from collections.abc import Sequence

import numpy as np
import pandas as pd

from .figures import StudyFigure, _figure

#: share of a condition's flights that must stay inside every limit for a green ring
INSIDE_SHARE_REQUIRED = 0.95


def condition_table(flights: pd.DataFrame, conditions: pd.DataFrame) -> pd.DataFrame:
    """Per MTS and condition: flights, VMPE mean/std, correlation, share inside the limits.

    Parameters
    ----------
    flights : :func:`cuetune.validation.flight_table` (one row per MTS and record)
    conditions : one row per record: ``record, wind_kt, azimuth_deg`` (kt, deg)
    """
    t = flights.merge(conditions, on="record", how="left", validate="many_to_one")
    if t[["wind_kt", "azimuth_deg"]].isna().any().any():
        missing = t.loc[t["wind_kt"].isna(), "record"].iloc[0]
        raise ValueError(f"record {missing!r} has no condition")
    g = t.groupby(["mts", "wind_kt", "azimuth_deg"], sort=False)
    out = g.agg(flights=("record", "size"), vmpe_mean=("vmpe_nrmse_percent", "mean"),
                vmpe_std=("vmpe_nrmse_percent", "std"),
                correlation_mean=("correlation_mean", "mean"),
                inside_count=("within_limits", "sum"),
                worst_limit_use_percent=("worst_limit_use_percent", "max")).reset_index()
    out["vmpe_std"] = out["vmpe_std"].fillna(0.0)
    out["inside_share"] = out["inside_count"] / out["flights"]
    return out


def fidelity_envelope_figure(table: pd.DataFrame, mts_order: Sequence[str],
                             max_wind_kt: float = 50.0) -> StudyFigure:
    """The fidelity envelope (SHOL-style polar panels, one per MTS) of :func:`condition_table`."""
    from matplotlib import cm, colors

    n = len(mts_order)
    cols = min(n, 2)
    rows = math.ceil(n / cols)
    fig = _figure(4.4 * cols + 1.0, 2.9 * rows + 0.4)
    vmin, vmax = float(table["vmpe_mean"].min()), float(table["vmpe_mean"].max())
    norm = colors.Normalize(vmin=math.floor(vmin), vmax=math.ceil(vmax))
    from matplotlib import colormaps

    cmap = colormaps["viridis_r"]
    axes = [fig.add_subplot(rows, cols, i + 1, projection="polar") for i in range(n)]
    for ax, name in zip(axes, mts_order, strict=True):
        sub = table[table["mts"] == name]
        ax.set_theta_zero_location("N")
        ax.set_theta_direction(-1)  # from starboard positive, clockwise as on a SHOL
        ax.set_thetamin(-90)
        ax.set_thetamax(90)
        ax.set_rlim(0, max_wind_kt)
        ax.set_rticks(np.arange(10, max_wind_kt + 1, 10))
        ax.set_rlabel_position(-100)
        ax.tick_params(labelsize=7)
        ok = sub["inside_share"] >= INSIDE_SHARE_REQUIRED
        ax.scatter(np.radians(sub["azimuth_deg"]), sub["wind_kt"], c=sub["vmpe_mean"],
                   cmap=cmap, norm=norm, s=60, zorder=3,
                   edgecolors=np.where(ok, "#2ca02c", "#d62728"), linewidths=2.2)
        for _, r in sub.iterrows():
            ax.annotate(f"{r['vmpe_mean']:.1f}", (math.radians(r["azimuth_deg"]), r["wind_kt"]),
                        xytext=(8, 0), textcoords="offset points", fontsize=7, va="center")
        ax.set_title(name, fontsize=9)
    sm = cm.ScalarMappable(norm=norm, cmap=cmap)
    fig.colorbar(sm, ax=axes, shrink=0.7, label="validation VMPE_NRMSE [%]")
    az = sorted(set(table["azimuth_deg"]))
    return StudyFigure(
        key="fidelity_envelope",
        title="Fidelity envelope over wind over deck (validation flights)",
        caption=(f"Wind over deck as on a SHOL diagram (azimuth round, speed in kt along the "
                 f"radius); marker colour and label: mean validation VMPE [%] of the flights "
                 f"of that condition; ring green where at least "
                 f"{100 * INSIDE_SHARE_REQUIRED:.0f} % of them stayed inside every limit, red "
                 f"where fewer did. Azimuths flown: {', '.join(f'{a:g}°' for a in az)}; blank "
                 "parts of the diagram were not flown."),
        figure=fig)


def _cell(v: float, nd: int) -> str:
    return "n/a" if v is None or not np.isfinite(v) else f"{v:.{nd}f}"


def validation_html(summary: pd.DataFrame, training: pd.DataFrame,
                    conditions: pd.DataFrame, figure_html: str, note: str) -> str:
    """The report section: per-MTS training vs validation, per-condition VMPE and the figure."""
    e = html.escape
    parts = ["<h1>Validation on held-out flights</h1>", f"<p>{e(note)}</p>",
             "<table><tr><th>MTS</th><th>training VMPE [%] mean ± std (flights)</th>"
             "<th>validation VMPE [%] mean ± std (flights)</th><th>validation ρ</th>"
             "<th>validation flights inside every limit</th><th>worst stroke use [%] "
             "(flight)</th><th>worst envelope use [%] (limit, flight)</th></tr>"]
    tr = training.set_index("mts")
    for _, r in summary.iterrows():
        if r["mts"] in tr.index:
            t = tr.loc[r["mts"]]
            trained = f"{_cell(t['vmpe_mean'], 2)} ± {_cell(t['vmpe_std'], 2)} ({t['flights']})"
        else:  # a preset tuned outside this run
            trained = "preset"
        bad = r["inside_share"] < INSIDE_SHARE_REQUIRED
        style = " style='color:#b00;font-weight:bold'" if bad else ""
        parts.append(
            f"<tr><td>{e(str(r['mts']))}</td>"
            f"<td>{trained}</td>"
            f"<td>{_cell(r['vmpe_mean'], 2)} ± {_cell(r['vmpe_std'], 2)} ({r['flights']})</td>"
            f"<td>{_cell(r['correlation_mean'], 3)}</td>"
            f"<td{style}>{r['inside_count']}/{r['flights']} "
            f"({100 * r['inside_share']:.0f} %)</td>"
            f"<td>{_cell(r['worst_stroke_use_percent'], 1)} ({e(r['worst_stroke_flight'])})</td>"
            f"<td>{_cell(r['worst_envelope_use_percent'], 1)} "
            f"({e(r['worst_envelope_limit'])}, {e(r['worst_envelope_flight'])})</td></tr>")
    parts.append("</table>")
    winds = sorted(set(conditions["wind_kt"]))
    parts.append("<h2>Validation VMPE [%] per condition (mean over its flights; flights inside "
                 "every limit)</h2><table><tr><th>MTS</th>"
                 + "".join(f"<th>{w:g} kt</th>" for w in winds) + "</tr>")
    for name in summary["mts"]:
        sub = conditions[conditions["mts"] == name].set_index("wind_kt")
        cells = []
        for w in winds:
            if w not in sub.index:
                cells.append("<td></td>")
                continue
            r = sub.loc[w]
            cells.append(f"<td>{_cell(r['vmpe_mean'], 2)} "
                         f"({int(r['inside_count'])}/{int(r['flights'])})</td>")
        parts.append(f"<tr><td>{e(str(name))}</td>{''.join(cells)}</tr>")
    parts.append("</table>")
    parts.append(figure_html)
    return "\n".join(parts)


def bounds_html(table: pd.DataFrame) -> str:
    """The optimum's free coefficients with their search bounds, ``at_bound`` flagged."""
    e = html.escape
    parts = ["<h2>The optimum's coefficients and their search bounds</h2>",
             "<p>k dimensionless, wn in rad/s. A coefficient within 0.5 % of an end of its "
             "search interval is <b>at a bound</b>: the bound, not the flights, set it "
             "(the defaults are argued in docs/robust.md; <code>--bounds FILE</code> moves "
             "them).</p><table><tr><th>coefficient</th><th>start</th><th>optimum</th>"
             "<th>lower</th><th>upper</th><th>at bound</th></tr>"]
    for _, r in table.iterrows():
        flag = f"<b style='color:#b60'>{e(r['at_bound'])}</b>" if r["at_bound"] else ""
        parts.append(f"<tr><td>{e(r['name'])}</td><td>{r['start']:.4g}</td>"
                     f"<td>{r['best']:.4g}</td><td>{r['lower']:.4g}</td>"
                     f"<td>{r['upper']:.4g}</td><td>{flag}</td></tr>")
    parts.append("</table>")
    return "\n".join(parts)


def calibration_html(table: pd.DataFrame) -> str:
    """Each rung's calibration: gain scale, calibration flights' worst use, validation numbers
    as tuned and as calibrated (:func:`cuetune.demo.calibration_frame`)."""
    e = html.escape
    n = int(table["calibration_flights"].iloc[0])
    bound = float(table["exceedance_bound"].iloc[0])
    parts = [f"<h2>Calibration on {n} flights the optimiser never saw</h2>",
             "<p>Every gain k of a rung is multiplied by one scale, the largest at which each "
             "calibration flight keeps 95 % of every envelope limit and actuator stroke "
             "(cuetune.calibration). If the calibration flights and a new flight of the task "
             f"are exchangeable, the new flight goes beyond 95 % of a limit with probability at "
             f"most 1/({n}+1) = {bound:.3f} (split conformal; docs/robust.md). The validation "
             "columns show what calibration costs and buys on flights neither step saw.</p>",
             "<table><tr><th>MTS</th><th>gain scale</th><th>calibration worst use, tuned → "
             "calibrated [%]</th><th>validation VMPE, tuned → calibrated [%]</th>"
             "<th>validation flights inside, tuned → calibrated</th></tr>"]
    for _, r in table.iterrows():
        m = int(r["validation_flights"])
        parts.append(
            f"<tr><td>{e(str(r['mts']))}</td><td>{r['gain_scale']:.4f}</td>"
            f"<td>{r['calibration_worst_use_tuned_percent']:.1f} → "
            f"{r['calibration_worst_use_percent']:.1f}</td>"
            f"<td>{r['validation_vmpe_tuned']:.2f} → {r['validation_vmpe']:.2f}</td>"
            f"<td>{int(r['validation_inside_tuned'])}/{m} → {int(r['validation_inside'])}/{m}"
            "</td></tr>")
    parts.append("</table>")
    return "\n".join(parts)
