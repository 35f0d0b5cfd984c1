"""The paper-style figures of a study (matplotlib, Agg canvas, no pyplot state).

Each function takes a :class:`cuetune.study.StudyResult` and returns a
:class:`matplotlib.figure.Figure`; :func:`study_figures` builds all of them, each wrapped in a
:class:`StudyFigure` with its file stem, title and one-line caption. Figure numbers in the
docstrings refer to the seed paper.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..frames import G0
from ..metrics import AXES, DOFS, KINDS, NEAR_LIMIT_PERCENT
from ..perception import OTOLITH
from ..study import rating_correlations

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from ..study import StudyResult

#: figure resolution of the PNG files [dots per inch]
PNG_DPI = 110
_COND_COLOURS = ("#4c72b0", "#dd8452", "#55a868", "#c44e52", "#8172b3", "#937860", "#da8bc3",
                 "#8c8c8c", "#ccb974", "#64b5cd")
_MTS_COLOURS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2",
                "#17becf", "#7f7f7f", "#bcbd22")
_MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*", "h", "<")
_AXIS_TITLE = {"surge": "Surge (x)", "sway": "Sway (y)", "heave": "Heave (z)",
               "roll": "Roll (p)", "pitch": "Pitch (q)", "yaw": "Yaw (r)"}


@dataclass
class StudyFigure:
    """A figure of the report with its file stem, title and caption."""

    key: str
    title: str
    caption: str
    figure: Any
    png: bytes | None = None
    svg: str | None = None


def _figure(w: float, h: float) -> Figure:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(w, h), layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def save_figure(sf: StudyFigure, stem: Path) -> tuple[Path, Path]:
    """Write ``stem.png`` and ``stem.svg``; keep the PNG bytes and SVG text on ``sf``."""
    import io

    png, svg = stem.with_suffix(".png"), stem.with_suffix(".svg")
    buf = io.BytesIO()
    sf.figure.savefig(buf, format="png", dpi=PNG_DPI)
    sf.png = buf.getvalue()
    png.write_bytes(sf.png)
    # the PNG fixed the layout: the SVG reuses it instead of solving it again (half the time)
    sf.figure.set_layout_engine("none")
    sbuf = io.StringIO()
    sf.figure.savefig(sbuf, format="svg")
    sf.svg = sbuf.getvalue()
    svg.write_text(sf.svg, encoding="utf-8")
    return png, svg


def _mts_colour(result: StudyResult, label: str) -> str:
    """One colour per MTS across the figures (the OMCT plot's palette)."""
    return _MTS_COLOURS[result.mts_labels.index(label) % len(_MTS_COLOURS)]


def _merged_legend(axes: Any) -> tuple[list, list]:
    """Legend handles and labels of several axes, each label once."""
    seen: dict[str, Any] = {}
    for ax in np.atleast_1d(axes):
        for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
            seen.setdefault(lab, h)
    return list(seen.values()), list(seen.keys())


def _short(label: str, n: int = 18) -> str:
    return label if len(label) <= n else label[: n - 1] + "…"


#: the groups of the VMPE bars that show the achievable optimum U and the lower bound L
#: (issue 21)
OPTIMUM_LABEL = "achievable optimum"
LOWER_BOUND_LABEL = "lower bound"


# ----- 1, 2: bars per MTS per condition -----------------------------------------------------
def plot_metric_bars(result: StudyResult, column: str, ylabel: str, title: str,
                     fmt: str = "{:.1f}") -> Figure:
    """Bars of one metric per MTS (groups) and condition (colours), and the mean over the
    conditions as an outlined, hatched bar at the end of each group (seed Figs 12, 13).

    Parameters
    ----------
    result : StudyResult
    column : a column of ``result.metrics`` (e.g. ``"vmpe_nrmse_percent"``)
    ylabel, title : axis label (with unit) and title
    fmt : format of the value labels
    """
    table = result.pivot(column)
    if column == "vmpe_nrmse_percent":  # issue 21: U and L beside the MTSs
        if result.bounds:
            table.loc[OPTIMUM_LABEL] = [result.bounds.get(c, np.nan) for c in table.columns]
        if result.lower_bounds:
            table.loc[LOWER_BOUND_LABEL] = [result.lower_bounds.get(c, np.nan)
                                            for c in table.columns]
    n_m, n_c = table.shape
    show_mean = n_c > 1
    slots = n_c + (1 if show_mean else 0)
    fig = _figure(min(12.0, max(6.0, 1.1 + 0.5 * n_m * (slots + 0.6))), 4.6)
    ax = fig.add_subplot()
    group = min(0.84, 0.25 + 0.2 * slots)  # a lone bar need not fill its whole slot
    width = group / slots
    x = np.arange(n_m)
    fs = 8 if slots * n_m <= 20 else 7

    def labels(bars, vals):
        texts = ax.bar_label(bars, labels=[fmt.format(v) if math.isfinite(v) else "n/a"
                                           for v in vals], fontsize=fs, padding=2)
        for tx in texts:
            tx.set_bbox({"facecolor": "white", "edgecolor": "none", "pad": 0.4, "alpha": 0.85})

    for j, cond in enumerate(table.columns):
        vals = table[cond].to_numpy(dtype=float)
        bars = ax.bar(x - group / 2 + width * (j + 0.5), np.nan_to_num(vals), width * 0.92,
                      color=_COND_COLOURS[j % len(_COND_COLOURS)], label=cond, zorder=2)
        labels(bars, vals)
    if show_mean:
        mean = table.mean(axis=1, skipna=True).to_numpy(dtype=float)
        bars = ax.bar(x - group / 2 + width * (n_c + 0.5), np.nan_to_num(mean), width * 0.92,
                      facecolor="white", edgecolor="k", hatch="///", lw=1.0, zorder=2,
                      label="mean over conditions")
        labels(bars, mean)
    ax.set_xticks(x, [_short(m) for m in table.index])
    ax.set_xlabel("Motion Tuning Set")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    vals_all = table.to_numpy(dtype=float)
    top = np.nanmax(vals_all) if np.isfinite(vals_all).any() else 1.0
    ax.set_ylim(0.0, max(top, 1e-9) * 1.18)
    ax.grid(True, axis="y", color="0.85", zorder=0)
    ax.legend(title="Condition", fontsize=9, ncols=min(slots, 5), loc="upper left",
              bbox_to_anchor=(0.0, -0.13), frameon=False)
    return fig


def plot_nrmse_axes(result: StudyResult) -> Figure:
    """NRMSE of the perceived motion per axis (Eqns 12, 13) per MTS, one panel per condition."""
    n_c, n_m = len(result.conditions), len(result.mts_labels)
    ncols = min(n_c, 3)
    nrows = math.ceil(n_c / ncols)
    fig = _figure(min(12.0, 1.0 + 4.0 * ncols * max(1.0, n_m / 3.0)) if ncols > 1 else 7.5,
                  3.6 * nrows + 0.9)
    axs = fig.subplots(nrows, ncols, squeeze=False, sharey=True)
    m = result.metrics
    width = 0.8 / n_m
    x = np.arange(len(AXES))
    top = 0.0
    for k, cond in enumerate(result.conditions):
        ax = axs[k // ncols, k % ncols]
        for j, lab in enumerate(result.mts_labels):
            row = m[(m["condition"] == cond) & (m["mts"] == lab)].iloc[0]
            vals = np.array([row[f"nrmse_{a}_percent"] for a in AXES], dtype=float)
            top = max(top, float(np.nanmax(vals)) if np.isfinite(vals).any() else 0.0)
            ax.bar(x - 0.4 + width * (j + 0.5), np.nan_to_num(vals), width * 0.92,
                   color=_mts_colour(result, lab), label=lab, zorder=2)
        ax.set_xticks(x, [a for a in AXES], fontsize=9)
        for lab in ax.get_xticklabels():
            if lab.get_text() in result.axes:
                lab.set_fontweight("bold")
        ax.set_title(f"Condition {cond}", fontsize=11)
        ax.grid(True, axis="y", color="0.88", zorder=0)
        if k % ncols == 0:
            ax.set_ylabel("NRMSE of perceived motion [%]")
    for k in range(n_c, nrows * ncols):
        axs[k // ncols, k % ncols].set_visible(False)
    axs[0, 0].set_ylim(0.0, max(top, 1e-9) * 1.1)
    handles, labels = axs[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=min(n_m, 6), frameon=False,
               title="Motion Tuning Set (axes in the VMPE in bold)", title_fontsize=9)
    fig.suptitle("NRMSE per axis (normalised by the range of the aircraft's perceived signal)",
                 fontsize=11)
    return fig


# ----- 4: perceived motion ------------------------------------------------------------------
def default_pair(result: StudyResult) -> tuple[str, list[str]]:
    """The hardest condition (most intense aircraft motion, see
    :meth:`cuetune.study.StudyResult.motion_intensity`) and the first and last MTS."""
    labels = result.mts_labels
    pair = [labels[0]] if len(labels) == 1 else [labels[0], labels[-1]]
    return result.hardest_condition(), pair


def plot_perceived(result: StudyResult, condition: str | None = None,
                   mts: list[str] | None = None) -> Figure:
    """Perceived specific force and angular rate, aircraft vs simulator, six axes (Figs 15, 16).

    One column per MTS; the error between the two is shaded and the perception thresholds are
    dashed. Heave is shown as the change from the 1 g perceived level (the otolith's steady
    response to −g), so that its threshold is comparable.
    """
    dc, dm = default_pair(result)
    condition = condition or dc
    mts = mts or dm
    ncol = len(mts)
    fig = _figure(5.6 * ncol + 0.8, 13.0)
    axs = fig.subplots(6, ncol, squeeze=False, sharex=True, sharey="row")
    thr = result.thresholds.as_array()
    heave_level = OTOLITH.dc_gain * (-G0)
    for c, lab in enumerate(mts):
        s = result.assessment(condition, lab).signals
        t = s["t"].to_numpy()
        for i, a in enumerate(AXES):
            ax = axs[i, c]
            rot = i >= 3
            unit = "rad_s" if rot else "m_s2"
            ac = s[f"ac_perceived_{a}_{unit}"].to_numpy()
            sim = s[f"sim_perceived_{a}_{unit}"].to_numpy()
            if rot:
                ac, sim, th = np.degrees(ac), np.degrees(sim), math.degrees(thr[i])
            else:
                th = thr[i]
                if a == "heave":
                    ac, sim = ac - heave_level, sim - heave_level
            ax.fill_between(t, ac, sim, color="#f4a6a6", alpha=0.6, lw=0, label="error")
            ax.plot(t, ac, color="k", lw=1.0, label="aircraft")
            ax.plot(t, sim, color=_mts_colour(result, lab), lw=1.0, label=f"simulator, {lab}")
            for sgn in (1, -1):
                ax.axhline(sgn * th, color="0.35", ls="--", lw=0.9,
                           label="perception threshold" if sgn > 0 else None)
            ax.grid(True, color="0.9")
            u = "deg/s" if rot else "m/s²"
            what = "ω" if rot else ("Δf" if a == "heave" else "f")
            if c == 0:
                ax.set_ylabel(f"{_AXIS_TITLE[a]}\nperceived {what} [{u}]", fontsize=9)
            if i == 0:
                ax.set_title(f"MTS {lab}", fontsize=11)
        axs[-1, c].set_xlabel("time [s]")
    fig.legend(*_merged_legend(axs[0]), loc="outside lower center", ncols=3 + ncol,
               frameon=False)
    sep = " " if ncol > 1 else "\n"  # one column is too narrow for the title on one line
    fig.suptitle(f"Perceived motion at the pilot's head, condition {condition}:{sep}aircraft vs "
                 "simulator (heave: change from the 1 g level)", fontsize=11)
    return fig


# ----- 5: FFT of the actual motion at the pilot ---------------------------------------------
def amplitude_spectrum(x: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Single-sided amplitude spectrum normalised to true amplitude.

    Parameters
    ----------
    x : (N,) array
    dt : sample interval [s]

    Returns
    -------
    f : (M,) array, Hz (without 0)
    amp : (M,) array, in the unit of ``x``: a sine of amplitude A at a bin frequency gives A.
    """
    x = np.asarray(x, dtype=float)
    n = x.size
    spec = np.fft.rfft(x - x.mean())
    amp = np.abs(spec) / n
    amp[1:] *= 2.0
    if n % 2 == 0:  # the Nyquist bin has no mirror image
        amp[-1] /= 2.0
    f = np.fft.rfftfreq(n, dt)
    return f[1:], amp[1:]


def band_rms_spectrum(x: np.ndarray, dt: float, fraction: int = 6,
                      w_min: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Fractional-octave band RMS of a signal: its amplitude spectrum, smoothed.

    The single-sided power of the FFT (mean removed) is summed over contiguous bands of
    ``1/fraction`` octave; each band gives the RMS of the signal's content in it. The bands
    tile the frequency axis, so the sum of the squares over all bands is the signal's variance
    (Parseval) up to the content below the first band; a sine of amplitude A inside one band
    gives A/√2 there, whatever the record length. Unlike the raw spectrum, whose bins scatter
    by a factor of ten for a random signal, the smoothed one stays a readable line.

    Parameters
    ----------
    x : (N,) array
    dt : sample interval [s]
    fraction : bands per octave (6: 1/6 octave)
    w_min : lowest band edge [rad/s] (default: 2 cycles per record, 4π/(N dt))

    Returns
    -------
    w : (M,) array, rad/s
        Geometric band centres (bands with no FFT bin are left out).
    rms : (M,) array, in the unit of ``x``
    """
    x = np.asarray(x, dtype=float)
    n = x.size
    spec = np.fft.rfft(x - x.mean())
    power = 2.0 * np.abs(spec) ** 2 / n**2  # mean square per bin (a sine: A²/2)
    if n % 2 == 0:
        power[-1] /= 2.0  # the Nyquist bin has no mirror image
    power[0] = 0.0
    w_bins = 2.0 * np.pi * np.fft.rfftfreq(n, dt)
    lo = w_min if w_min is not None else 4.0 * np.pi / (n * dt)
    hi = w_bins[-1]
    n_bands = max(1, int(math.ceil(fraction * math.log2(hi / lo))))
    edges = lo * 2.0 ** (np.arange(n_bands + 1) / fraction)
    idx = np.searchsorted(edges, w_bins, side="right") - 1
    ok = (idx >= 0) & (idx < n_bands)
    sums = np.bincount(idx[ok], weights=power[ok], minlength=n_bands)
    counts = np.bincount(idx[ok], minlength=n_bands)
    keep = counts > 0
    centres = np.sqrt(edges[:-1] * edges[1:])
    return centres[keep], np.sqrt(sums[keep])


#: mathtext symbols of the actual specific force and angular rate per axis
_SYMBOL = {"surge": r"$f_x$", "sway": r"$f_y$", "heave": r"$f_z$",
           "roll": r"$\omega_x$ (p)", "pitch": r"$\omega_y$ (q)", "yaw": r"$\omega_z$ (r)"}


def plot_fft(result: StudyResult, condition: str | None = None,
             mts: list[str] | None = None) -> Figure:
    """Frequency content of the actual specific force and angular rate at the pilot, aircraft
    vs simulator, on the condition's two dominant axes (Fig. 22).

    1/6-octave band RMS (:func:`band_rms_spectrum`) against frequency in rad/s; the dominant
    axes come from :meth:`cuetune.study.StudyResult.dominant_axes` (the record's
    ``dominant_axes`` metadata, else the two largest shares of the perceived motion).
    """
    dc, dm = default_pair(result)
    condition = condition or dc
    mts = mts or dm
    axes, _, _ = result.dominant_axes(condition)
    ncol = len(mts)
    fig = _figure(min(12.0, 5.2 * ncol + 0.8), 3.4 * len(axes) + 1.1)
    axs = fig.subplots(len(axes), ncol, squeeze=False)
    for c, lab in enumerate(mts):
        s = result.assessment(condition, lab).signals
        dt = float(s["t"].iloc[1] - s["t"].iloc[0])
        for r, a in enumerate(axes):
            ax = axs[r, c]
            rot = a in AXES[3:]
            col_name = f"omega_{a}_rad_s" if rot else f"f_{a}_m_s2"
            scale = math.degrees(1.0) if rot else 1.0
            for who, col, lw in (("ac", "k", 1.6), ("sim", _mts_colour(result, lab), 1.3)):
                w, rms = band_rms_spectrum(s[f"{who}_{col_name}"].to_numpy() * scale, dt)
                ax.loglog(w, np.where(rms > 0, rms, np.nan), color=col, lw=lw,
                          marker="o" if who == "ac" else None, ms=2.5,
                          label="aircraft" if who == "ac" else f"simulator, {lab}")
            u = "deg/s" if rot else "m/s²"
            ax.set_ylabel(f"{_AXIS_TITLE[a]}: {_SYMBOL[a]}\nband RMS [{u}]", fontsize=9)
            ax.set_xlabel("frequency ω [rad/s]")
            ax.grid(True, which="major", color="0.85")
            ax.grid(True, which="minor", color="0.94", lw=0.5)
            if r == 0:
                ax.set_title(f"MTS {lab}", fontsize=11)
    fig.legend(*_merged_legend(axs[0]), loc="outside lower center", ncols=1 + ncol,
               frameon=False)
    fig.suptitle(f"Actual specific force and angular rate at the pilot's head, condition "
                 f"{condition}:\n1/6-octave band RMS on the dominant axes", fontsize=11)
    return fig


# ----- 6: actuators -------------------------------------------------------------------------
def plot_actuators(result: StudyResult, condition: str | None = None,
                   mts: list[str] | None = None) -> Figure:
    """Actuator lengths against time with the stroke limits (dashed) and neutral (dotted)."""
    dc, dm = default_pair(result)
    condition = condition or dc
    mts = mts or dm
    ka = result.platform.kernel_arrays()
    ncol = len(mts)
    fig = _figure(5.6 * ncol + 0.8, 4.6)
    axs = fig.subplots(1, ncol, squeeze=False, sharey=True)[0]
    for c, lab in enumerate(mts):
        ax = axs[c]
        s = result.assessment(condition, lab).signals
        t = s["t"].to_numpy()
        for i in range(6):
            ax.plot(t, s[f"leg{i + 1}_m"], lw=1.0, color=f"C{i}", label=f"actuator {i + 1}")
        lo, hi, mid = (float(np.min(ka.leg_min)), float(np.max(ka.leg_max)),
                       float(np.mean(ka.leg_neutral)))
        ax.axhline(hi, color="#c00000", ls="--", lw=1.2, label="stroke limits")
        ax.axhline(lo, color="#c00000", ls="--", lw=1.2)
        ax.axhline(mid, color="0.4", ls=":", lw=1.0, label="neutral")
        pad = 0.06 * (hi - lo)
        ax.set_ylim(lo - pad, hi + pad)
        ax.set_xlabel("time [s]")
        ax.set_title(f"MTS {lab}", fontsize=11)
        ax.grid(True, color="0.9")
    axs[0].set_ylabel("actuator length [m]")
    handles, labels = axs[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=8 if ncol > 1 else 4,
               frameon=False, fontsize=9)
    fig.suptitle(f"Actuator lengths, condition {condition}", fontsize=11)
    return fig


# ----- 7: envelope use ----------------------------------------------------------------------
def plot_envelope(result: StudyResult) -> Figure:
    """Peak use of the motion envelope per DOF (displacement, velocity, acceleration) and of the
    actuator stroke, per MTS, one column per condition; 100 % = at the limit."""
    m = result.metrics
    n_c, n_m = len(result.conditions), len(result.mts_labels)
    fig = _figure(min(12.0, max(7.0, 4.6 * n_c + 0.8)), 9.0 if n_c > 1 else 8.0)
    axs = fig.subplots(3, n_c, squeeze=False, sharey="row")
    groups = list(DOFS)
    width = 0.8 / n_m
    for c, cond in enumerate(result.conditions):
        for r, kind in enumerate(KINDS):
            ax = axs[r, c]
            names = groups + (["stroke"] if kind == "displacement" else [])
            x = np.arange(len(names))
            for j, lab in enumerate(result.mts_labels):
                row = m[(m["condition"] == cond) & (m["mts"] == lab)].iloc[0]
                vals = [row[f"envelope_{d}_{kind}_use_percent"] for d in groups]
                if kind == "displacement":
                    vals.append(row["max_stroke_use_percent"])
                vals = np.array([np.nan if v is None else v for v in vals], dtype=float)
                ax.bar(x - 0.4 + width * (j + 0.5), np.nan_to_num(vals), width * 0.92,
                       color=_mts_colour(result, lab), label=lab, zorder=2)
            ax.axhline(100.0, color="#c00000", ls="--", lw=1.2, zorder=3,
                       label="limit (100 %)")
            ax.axhline(NEAR_LIMIT_PERCENT, color="#d08a00", ls=":", lw=1.2, zorder=3,
                       label=f"near the limit ({NEAR_LIMIT_PERCENT:g} %)")
            ax.set_xticks(x, names, fontsize=8.5)
            ax.grid(True, axis="y", color="0.88", zorder=0)
            if c == 0:
                ax.set_ylabel(f"{kind} use [% of limit]")
            if r == 0:
                ax.set_title(f"Condition {cond}", fontsize=11)
    for r in range(3):
        top = max(110.0, *(p.get_height() for ax in axs[r] for p in ax.patches))
        axs[r, 0].set_ylim(0.0, top * 1.05)
    handles, labels = axs[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=min(n_m + 2, 6),
               frameon=False)
    fig.suptitle("Peak use of the motion envelope per DOF and of the actuator stroke",
                 fontsize=11)
    return fig


# ----- 9: ratings ---------------------------------------------------------------------------
_BAND_COLOURS = ("#cdebc5", "#fde9b0", "#f8c9b4", "#e8a3a3")


def plot_ratings(result: StudyResult) -> Figure | None:
    """Pilot rating against VMPE per scale, on the scale's decision-tree bands (the seed's
    Figs 11, 18, 19). ``None`` when the study has no ratings.

    The rating is on the y axis (1 = best at the bottom) over the shaded bands of
    :data:`cuetune.trial.RATING_BANDS`; colour = MTS, marker = condition; points that would
    coincide (the same rating of the same VMPE) are spread sideways.
    """
    from ..trial import RATING_BANDS, RATING_RANGE

    if result.ratings is None or not len(result.ratings):
        return None
    scales = [s for s in ("HMFR", "OMFR") if f"rating_{s}" in result.metrics]
    fig = _figure(min(12.0, 5.4 * len(scales) + 2.4), 5.0)
    axs = fig.subplots(1, len(scales), squeeze=False)[0]
    m = result.metrics
    for ax, scale in zip(axs, scales, strict=True):
        rng = RATING_RANGE[scale]
        ratings = m[f"rating_{scale}"].to_numpy(float)
        lo_r = rng[0] if rng else float(np.nanmin(ratings)) - 1.0
        hi_r = rng[1] if rng else float(np.nanmax(ratings)) + 1.0
        vmax = float(np.nanmax(m["vmpe_nrmse_percent"].to_numpy(float)))
        for b, (lo, hi, meaning) in enumerate(RATING_BANDS[scale]):
            ax.axhspan(lo - 0.5, hi + 0.5, color=_BAND_COLOURS[b % 4], zorder=0, lw=0)
            ax.text(0.01, (lo + hi) / 2, f"{lo:g}-{hi:g}: {meaning}" if hi > lo else
                    f"{lo:g}: {meaning}", transform=ax.get_yaxis_transform(), ha="left",
                    va="center", fontsize=7.5, color="0.25", zorder=1)
        seen: dict[tuple[float, float], int] = {}
        for lab in result.mts_labels:
            for k, cond in enumerate(result.conditions):
                row = m[(m["mts"] == lab) & (m["condition"] == cond)].iloc[0]
                r = row[f"rating_{scale}"]
                if not math.isfinite(r):
                    continue
                v = float(row["vmpe_nrmse_percent"])
                key = (round(r, 1), round(v / max(vmax, 1e-9) * 40))
                n = seen.get(key, 0)
                seen[key] = n + 1
                # a later coincident point is shown just above or below the first, joined to it
                dy = 0.22 * ((n + 1) // 2) * (1 if n % 2 else -1)
                if n:
                    ax.plot([v, v], [r, r + dy], color="0.3", lw=0.6, zorder=2)
                ax.plot(v, r + dy, ls="none", marker=_MARKERS[k % 10], ms=8,
                        color=_mts_colour(result, lab), mec="k", mew=0.6, zorder=3)
        c = rating_correlations(m["vmpe_nrmse_percent"].to_numpy(float), ratings)
        if c["pearson_r"] is None:
            txt = f"n = {c['n']}: correlation undefined (needs ≥ 3 pairs with spread)"
        else:
            txt = (f"n = {c['n']}, Pearson r = {c['pearson_r']:.2f} (p = {c['pearson_p']:.2g}), "
                   f"Spearman ρ = {c['spearman_rho']:.2f} (p = {c['spearman_p']:.2g})")
        ax.set_ylabel(f"{scale} rating [1 = best]")
        ax.set_xlabel("VMPE [%]")
        ax.set_ylim(lo_r - 0.5, hi_r + 0.5)
        ax.set_xlim(0.0, vmax * 1.15 + 1e-9)
        ax.set_yticks(np.arange(math.ceil(lo_r), math.floor(hi_r) + 1))
        ax.grid(True, color="0.75", lw=0.4, alpha=0.6)
        bands = "decision-tree bands shaded" if RATING_BANDS[scale] else "no bands known"
        ax.set_title(f"{scale} against VMPE ({bands})\n{txt}", fontsize=9.5)
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], ls="none", marker="o", ms=8, color=_mts_colour(result, lab),
                      mec="k", mew=0.6, label=lab) for lab in result.mts_labels]
    handles += [Line2D([], [], ls="none", marker=_MARKERS[k % 10], ms=8, color="0.6", mec="k",
                       mew=0.6, label=cond) for k, cond in enumerate(result.conditions)]
    fig.legend(handles=handles, loc="outside right upper", frameon=False, fontsize=9,
               title="MTS (colour),\ncondition (marker)", title_fontsize=9)
    return fig


# ----- Phase III: trajectories and control activity (Figs 20, 21) ------------------------------
def _run_label(result: StudyResult, run: Any) -> str:
    if run.mts is not None:
        return str(run.mts)
    return "pilot-model run" if run.kind == "pilot-model" else "recorded run"


def _run_colour(result: StudyResult, run: Any, k: int) -> str:
    if run.mts is not None:
        return _mts_colour(result, run.mts)
    return _COND_COLOURS[k % len(_COND_COLOURS)]


def trajectory_runs(result: StudyResult) -> list[Any]:
    """The runs that carry a trajectory (``x_spot, y_spot, h_agl``)."""
    from ..trial import has_trajectory

    return [r for r in result.runs if has_trajectory(r.record)]


def control_runs(result: StudyResult) -> list[Any]:
    """The runs that carry controls and a station-keeping phase."""
    from ..trial import has_controls, station_keeping_mask

    return [r for r in result.runs
            if has_controls(r.record) and station_keeping_mask(r.record) is not None]


def plot_trajectories(result: StudyResult) -> Figure | None:
    """The aircraft's path per condition, MTSs overlaid, with MTE 2 expanded (the seed's
    Fig. 20). ``None`` when no run carries a trajectory.

    Per condition: left, the whole task seen from behind (right of the spot against height
    above ground); right, the station keeping (MTE 2) seen from above, around the spot, on
    equal axes. In a Phase II study one run per condition serves every MTS and is drawn once.
    """
    from ..trial import station_keeping_mask

    runs = trajectory_runs(result)
    if not runs:
        return None
    conds = [c for c in result.conditions if any(r.condition == c for r in runs)]
    shared = not result.is_trial
    rows = 1 if shared else len(conds)
    fig = _figure(11.0, 3.9 * rows + 1.0)
    axs = fig.subplots(rows, 2, squeeze=False, width_ratios=[1.6, 1.0])
    for k, cond in enumerate(conds):
        r_i = 0 if shared else k
        ax_s, ax_t = axs[r_i]
        for run in (r for r in runs if r.condition == cond):
            ex = run.record.extra
            col = _run_colour(result, run, k)
            lab = (f"{cond} ({_run_label(result, run)})" if shared
                   else _run_label(result, run))
            ax_s.plot(ex["y_spot"], ex["h_agl"], color=col, lw=1.2, label=lab)
            mask = station_keeping_mask(run.record)
            if mask is not None:
                ax_s.plot(np.asarray(ex["y_spot"])[mask], np.asarray(ex["h_agl"])[mask],
                          color=col, lw=2.6, alpha=0.45)
                ax_t.plot(np.asarray(ex["y_spot"])[mask], np.asarray(ex["x_spot"])[mask],
                          color=col, lw=1.1, label=lab)
        ax_s.plot([0.0], [0.0], marker="v", color="k", ms=8, ls="none")
        ax_t.plot([0.0], [0.0], marker="+", color="k", ms=14, mew=2.0, ls="none",
                  label="landing spot")
        ax_s.set_xlabel("right of the spot y [m]")
        ax_s.set_ylabel("height above ground h [m]")
        ax_t.set_xlabel("right of the spot y [m]")
        ax_t.set_ylabel("forward of the spot x [m]")
        ax_t.set_aspect("equal", adjustable="datalim")
        ax_s.grid(True, color="0.9")
        ax_t.grid(True, color="0.9")
        where = "all conditions" if shared else f"condition {cond}"
        ax_s.set_title(f"Whole task, {where} (thick: MTE 2)", fontsize=10)
        ax_t.set_title(f"MTE 2 station keeping, {where}: from above", fontsize=10)
    handles, labels = _merged_legend(axs.ravel())
    fig.legend(handles, labels, loc="outside lower center", ncols=min(len(labels), 5),
               frameon=False, fontsize=9)
    what = ("pilot-model runs: one run per condition serves every MTS (not a flight trial)"
            if shared and all(r.kind == "pilot-model" for r in runs) else
            "one recorded run per condition, shared by every MTS" if shared else
            "flight trial: one run per MTS and condition")
    fig.suptitle(f"Aircraft trajectory with the station keeping expanded\n{what}", fontsize=11)
    return fig


def plot_control_activity(result: StudyResult) -> Figure | None:
    """The pilot's controls in MTE 2 (the seed's Fig. 21): cyclic cross-plot per condition and
    the range of every control in % of its travel. ``None`` when no run carries controls and
    a station-keeping phase."""
    from ..trial import control_ranges, controls_percent, station_keeping_mask

    runs = control_runs(result)
    if not runs:
        return None
    conds = [c for c in result.conditions if any(r.condition == c for r in runs)]
    shared = not result.is_trial
    n_panels = 1 if shared else len(conds)
    fig = _figure(min(12.0, 3.4 * n_panels + 5.0), 4.6)
    axs = fig.subplots(1, n_panels + 1, squeeze=False,
                       width_ratios=[1.0] * n_panels + [1.5])[0]
    bars: list[tuple[str, str, dict[str, float], Any]] = []
    for k, cond in enumerate(conds):
        ax = axs[0 if shared else k]
        for run in (r for r in runs if r.condition == cond):
            mask = station_keeping_mask(run.record)
            pc = controls_percent(run.record)
            col = _run_colour(result, run, k)
            lab = (f"{cond} ({_run_label(result, run)})" if shared
                   else _run_label(result, run))
            if "lateral_cyclic" in pc and "longitudinal_cyclic" in pc:
                ax.plot(pc["lateral_cyclic"][mask], pc["longitudinal_cyclic"][mask], color=col,
                        lw=0.9, label=lab)
            bars.append((cond, lab, control_ranges(run.record) or {}, run))
        ax.set_xlabel("lateral cyclic [% of travel]")
        ax.set_ylabel("longitudinal cyclic [% of travel]")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(True, color="0.9")
        ax.set_title("MTE 2, all conditions" if shared else f"MTE 2, condition {cond}",
                     fontsize=10)
    ax = axs[-1]
    ctrls = [c for c in ("lateral_cyclic", "longitudinal_cyclic", "collective", "pedal")
             if any(c in b[2] for b in bars)]
    width = 0.84 / max(len(bars), 1)
    x = np.arange(len(ctrls))
    for j, (cond, lab, rng, run) in enumerate(bars):
        vals = np.array([rng.get(c, np.nan) for c in ctrls])
        hatch = None if shared or len(conds) == 1 else ("", "//", "..", "xx")[
            conds.index(cond) % 4]
        b = ax.bar(x - 0.42 + width * (j + 0.5), np.nan_to_num(vals), width * 0.92,
                   color=_run_colour(result, run, conds.index(cond)), hatch=hatch,
                   edgecolor="k", lw=0.4, zorder=2,
                   label=f"{cond}, {lab}" if not shared else lab)
        if len(bars) <= 6:  # more would collide (the numbers are in the runs table)
            ax.bar_label(b, labels=[f"{v:.1f}" if math.isfinite(v) else "" for v in vals],
                         fontsize=7, padding=1)
    ax.set_xticks(x, [c.replace("_", "\n") for c in ctrls], fontsize=9)
    ax.set_ylabel("range in MTE 2 [% of travel]")
    ax.grid(True, axis="y", color="0.88", zorder=0)
    ax.set_title("Control range (max − min) in MTE 2", fontsize=10)
    tops = [p.get_height() for p in ax.patches]
    ax.set_ylim(0.0, max(tops + [1e-9]) * (1.25 + 0.07 * math.ceil(len(bars) / 2)))
    ax.legend(fontsize=7.5, frameon=False, ncols=2, loc="upper left")
    what = ("pilot-model runs: one run per condition serves every MTS (not a flight trial)"
            if shared and all(r.kind == "pilot-model" for r in runs) else
            "one recorded run per condition, shared by every MTS" if shared else
            "flight trial: one run per MTS and condition")
    fig.suptitle(f"Pilot control activity in the station keeping (MTE 2)\n{what}", fontsize=11)
    return fig


# ----- frequency-domain criteria of every family ----------------------------------------------
def sinacori_points(result: StudyResult) -> list[dict[str, Any]]:
    """Each MTS's Sinacori points: a classical washout's analytic, from its filters
    (:func:`cuetune.criteria.sinacori.sinacori`); another family's simulated at 1 rad/s
    (:func:`cuetune.mda.frequency.drive_sinacori`; an axis without a steady sinusoidal
    response has none)."""
    from ..criteria.sinacori import sinacori
    from ..mda.frequency import drive_sinacori

    return [sinacori(m) if fam == "cwa" else drive_sinacori(m, result.platform)
            for m, fam in zip(result.mts, result.families, strict=True)]


def _sinacori_figure(result: StudyResult) -> Figure:
    from .sinacori_chart import plot_sinacori, plot_sinacori_points

    if all(f == "cwa" for f in result.families):  # as the report always drew it
        return plot_sinacori([m.model_copy(update={"name": lab})
                              for m, lab in zip(result.mts, result.mts_labels, strict=True)])
    names = [lab if fam == "cwa" else f"{lab} ({fam}, simulated)"
             for lab, fam in zip(result.mts_labels, result.families, strict=True)]
    return plot_sinacori_points(sinacori_points(result), names,
                                legend_title="MTS or motion drive")


def _sinacori_caption(result: StudyResult) -> str:
    text = ("Gain and phase distortion of each washout channel at 1 rad/s, with the "
            "fidelity regions (boundaries approximate); every marker at its true "
            "coordinates: markers of MTSs that coincide are drawn concentric, the "
            "first MTS largest.")
    if all(f == "cwa" for f in result.families):
        return text
    return (text + " Classical washout MTSs: analytic, from their filters. The other families "
            "(\"simulated\" in the legend): measured by running a 1-rad/s sine in one DOF at "
            "the rotation centre through the drive to steady state, the platform's angle per "
            "the aircraft's (specific force held at 1 g) or its acceleration per the "
            "aircraft's specific force; for a classical washout this is its rotational and "
            "heave high-pass, and its surge and sway high-pass times (1 - tilt low-pass). An "
            "axis whose response is not a steady sinusoid has no marker; a drive has no tilt "
            "channel.")


#: families whose OMCT the report measures with one multisine run per test: the MPC solves a QP
#: per step, so one run per test and frequency would cost it about half an hour of CPU; at the
#: OMCT's amplitudes its constraints are inactive and it is linear (the fit's residual checks)
MULTISINE_FAMILIES = ("mpc",)


def omct_results(result: StudyResult) -> dict[str, Any]:
    """The OMCT of every MTS by label: a classical washout's analytic (the linearised chain,
    :func:`cuetune.criteria.omct.omct`), another family's simulated through its trajectory
    (:func:`cuetune.mda.frequency.drive_omct`)."""
    from ..criteria.omct import omct
    from ..mda.frequency import drive_omct

    return {lab: (omct(m, result.platform) if fam == "cwa" else
                  drive_omct(m, result.platform,
                             method="multisine" if fam in MULTISINE_FAMILIES else "sines"))
            for m, lab, fam in zip(result.mts, result.mts_labels, result.families,
                                   strict=True)}


def _omct_caption(result: StudyResult) -> str:
    text = ("Objective Motion Cueing Test (analytic, linearised chain) of each MTS; "
            "phases continuous from the low-frequency end.")
    if all(f == "cwa" for f in result.families):
        return text
    return ("Objective Motion Cueing Test of each MTS or drive: classical washout MTSs "
            "analytic (linearised chain, solid); the other families simulated (dashed): each "
            "test's sine (0.5 deg, 0.05 m/s²) run through the drive to steady state, gain and "
            "phase from the Fourier coefficients over whole periods (an MPC: one run per test "
            "with every frequency at once, Schroeder-phased, fitted by least squares; "
            "\"simulated multisine\"); a ringed frequency's response was not steady or not "
            "sinusoidal. Phases continuous along frequency.")


# ----- all ----------------------------------------------------------------------------------
def study_figures(result: StudyResult, condition: str | None = None,
                  mts: list[str] | None = None) -> list[StudyFigure]:
    """Every figure of the report, in order.

    Parameters
    ----------
    result : StudyResult
    condition, mts : the condition and MTSs of the time-history figures (default
        :func:`default_pair`).
    """
    from .omct_plot import plot_omct

    dc, dm = default_pair(result)
    condition, mts = condition or dc, mts or dm
    pair = " and ".join(mts)
    dom, _, dom_src = result.dominant_axes(condition)
    mean_note = ("; hatched bar: mean over conditions" if len(result.conditions) > 1 else "")
    out = [
        StudyFigure("vmpe", "VMPE per MTS and condition",
                    "Total VMPE (Eqn 14, mean NRMSE of the perceived motion over "
                    f"{', '.join(result.axes)}) per MTS and condition{mean_note}. "
                    "Lower is better."
                    + (f" Group \"{OPTIMUM_LABEL}\": the best platform trajectory found by "
                       "offline optimal control from the best MTS, inside the limits at the "
                       "optimiser's margin (cuetune bound); an algorithm may do better."
                       if result.bounds else "")
                    + (f" Group \"{LOWER_BOUND_LABEL}\": the certified lower bound, which no "
                       "motion inside the limits can beat." if result.lower_bounds else ""),
                    plot_metric_bars(result, "vmpe_nrmse_percent", "VMPE [%]",
                                     "Vestibular Motion Perception Error")),
        StudyFigure("nrmse", "NRMSE per axis",
                    "NRMSE of the perceived motion per axis (Eqns 12, 13), per MTS and "
                    "condition; the axes in the VMPE are in bold. Lower is better.",
                    plot_nrmse_axes(result)),
        StudyFigure("correlation", "Mean correlation per MTS and condition",
                    "Pearson correlation ρ [-] between perceived motion in aircraft and "
                    f"simulator, averaged over the VMPE axes{mean_note}. Higher is better "
                    "(1 = identical shape).",
                    plot_metric_bars(result, "correlation_mean", "mean correlation ρ [-]",
                                     "Correlation of perceived motion, aircraft vs simulator",
                                     fmt="{:.2f}")),
        StudyFigure("sinacori", "Sinacori chart", _sinacori_caption(result),
                    _sinacori_figure(result)),
        StudyFigure("perceived", "Perceived motion, aircraft vs simulator",
                    f"Perceived specific force and angular rate on condition {condition} for "
                    f"{pair}; shaded: error; dashed: perception thresholds.",
                    plot_perceived(result, condition, mts)),
        StudyFigure("fft", "Frequency content at the pilot",
                    "1/6-octave band RMS of the actual specific force and angular rate at the "
                    f"pilot's head on condition {condition} for {pair}, on the dominant axes "
                    f"{' and '.join(dom)} ({dom_src}).",
                    plot_fft(result, condition, mts)),
        StudyFigure("actuators", "Actuator lengths",
                    f"Actuator lengths on condition {condition} for {pair} against the stroke "
                    "limits.", plot_actuators(result, condition, mts)),
        StudyFigure("envelope", "Envelope use",
                    "Peak use of each DOF's displacement, velocity and acceleration limit and of "
                    f"the actuator stroke (100 % = at the limit; above {NEAR_LIMIT_PERCENT:g} % "
                    "= near the limit).", plot_envelope(result)),
        StudyFigure("omct", "OMCT", _omct_caption(result),
                    plot_omct(omct_results(result), ncols=3)),
    ]
    rf = plot_ratings(result)
    if rf is not None:
        out.append(StudyFigure("ratings", "Pilot ratings against VMPE",
                               "Pilot motion fidelity ratings against the offline VMPE, on the "
                               "rating scale's decision-tree bands, with Pearson and Spearman "
                               "correlations.", rf))
    kind = ("flown with each MTS" if result.is_trial else
            "one run per condition serves every MTS, so this is no trial")
    tf = plot_trajectories(result)
    if tf is not None:
        out.append(StudyFigure("trajectory", "Aircraft trajectory and MTE 2 station keeping",
                               f"The aircraft's path ({kind}); right: the station keeping "
                               "(MTE 2) expanded, seen from above.", tf))
    cf = plot_control_activity(result)
    if cf is not None:
        out.append(StudyFigure("controls", "Control activity in MTE 2",
                               f"The pilot's controls in the station keeping ({kind}): cyclic "
                               "cross-plot and the range of each control in % of its travel.",
                               cf))
    return out
