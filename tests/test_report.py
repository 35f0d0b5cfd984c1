"""The study report: every section and figure, tables that agree with metrics.json, offline.

Two real studies are written once per module (1 condition × 1 MTS and 3 × 4 with ratings) on
short synthetic records.
"""

from __future__ import annotations

import base64
import json
import re
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy import stats
from test_study import four_mts, synthetic_record

from cuetune import __version__
from cuetune.report.figures import amplitude_spectrum
from cuetune.report.folder import write_study
from cuetune.study import rating_correlations, run_study
from cuetune.tuning import TUNED_NAMES

FIGURES = ("vmpe", "nrmse", "correlation", "sinacori", "perceived", "fft", "actuators",
           "envelope", "omct")
SECTIONS = ("summary-section", "figures", "metrics-section", "coefficients-section",
            "provenance")


class _Tables(HTMLParser):
    """Collects tables (by id) as rows of cells ``(text, attrs)``, and every img/link."""

    def __init__(self) -> None:
        super().__init__()
        self.tables: dict[str, list[list[tuple[str, dict]]]] = {}
        self.ids: set[str] = set()
        self.refs: list[tuple[str, str, str]] = []
        self._table: str | None = None
        self._cell: tuple[list[str], dict] | None = None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if "id" in a:
            self.ids.add(a["id"])
        for k in ("src", "href"):
            if k in a:
                self.refs.append((tag, k, a[k] or ""))
        if tag == "table":
            self._table = a.get("id", f"table{len(self.tables)}")
            self.tables[self._table] = []
        elif tag == "tr" and self._table:
            self.tables[self._table].append([])
        elif tag in ("td", "th") and self._table:
            self._cell = ([], a)

    def handle_endtag(self, tag):
        if tag in ("td", "th") and self._cell is not None and self._table:
            self.tables[self._table][-1].append(("".join(self._cell[0]).strip(), self._cell[1]))
            self._cell = None
        elif tag == "table":
            self._table = None

    def handle_data(self, data):
        if self._cell is not None:
            self._cell[0].append(data)


def _write(tmp: Path, n_rec: int, n_mts: int, ratings: bool) -> dict:
    recs = [synthetic_record(0.5 * (i + 1), f"rec{i}", 20.0, seed=i) for i in range(n_rec)]
    labels = ["25 kt", "35 kt", "45 kt"][:n_rec]
    mts = four_mts()[:n_mts] if n_mts > 1 else four_mts()[:1]
    rt = None
    if ratings:
        rt = pd.DataFrame([{"condition": c, "mts": m.name, "rating": r, "scale": "HMFR"}
                           for c, rs in zip(labels, [[3, 3, 3, 3], [4, 3, 3, 2], [6, 4, 3, 2]],
                                            strict=True)
                           for m, r in zip(mts, rs, strict=True)])
    res = run_study(recs, mts, "heliflight-r", record_labels=labels, ratings=rt,
                    name=f"study {n_rec}x{n_mts}")
    out = tmp / f"out{n_rec}x{n_mts}"
    write_study(res, out, command_line=f"cuetune study --test {n_rec}x{n_mts}")
    html = (out / "report.html").read_text(encoding="utf-8")
    parser = _Tables()
    parser.feed(html)
    return {"result": res, "out": out, "html": html, "parsed": parser,
            "json": json.loads((out / "metrics.json").read_text())}


@pytest.fixture(scope="module")
def one(tmp_path_factory):
    return _write(tmp_path_factory.mktemp("r1"), 1, 1, ratings=False)


@pytest.fixture(scope="module")
def many(tmp_path_factory):
    return _write(tmp_path_factory.mktemp("r34"), 3, 4, ratings=True)


@pytest.fixture(params=["one", "many"])
def study(request):
    return request.getfixturevalue(request.param)


