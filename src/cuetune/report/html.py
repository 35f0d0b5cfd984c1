"""The self-contained HTML report of a study: one file, images embedded, readable offline.

Sections, in order: summary (VMPE and correlation per MTS per condition, best MTS, limits),
the VMPE per task phase (records with a ``phase`` column), assess's notes per record, figures
(base64 PNG, one-line captions), every metric, the MTS coefficients side by side, ratings
correlations (when rated) and provenance. No external CSS, script, font or image; every
table cell holding a number carries its full-precision value in ``data-value`` so that the
tables can be checked against ``metrics.json``.
"""

from __future__ import annotations

import base64
import json
import math
import platform as _platform
import sys
from collections.abc import Sequence
from html import escape
from typing import TYPE_CHECKING, Any

import numpy as np

from .. import __version__
from ..metrics import EXCLUDE_FACTOR, NEAR_LIMIT_PERCENT
from ..provenance import versions_line
from ..tuning import CHANNELS, ROTATIONAL, TRANSLATIONAL

if TYPE_CHECKING:
    from ..study import StudyResult
    from .figures import StudyFigure

_CSS = """
body { font-family: system-ui, -apple-system, "Segoe UI", Roboto, sans-serif; margin: 2em auto;
       max-width: 1200px; padding: 0 1em; color: #222; line-height: 1.4; }
h1 { font-size: 1.6em; margin-bottom: 0.2em; } h2 { border-bottom: 1px solid #ccc;
     padding-bottom: 0.2em; margin-top: 2em; }
table { border-collapse: collapse; margin: 0.6em 0; font-size: 0.9em; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.55em; text-align: right; }
th { background: #f2f2f2; } td.l, th.l { text-align: left; }
td.best { font-weight: bold; background: #e6f4e6; } td.bad { color: #b00000; font-weight: bold; }
td.ok { color: #1a7f1a; } td.near { color: #8a5a00; background: #fff3d6; font-weight: bold; }
p.near { color: #8a5a00; } p.bad { color: #b00000; } p.ok { color: #1a7f1a; }
nav ul { columns: 3 16em; margin: 0.4em 0; } td.nw { white-space: nowrap; }
details { margin: 0.2em 0; } summary { cursor: pointer; color: #335; }
details pre { max-height: 28em; overflow: auto; }
.wide { overflow-x: auto; max-width: 100%; }
figure { margin: 1.5em 0; } figure img { max-width: 100%; height: auto; border: 1px solid #eee; }
figcaption { font-size: 0.92em; color: #444; margin-top: 0.3em; }
code, pre { font-family: ui-monospace, Menlo, Consolas, monospace; font-size: 0.88em; }
pre { background: #f7f7f7; padding: 0.6em; overflow-x: auto; white-space: pre-wrap; }
.note { color: #555; font-size: 0.92em; }
"""


def _num(v: Any, nd: int) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "n/a"
    return f"{float(v):.{nd}f}"


_STATUS_TEXT = {"inside": "inside", "near": "near the limit", "beyond": "BEYOND"}
_STATUS_CLASS = {"inside": "ok", "near": "near", "beyond": "bad"}


def _td(v: Any, nd: int, key: str | None = None, cls: str = "") -> str:
    """A numeric cell: rounded text, full value in ``data-value``."""
    attrs = f' data-key="{escape(key)}"' if key else ""
    if isinstance(v, str):  # a limit status or another label
        attrs += f' data-value="{escape(v)}"'
        c = cls or _STATUS_CLASS.get(v, "")
        c = f' class="{c}"' if c else ""
        return f"<td{c}{attrs}>{escape(_STATUS_TEXT.get(v, v))}</td>"
    if isinstance(v, bool):
        attrs += f' data-value="{str(v).lower()}"'
        text = "yes" if v else "NO"
        cls = cls or ("ok" if v else "bad")
    else:
        val = "null" if v is None or not math.isfinite(float(v)) else repr(float(v))
        attrs += f' data-value="{val}"'
        text = _num(v, nd)
    c = f' class="{cls}"' if cls else ""
    return f"<td{c}{attrs}>{text}</td>"


def _digits(col: str) -> int:
    if col.startswith("correlation"):
        return 3
    if col.startswith("rmse") or col.startswith("vmpe_rmse"):
        return 4
    if col.startswith("time") or col.endswith("beyond_s"):
        return 2
    if col.startswith("rating"):
        return 1
    return 2


def _worst(statuses: Any) -> str:
    order = ("inside", "near", "beyond")
    return max(statuses, key=order.index, default="inside")


def _summary(result: StudyResult, rows: list[dict[str, Any]], metrics: dict[str, Any]) -> str:
    conds, labels = result.conditions, result.mts_labels
    by = {(r["condition"], r["mts"]): r for r in rows}
    best = {c: result.best_mts(c) for c in conds}
    overall = result.best_mts(None)
    out = ['<div class="wide"><table id="summary">',
           '<tr><th class="l" rowspan="2">MTS</th>'
           f'<th colspan="{len(conds) + 1}">VMPE [%] (lower is better)</th>'
           f'<th colspan="{len(conds) + 1}">mean correlation ρ [-]</th>'
           '<th rowspan="2">limits (peak use [%], all conditions)</th></tr><tr>']
    for _ in range(2):
        out += [f"<th>{escape(c)}</th>" for c in conds] + ["<th>mean</th>"]
    out.append("</tr>")
    for lab in labels:
        cells = [f'<tr data-mts="{escape(lab)}"><td class="l">{escape(lab)}</td>']
        for key, nd in (("vmpe_nrmse_percent", 2), ("correlation_mean", 3)):
            vals = []
            for c in conds:
                v = by[(c, lab)][key]
                vals.append(v)
                cls = "best" if key == "vmpe_nrmse_percent" and best[c] == lab else ""
                cells.append(_td(v, nd, key, cls).replace(
                    "<td", f'<td data-condition="{escape(c)}"', 1))
            finite = [v for v in vals if v is not None]
            mean = float(np.mean(finite)) if finite else None
            cls = "best" if key == "vmpe_nrmse_percent" and overall == lab else ""
            cells.append(_td(mean, nd, f"{key}_mean", cls))
        peaks = [by[(c, lab)]["max_limit_use_percent"] for c in conds]
        peaks = [p for p in peaks if p is not None]
        peak = max(peaks) if peaks else None
        status = _worst(by[(c, lab)]["limit_status"] for c in conds)
        cells.append(f'<td class="{_STATUS_CLASS[status]}" data-key="limit_status" '
                     f'data-value="{status}" data-peak="{"null" if peak is None else repr(peak)}">'
                     f"{_STATUS_TEXT[status]} ({_num(peak, 1)})</td>")
        out.append("".join(cells) + "</tr>")
    out.append("</table></div>")
    items = "".join(f"<li>{escape(c)}: <b>{escape(str(best[c]))}</b></li>" for c in conds)
    out.append(f'<p id="best">Best MTS (lowest VMPE) per condition:</p><ul>{items}</ul>')
    out.append(f"<p>Best MTS over all conditions (lowest mean VMPE): <b>{escape(str(overall))}"
               "</b>.</p>")
    beyond = [f"{r['condition']} × {r['mts']}" for r in rows if r["limit_status"] == "beyond"]
    near = [f"{r['condition']} × {r['mts']} ({_num(r['max_limit_use_percent'], 1)} %)"
            for r in rows if r["limit_status"] == "near"]
    lim = metrics.get("near_limit_percent", NEAR_LIMIT_PERCENT)
    if beyond:
        out.append('<p id="limits" class="bad">Limits exceeded (envelope or actuator stroke) in: '
                   f"{escape(', '.join(beyond))}.</p>")
    if near:
        out.append(f'<p id="limits-near" class="near">Near the limit (peak use above {lim:g} % '
                   f"of an envelope limit or the actuator stroke) in: {escape(', '.join(near))}."
                   "</p>")
    if not beyond and not near:
        out.append(f'<p id="limits" class="ok">Every run stayed inside the motion envelope and '
                   f"the actuator stroke, with every peak use at or below {lim:g} %.</p>")
    out.append(f'<p class="note">VMPE axes: {escape(", ".join(result.axes))}. Platform: '
               f"{escape(result.platform.name)}.</p>")
    excluded = {r["condition"]: r.get("axes_excluded") for r in rows if r.get("axes_excluded")}
    if excluded:  # cuetune.metrics.excluded_axes: the same for every MTS of a record
        items = "; ".join(f"{c}: {a}" for c, a in excluded.items())
        out.append(f'<p id="axes-excluded" class="note">Left out of the VMPE mean (the '
                   "aircraft's perceived range, without the 0.5 % extreme samples at each end, "
                   f"is below {EXCLUDE_FACTOR:g}× the perception threshold): "
                   f"{escape(items)}.</p>")
    return "\n".join(out)