def test_every_section_and_figure(study):
    p = study["parsed"]
    figs = FIGURES + (("ratings",) if study["result"].ratings is not None else ())
    for s in SECTIONS:
        assert s in p.ids, s
    for key in figs:
        assert f"fig-{key}" in p.ids, key
        for ext in ("png", "svg"):
            f = study["out"] / "figures" / f"{key}.{ext}"
            assert f.is_file() and f.stat().st_size > 5000, f
    imgs = [v for tag, k, v in p.refs if tag == "img"]
    assert len(imgs) == len(figs)
    for src in imgs:  # embedded PNGs that decode
        assert src.startswith("data:image/png;base64,")
        assert base64.b64decode(src.split(",", 1)[1])[:8] == b"\x89PNG\r\n\x1a\n"
    assert (study["out"] / "figures" / "vmpe.svg").read_text().lstrip().startswith("<?xml")
    # the summary comes before the first figure, provenance last
    h = study["html"]
    assert h.index('id="summary"') < h.index('id="fig-vmpe"') < h.index('id="provenance"')


def test_figures_for_both_sizes(one, many):
    from PIL import Image

    for s in (one, many):
        for key in FIGURES:
            with Image.open(s["out"] / "figures" / f"{key}.png") as im:
                assert im.size[0] > 400 and im.size[1] > 300
    # with four MTSs the time-history figures compare the first and the last
    assert "Benign and Optimised" in many["html"]


def test_no_network_references(study):
    h = study["html"]
    for tag, attr, val in study["parsed"].refs:
        assert not re.match(r"\s*(https?:)?//", val), (tag, attr, val)
    assert not re.search(r"(src|href)\s*=\s*[\"']?\s*(https?:)?//", h, re.I)
    assert "http://" not in h and "https://" not in h
    assert "<link" not in h.lower() and "<script" not in h.lower() and "@import" not in h


def _num(v: str) -> float | None:
    return None if v == "null" else float(v)


def test_summary_table_agrees_with_metrics_json(study):
    rows = {(r["condition"], r["mts"]): r for r in study["json"]["rows"]}
    table = study["parsed"].tables["summary"]
    res = study["result"]
    seen = 0
    for tr in table[2:]:
        mts = tr[0][0]
        for text, attrs in tr[1:]:
            key, cond = attrs.get("data-key"), attrs.get("data-condition")
            if cond is not None:
                want = rows[(cond, mts)][key]
                assert _num(attrs["data-value"]) == pytest.approx(want, rel=1e-12)
                nd = 2 if key == "vmpe_nrmse_percent" else 3
                assert text == f"{want:.{nd}f}"
                seen += 1
            elif key == "vmpe_nrmse_percent_mean":
                want = np.mean([rows[(c, mts)]["vmpe_nrmse_percent"] for c in res.conditions])
                assert float(attrs["data-value"]) == pytest.approx(want, rel=1e-12)
            elif key == "limit_status":
                order = ("inside", "near", "beyond")
                want = max((rows[(c, mts)]["limit_status"] for c in res.conditions),
                           key=order.index)
                peak = max(rows[(c, mts)]["max_limit_use_percent"] for c in res.conditions)
                assert attrs["data-value"] == want
                assert float(attrs["data-peak"]) == pytest.approx(peak, rel=1e-12)
                assert text.startswith({"inside": "inside", "near": "near the limit",
                                        "beyond": "BEYOND"}[want])
    assert seen == 2 * len(rows)
    # the best MTS per condition is the one with the lowest VMPE in metrics.json
    best = [a.get("data-condition") for tr in table[2:] for _, a in tr
            if "best" in a.get("class", "") and a.get("data-condition")]
    for cond in res.conditions:
        low = min((r for r in study["json"]["rows"] if r["condition"] == cond),
                  key=lambda r: r["vmpe_nrmse_percent"])
        assert best.count(cond) == 1
        assert res.best_mts(cond) == low["mts"]