def _metrics_table(rows: list[dict[str, Any]]) -> str:
    cols = [c for c in rows[0] if c not in ("condition", "mts")]
    head = ('<tr><th class="l">condition</th><th class="l">MTS</th>'
            + "".join(f"<th>{escape(c)}</th>" for c in cols) + "</tr>")
    body = []
    for r in rows:
        cells = "".join(_td(r[c], _digits(c), c) for c in cols)
        body.append(f'<tr data-condition="{escape(r["condition"])}" data-mts="{escape(r["mts"])}">'
                    f'<td class="l">{escape(r["condition"])}</td>'
                    f'<td class="l">{escape(r["mts"])}</td>{cells}</tr>')
    return ('<p class="note">Units in the column names: RMSE in m/s² (surge, sway, heave) and '
            "deg/s (roll, pitch, yaw); NRMSE and uses in % (100 = at the limit); times in s; "
            "max_limit_use_percent is the largest use of any limit, limit_status its flag "
            f"(near the limit above {NEAR_LIMIT_PERCENT:g} %, beyond above 100 %). "
            "The same rows are in <code>metrics.csv</code> and <code>metrics.json</code>.</p>"
            f'<div class="wide"><table id="metrics">{head}{"".join(body)}</table></div>')


def coefficient_rows(result: StudyResult) -> list[tuple[str, str, list[float | str]]]:
    """The coefficients of every MTS: (name, unit, values per MTS), tuned k and wn first; a
    drive of another family has "—" (its parameters are in :func:`family_parameter_rows`)."""
    cwa = [m if f == "cwa" else None for m, f in zip(result.mts, result.families, strict=True)]

    def per(get: Any) -> list[float | str]:
        return [get(m) if m is not None else "—" for m in cwa]

    rows: list[tuple[str, str, list[float | str]]] = []
    for c in CHANNELS:
        rows.append((f"{c}.k", "-", per(lambda m, c=c: m.channel(c).k)))
        rows.append((f"{c}.wn", "rad/s", per(lambda m, c=c: m.channel(c).wn)))
    for c in CHANNELS:
        rows.append((f"{c}.zeta", "-", per(lambda m, c=c: m.channel(c).zeta)))
    for c in TRANSLATIONAL + ROTATIONAL:
        rows.append((f"{c}.wb", "rad/s", per(lambda m, c=c: m.channel(c).wb)))
    rows.append(("tilt rate limit", "deg/s", per(lambda m: m.tilt.rate_limit_deg_s)))
    rows.append(("tilt acceleration limit", "deg/s²",
                 per(lambda m: m.tilt.accel_limit_deg_s2)))
    for ax in TRANSLATIONAL + ROTATIONAL:
        vals: list[float | str] = []
        for m in cwa:
            lim = getattr(m.limits, ax) if m is not None else None
            if m is None:
                vals.append("—")
            elif not m.limits.enabled or lim is None or lim.kind == "none":
                vals.append("none")
            else:
                level = lim.level_m_s2 if ax in TRANSLATIONAL else lim.level_deg_s
                vals.append(f"{lim.kind} {level:g}")
        if any(v not in ("none", "—") for v in vals):
            rows.append((f"{ax} input limiter", "m/s²" if ax in TRANSLATIONAL else "deg/s",
                         vals))
    return rows


def family_parameter_rows(result: StudyResult) -> list[tuple[str, str, list[float | str]]]:
    """The parameters and settings of the study's drives of other families: (``family.name``,
    unit, values per MTS label; "" where the column is not of that family)."""
    rows: list[tuple[str, str, list[float | str]]] = []
    fams = list(dict.fromkeys(f for f in result.families if f != "cwa"))
    for fam in fams:
        drives = [m if f == fam else None
                  for m, f in zip(result.mts, result.families, strict=True)]
        first = next(d for d in drives if d is not None)
        for spec in first.SPECS:
            rows.append((f"{fam}.{spec.name}", spec.unit,
                         [d.value(spec.name) if d is not None else "" for d in drives]))
        for key in first.settings:
            rows.append((f"{fam}.settings.{key}", "-",
                         [str(d.settings[key]) if d is not None else "" for d in drives]))
    return rows


def _table_rows(rows: list[tuple[str, str, list[float | str]]]) -> list[str]:
    body = []
    for name, unit, vals in rows:
        cells = "".join(
            (_td(v, 4, name) if isinstance(v, float | int) else
             f'<td data-key="{escape(name)}">{escape(v)}</td>') for v in vals)
        body.append(f'<tr><td class="l">{escape(name)}</td><td class="l">{escape(unit)}</td>'
                    f"{cells}</tr>")
    return body


def _coefficients(result: StudyResult) -> str:
    head = ('<tr><th class="l">coefficient</th><th class="l">unit</th>'
            + "".join(f"<th>{escape(lab)}</th>" for lab in result.mts_labels) + "</tr>")
    body = _table_rows(coefficient_rows(result))
    src = "".join(f"<li>{escape(lab)}: {escape(str(s))}</li>"
                  for lab, s in zip(result.mts_labels, result.mts_sources, strict=False))
    fam = ""
    if any(f != "cwa" for f in result.families):
        fam_head = ('<tr><th class="l">parameter</th><th class="l">unit</th>'
                    + "".join(f"<th>{escape(lab)} ({escape(f)})</th>" for lab, f in
                              zip(result.mts_labels, result.families, strict=True)) + "</tr>")
        fam = (f'<p>Motion drives of other families (docs/mda.md): their parameters and '
               f'settings.</p><div class="wide"><table id="family-parameters">{fam_head}'
               f'{"".join(_table_rows(family_parameter_rows(result)))}</table></div>')
    return (f'<div class="wide"><table id="coefficients">{head}{"".join(body)}</table></div>'
            '<p class="note">High-pass k s²/(s² + 2ζωn s + ωn²) · s/(s + ωb) (ωb = 0: 2nd '
            "order); tilt low-pass k ωn²/(s² + 2ζωn s + ωn²). The 16 tuned coefficients are "
            f"the first 16 rows.</p>{fam}<p>Sources:</p><ul>{src}</ul>")


def _ratings(result: StudyResult, metrics: dict[str, Any]) -> str:
    summ = metrics.get("ratings") or {}
    if not summ:
        return ""
    rows, bands = [], []
    for scale, d in summ.items():
        c = d["correlations"]
        rows.append(f"<tr><td class='l'>{scale}</td><td>{c['n']}</td>"
                    f"{_td(c['pearson_r'], 3, 'pearson_r')}{_td(c['pearson_p'], 3, 'pearson_p')}"
                    f"{_td(c['spearman_rho'], 3, 'spearman_rho')}"
                    f"{_td(c['spearman_p'], 3, 'spearman_p')}</tr>")
        if d["bands"]:
            items = "".join(f"<li>{b['lowest']:g}–{b['highest']:g}: {escape(b['meaning'])}</li>"
                            if b["highest"] > b["lowest"] else
                            f"<li>{b['lowest']:g}: {escape(b['meaning'])}</li>"
                            for b in d["bands"])
            bands.append(f"<p>{scale} decision-tree bands (shaded in the figure):</p>"
                         f"<ul>{items}</ul>")
        else:
            bands.append(f"<p class='note'>{scale}: no decision-tree bands are drawn (the seed "
                         "does not give the scale's decision tree in its text).</p>")
    return ('<h2 id="ratings">Ratings</h2><table id="rating-correlations"><tr><th class="l">'
            "scale</th><th>n</th><th>Pearson r</th><th>p</th><th>Spearman ρ</th><th>p</th></tr>"
            + "".join(rows) + "</table><p class='note'>Correlation of VMPE with the rating "
            "(both lower = better, so a positive correlation is agreement); undefined with fewer "
            "than 3 rated runs or no spread.</p>" + "".join(bands))