def test_metrics_table_agrees_with_metrics_json(study):
    table = study["parsed"].tables["metrics"]
    header = [t for t, _ in table[0]]
    rows = study["json"]["rows"]
    assert len(table) - 1 == len(rows)
    assert header[2:] == [k for k in rows[0] if k not in ("condition", "mts")]
    for tr, jrow in zip(table[1:], rows, strict=True):
        assert (tr[0][0], tr[1][0]) == (jrow["condition"], jrow["mts"])
        for (text, attrs), key in zip(tr[2:], header[2:], strict=True):
            want = jrow[key]
            if isinstance(want, bool):
                assert attrs["data-value"] == str(want).lower()
            elif isinstance(want, str):  # the limit status
                assert attrs["data-value"] == want
            elif want is None:
                assert attrs["data-value"] == "null" and text == "n/a"
            else:
                assert float(attrs["data-value"]) == pytest.approx(want, rel=1e-12, abs=0)
    # and metrics.csv has the same rows
    csv = pd.read_csv(study["out"] / "metrics.csv")
    assert list(csv["mts"]) == [r["mts"] for r in rows]
    assert np.allclose(csv["rmse_roll_deg_s"], [r["rmse_roll_deg_s"] for r in rows], rtol=1e-9)


def test_coefficients_side_by_side(study):
    table = study["parsed"].tables["coefficients"]
    res = study["result"]
    assert [t for t, _ in table[0][2:]] == res.mts_labels
    names = [tr[0][0] for tr in table[1:]]
    assert names[:16] == list(TUNED_NAMES)
    for i, tr in enumerate(table[1:17]):
        for j, (_, attrs) in enumerate(tr[2:]):
            assert float(attrs["data-value"]) == pytest.approx(res.mts[j].tuned_vector()[i])
    for extra in ("surge.zeta", "tilt_roll.zeta", "heave.wb", "tilt rate limit"):
        assert extra in names


def test_provenance(study):
    h = study["html"]
    res = study["result"]
    assert __version__ in h
    assert "cuetune study --test" in h
    for sha in res.record_sha256:
        assert re.fullmatch(r"[0-9a-f]{64}", sha) and sha in h
    assert "in memory; hash of the arrays" in h
    assert "&quot;amp&quot;" in h  # record metadata
    assert res.created in h
    # the installed versions of what computed the numbers (constraints.txt pins them)
    from importlib import metadata
    for dist in ("numba", "scipy", "jsbsim", "pyarrow"):
        assert f"{dist} {metadata.version(dist)}" in h, dist


def test_ratings_correlations(many, one):
    assert "rating-correlations" not in one["parsed"].tables
    m = many["result"].metrics
    c = rating_correlations(m["vmpe_nrmse_percent"].to_numpy(), m["rating_HMFR"].to_numpy())
    assert c["n"] == 12
    assert c["pearson_r"] == pytest.approx(stats.pearsonr(m["vmpe_nrmse_percent"],
                                                          m["rating_HMFR"]).statistic)
    assert c["spearman_rho"] == pytest.approx(stats.spearmanr(m["vmpe_nrmse_percent"],
                                                              m["rating_HMFR"]).statistic)
    row = many["parsed"].tables["rating-correlations"][1]
    assert float(row[2][1]["data-value"]) == pytest.approx(c["pearson_r"])
    undefined = rating_correlations(np.array([1.0, 2.0]), np.array([3.0, 4.0]))
    assert undefined["pearson_r"] is None and undefined["n"] == 2


def test_amplitude_spectrum_is_true_amplitude():
    dt, n = 0.01, 2000
    t = np.arange(n) * dt
    x = 3.0 + 0.7 * np.sin(2 * np.pi * 2.0 * t) + 0.2 * np.cos(2 * np.pi * 5.5 * t)
    f, a = amplitude_spectrum(x, dt)
    assert f[0] == pytest.approx(1.0 / (n * dt))
    assert a[np.argmin(abs(f - 2.0))] == pytest.approx(0.7, rel=1e-9)
    assert a[np.argmin(abs(f - 5.5))] == pytest.approx(0.2, rel=1e-9)
    assert a.max() == pytest.approx(0.7)  # the mean (3.0) is removed