_CONTROL_NAMES = ("lateral_cyclic", "longitudinal_cyclic", "collective", "pedal")


def _runs_section(result: StudyResult, metrics: dict[str, Any]) -> str:
    runs = [r for r in metrics.get("runs", [])
            if r["station_keeping"] is not None or r["control_range_percent"] is not None]
    if not runs:
        return ""
    trial = result.is_trial
    vmpe = {(r["condition"], r["mts"]): r["vmpe_nrmse_percent"] for r in metrics["rows"]}
    ctrls = [c for c in _CONTROL_NAMES if any(c in (r["control_range_percent"] or {})
                                              for r in runs)]
    head = ('<tr><th class="l">condition</th><th class="l">'
            + ("MTS flown" if trial else "run") + "</th>"
            + ("<th>rating</th><th>VMPE [%]</th>" if trial else "")
            + "<th>MTE 2 [s]</th><th>distance from spot, RMS [m]</th><th>max [m]</th>"
            "<th>height range [m]</th>"
            + "".join(f"<th>{escape(c.replace('_', ' '))} range [% of travel]</th>"
                      for c in ctrls) + "</tr>")
    body = []
    for r in runs:
        sk = r["station_keeping"] or {}
        cr = r["control_range_percent"] or {}
        who = r["mts"] if trial else r["kind"]
        rating = (f"{r['rating']:g} {r['scale']}" if r.get("rating") is not None else "—")
        cells = [f'<td class="l">{escape(r["condition"])}</td><td class="l">{escape(who)}</td>']
        if trial:
            cells.append(f'<td class="nw">{escape(rating)}</td>'
                         + _td(vmpe.get((r["condition"], r["mts"])), 2, "vmpe_nrmse_percent"))
        for key, nd in (("duration_s", 1), ("horizontal_rms_m", 3), ("horizontal_max_m", 3),
                        ("h_range_m", 3)):
            cells.append(_td(sk.get(key), nd, key))
        cells += [_td(cr.get(c), 2, c) for c in ctrls]
        body.append(f'<tr data-condition="{escape(r["condition"])}" '
                    f'data-mts="{escape(str(r["mts"]))}">{"".join(cells)}</tr>')
    note = ("Each run was flown with its MTS; the numbers are of MTE 2 (station keeping)."
            if trial else
            "One run per condition serves every MTS (the offline assessment replays it through "
            "each MTS), so these numbers do not depend on the MTS: they describe the "
            + ("pilot-model runs" if all(r["kind"] == "pilot-model" for r in runs)
               else "recorded runs") + ", not a flight trial.")
    return ('<h2 id="runs-section">Station keeping and control activity (MTE 2)</h2>'
            f'<p class="note">{note} Distance from the spot: √(x² + y²) of the c.g. over the '
            "landing spot; ranges are max − min; controls in % of their full travel. The same "
            "numbers are under <code>runs</code> in <code>metrics.json</code>.</p>"
            f'<div class="wide"><table id="runs">{head}{"".join(body)}</table></div>')


def _notes_section(result: StudyResult, metrics: dict[str, Any]) -> str:
    """What ``assess`` noted on each record (``notes`` in ``metrics.json``): a note every MTS
    shares once per condition, the others under their MTS."""
    notes = metrics.get("notes") or {}
    if not any(n for by_mts in notes.values() for n in by_mts.values()):
        return ""
    parts = []
    for cond, by_mts in notes.items():
        lists = list(by_mts.values())
        common = [n for n in (lists[0] if lists else []) if all(n in x for x in lists)]
        items = [f"<li>{escape(n)}</li>" for n in common]
        for mts, ns in by_mts.items():
            items += [f"<li><b>{escape(mts)}</b>: {escape(n)}</li>" for n in ns
                      if n not in common]
        if items:
            parts.append(f'<h3 data-condition="{escape(cond)}">{escape(cond)}</h3>'
                         f'<ul class="assess-notes" data-condition="{escape(cond)}">'
                         + "".join(items) + "</ul>")
    return ('<h2 id="notes-section">Notes from the assessment</h2>'
            '<p class="note">What <code>cuetune assess</code> says about each record; an axis '
            "whose NRMSE is called unreliable still enters the headline VMPE above. The same "
            "notes are under <code>notes</code> in <code>metrics.json</code>.</p>"
            + "".join(parts))


def _phase_section(result: StudyResult, metrics: dict[str, Any]) -> str:
    """The per-MTE table: VMPE per MTS per task phase of each record that has phases."""
    rows = metrics.get("phase_vmpe") or []
    if not rows:
        return ""
    from ..metrics import VMPE_KINDS

    unit = VMPE_KINDS[metrics["vmpe_kind"]][1].replace("^2", "²")
    mtss = list(metrics["mts"])
    by: dict[tuple[str, str], dict[str, dict[str, Any]]] = {}
    for r in rows:
        by.setdefault((r["condition"], r["phase"]), {})[r["mts"]] = r
    head = ('<tr><th class="l">condition</th><th class="l">phase</th><th>duration [s]</th>'
            + "".join(f"<th>{escape(m)} VMPE [{escape(unit)}]</th>" for m in mtss)
            + '<th class="l">notes (aircraft motion in the phase)</th></tr>')
    body = []
    for (cond, phase), per in by.items():
        first = next(iter(per.values()))
        vals = {m: per[m]["vmpe"] for m in mtss if m in per}
        finite = [v for v in vals.values() if v is not None]
        best = min(finite) if finite else None
        cells = [f'<td class="l">{escape(cond)}</td><td class="l">{escape(phase)}</td>',
                 _td(first["duration_s"], 1, "duration_s")]
        cells += [_td(vals.get(m), 2, "vmpe", "best" if vals.get(m) == best and
                      len(finite) > 1 else "") for m in mtss]
        cells.append(f'<td class="l">{escape("; ".join(first["notes"])) or "—"}</td>')
        body.append(f'<tr data-condition="{escape(cond)}" data-phase="{escape(phase)}">'
                    + "".join(cells) + "</tr>")
    return ('<h2 id="phase-section">VMPE per task phase (MTE)</h2>'
            '<p class="note">Each run assessed once through every phase (the cueing and the '
            "perception filters run on as flown); each phase's VMPE is the error over that "
            "phase's samples, its NRMSE normalised by the aircraft's perceived range within "
            "the phase. <code>--phase NAME</code> instead assesses the phase alone, the "
            "filters starting at rest at its first sample. The same numbers are under "
            "<code>phase_vmpe</code> in <code>metrics.json</code>.</p>"
            f'<div class="wide"><table id="phase-vmpe">{head}{"".join(body)}</table></div>')


def _provenance(result: StudyResult, command_line: str | None) -> str:
    import numpy as _np

    items = [
        ("cuetune version", __version__),
        ("command line", command_line or "(Python API)"),
        ("created (UTC)", result.created),
        ("study file", str(result.study_path) if result.study_path else "(none)"),
        ("platform", f"{result.platform.name} ({result.platform_source}); "
                     f"{result.platform.source}"),
        ("perception thresholds", f"surge/sway/heave {result.thresholds.surge_m_s2:g}/"
                                  f"{result.thresholds.sway_m_s2:g}/"
                                  f"{result.thresholds.heave_m_s2:g} m/s², roll/pitch/yaw "
                                  f"{result.thresholds.roll_rad_s:g}/"
                                  f"{result.thresholds.pitch_rad_s:g}/"
                                  f"{result.thresholds.yaw_rad_s:g} rad/s "
                                  f"({result.thresholds.source})"),
        ("Python / numpy", f"{sys.version.split()[0]} / {_np.__version__} on "
                           f"{_platform.platform()}"),
        ("package versions", versions_line()),
    ]
    out = ['<table id="provenance-table">']
    out += [f'<tr><th class="l">{escape(k)}</th><td class="l"><code>{escape(v)}</code></td></tr>'
            for k, v in items]
    out.append("</table><h3>Records</h3>")
    trial = result.is_trial
    out.append('<div class="wide"><table id="records"><tr><th class="l">condition</th>'
               + ('<th class="l">MTS flown</th>' if trial else "")
               + '<th class="l">file</th><th>samples</th><th>rate [Hz]</th><th>duration [s]</th>'
               '<th class="l">SHA-256</th><th class="l">key facts</th></tr>')
    details = []
    for k, run in enumerate(result.runs):
        rec = run.record
        if run.source is not None:
            what = (f'<span title="{escape(str(run.source))}">{escape(run.source.name)}</span>')
        else:
            what = "(in memory; hash of the arrays t, f, ω, ω̇)"
        sha = run.sha256
        facts = "; ".join(f"{escape(key)} {escape(_fact(rec.meta[key]))}"
                          for key in _KEY_FACTS if key in rec.meta)
        po = rec.pilot_offset
        facts += (("; " if facts else "") + "pilot offset ("
                  + ", ".join(f"{float(v):.3g}" for v in po.vector_m)
                  + f") m from {escape(po.source)}")
        out.append(f'<tr><td class="l">{escape(run.condition)}</td>'
                   + (f'<td class="l">{escape(str(run.mts))}</td>' if trial else "")
                   + f'<td class="l">{what}</td>'
                   f"<td>{rec.n}</td><td>{rec.rate_hz:.6g}</td><td>{rec.duration:.2f}</td>"
                   f'<td class="l"><code class="sha256" title="{sha}">{sha[:12]}…</code>'
                   f'<span hidden class="sha256-full">{sha}</span></td>'
                   f'<td class="l">{facts or "—"}</td></tr>')
        meta = json.dumps(_safe(rec.meta), indent=1, ensure_ascii=False, default=str)
        if len(meta) > 20000:
            meta = meta[:20000] + "\n… (truncated)"
        label = run.condition + (f" × {run.mts}" if run.mts is not None else "")
        full = str(run.source) if run.source is not None else "(in memory)"
        details.append(f'<details id="record-meta-{k}"><summary>{escape(label)}: '
                       f"{escape(rec.name)}, full path, SHA-256 and metadata</summary>"
                       f"<p><code>{escape(full)}</code><br>SHA-256 <code>{sha}</code></p>"
                       f"<pre>{escape(meta)}</pre></details>")
    out.append("</table></div>")
    out.append('<p class="note">Full metadata of each record (click to open):</p>')
    out += details
    return "\n".join(out)


#: record metadata shown in the records table (all of it is in the collapsed details)
_KEY_FACTS = ("source", "scenario", "aircraft", "wind_kt", "severity", "seed", "format")


def _fact(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:g}"
    text = str(v)
    return text if len(text) <= 60 else "…" + text[-59:]


def _safe(obj: Any) -> Any:
    from ..records import _jsonable

    return _jsonable(obj)


def _figure_html(sf: StudyFigure) -> str:
    if sf.png is None:
        import io

        buf = io.BytesIO()
        sf.figure.savefig(buf, format="png", dpi=110)
        sf.png = buf.getvalue()
    b64 = base64.b64encode(sf.png).decode("ascii")
    return (f'<figure id="fig-{escape(sf.key)}"><h3>{escape(sf.title)}</h3>'
            f'<img alt="{escape(sf.title)}" src="data:image/png;base64,{b64}">'
            f"<figcaption>{escape(sf.caption)} (Files: <code>figures/{escape(sf.key)}.png"
            f"</code>, <code>.svg</code>.)</figcaption></figure>")


def render_report(result: StudyResult, figures: Sequence[StudyFigure],
                  metrics: dict[str, Any], command_line: str | None = None) -> str:
    """The report as one HTML string.

    Parameters
    ----------
    result : StudyResult
    figures : the figures from :func:`cuetune.report.figures.study_figures` (PNG embedded)
    metrics : the ``metrics.json`` content (:func:`cuetune.study.metrics_json`); the tables
        are built from it so that they agree with the file
    command_line : shown in the provenance
    """
    rows = metrics["rows"]
    toc = ['<li><a href="#summary-section">Summary</a></li>']
    if metrics.get("phase_vmpe"):
        toc.append('<li><a href="#phase-section">VMPE per task phase (MTE)</a></li>')
    if any(n for by_mts in (metrics.get("notes") or {}).values() for n in by_mts.values()):
        toc.append('<li><a href="#notes-section">Notes from the assessment</a></li>')
    toc += [f'<li><a href="#fig-{escape(f.key)}">{escape(f.title)}</a></li>' for f in figures]
    toc += ['<li><a href="#metrics-section">All metrics</a></li>',
            '<li><a href="#coefficients-section">MTS coefficients</a></li>']
    if any(r["station_keeping"] is not None or r["control_range_percent"] is not None
           for r in metrics.get("runs", [])):
        toc.append('<li><a href="#runs-section">Station keeping and control activity</a></li>')
    if metrics.get("ratings"):
        toc.append('<li><a href="#ratings">Ratings</a></li>')
    toc.append('<li><a href="#provenance">Provenance</a></li>')
    desc = f"<p>{escape(result.description)}</p>" if result.description else ""
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>{escape(result.name)}: cuetune study</title><style>{_CSS}</style></head><body>",
        f"<h1>{escape(result.name)}</h1>",
        f'<p class="note">cuetune {escape(__version__)} study: {len(result.conditions)} '
        f"condition(s) × {len(result.mts_labels)} Motion Tuning Set(s) on "
        f"{escape(result.platform.name)}, {escape(result.created)}.</p>{desc}",
        f"<nav><ul>{''.join(toc)}</ul></nav>",
        '<h2 id="summary-section">Summary</h2>',
        _summary(result, rows, metrics),
        _phase_section(result, metrics),
        _notes_section(result, metrics),
        '<h2 id="figures">Figures</h2>',
        *(_figure_html(f) for f in figures),
        '<h2 id="metrics-section">All metrics</h2>',
        _metrics_table(rows),
        '<h2 id="coefficients-section">MTS coefficients</h2>',
        _coefficients(result),
        _runs_section(result, metrics),
        _ratings(result, metrics),
        '<h2 id="provenance">Provenance</h2>',
        _provenance(result, command_line),
        "</body></html>",
    ]
    return "\n".join(p for p in parts if p) + "\n"


def append_section(report: Any, fragment: str, anchor: str, title: str) -> Any:
    """Add ``fragment`` (HTML) to the end of a written report, with a link at its top.

    The report stays one self-contained file (``demo`` puts Phase I into the Phase II report
    this way); written atomically.
    """
    from pathlib import Path

    from ..fileio import write_text_atomically

    path = Path(report)
    text = path.read_text(encoding="utf-8")
    end = text.rfind("</body>")
    if end < 0:
        raise ValueError(f"{path}: not a cuetune report (no </body>)")
    link = f"<p><a href='#{escape(anchor)}'>{escape(title)}</a> (below)</p>"
    body = text.find("<body>")
    head_end = text.find("</h1>", body) + len("</h1>") if body >= 0 and "</h1>" in text else -1
    if head_end > 0:  # right under the report's title
        text = text[:head_end] + link + text[head_end:]
        end = text.rfind("</body>")
    section = f"<section id='{escape(anchor)}'>{fragment}</section>"
    return write_text_atomically(path, text[:end] + section + text[end:])
