"""Shared fixtures: small synthetic records, written to a temporary folder."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

G0 = 9.80665


def pytest_configure(config: pytest.Config) -> None:
    """The disk cache (:mod:`cuetune.diskcache`) in a folder of this session, not the user's
    ``~/.cache``: the tests neither read entries left by other code nor leave any (the worker
    processes the tests start inherit the variable)."""
    import os
    import tempfile

    if "CUETUNE_CACHE_DIR" not in os.environ:
        folder = tempfile.mkdtemp(prefix="cuetune-test-cache-")
        os.environ["CUETUNE_CACHE_DIR"] = folder
        config._cuetune_cache_dir = folder  # type: ignore[attr-defined]


def pytest_unconfigure(config: pytest.Config) -> None:
    import os
    import shutil

    folder = getattr(config, "_cuetune_cache_dir", None)
    if folder is not None:
        shutil.rmtree(folder, ignore_errors=True)
        os.environ.pop("CUETUNE_CACHE_DIR", None)


def tiny_record_frame(duration_s: float = 3.0, rate_hz: float = 100.0) -> pd.DataFrame:
    """A smooth, physically plausible record in SI with canonical headers.

    Level flight with a gentle surge and roll oscillation: ``fx = 0.5 sin(2π 0.5 t)`` m/s²,
    ``fz = -g``, ``p = 0.05 sin(2π 0.3 t)`` rad/s, no ``pdot..rdot`` (the loader differentiates).
    """
    t = np.arange(int(round(duration_s * rate_hz)) + 1) / rate_hz
    zero = np.zeros_like(t)
    return pd.DataFrame({
        "t": t,
        "fx": 0.5 * np.sin(2 * np.pi * 0.5 * t), "fy": zero, "fz": zero - G0,
        "p": 0.05 * np.sin(2 * np.pi * 0.3 * t), "q": zero, "r": zero,
    })


@pytest.fixture
def tiny_record_csv(tmp_path: Path) -> Callable[..., Path]:
    """Factory ``tiny_record_csv(name="rec.csv", duration_s=3.0, rate_hz=100.0, edit=None)``.

    Writes :func:`tiny_record_frame` as CSV in ``tmp_path`` and returns the path; ``edit`` may
    change the frame (a callable taking and returning a DataFrame) before it is written.
    """

    def make(name: str = "rec.csv", duration_s: float = 3.0, rate_hz: float = 100.0,
             edit: Callable[[pd.DataFrame], pd.DataFrame] | None = None) -> Path:
        df = tiny_record_frame(duration_s, rate_hz)
        if edit is not None:
            df = edit(df)
        path = tmp_path / name
        df.to_csv(path, index=False)
        return path

    return make


@pytest.fixture(scope="session")
def small_demo(tmp_path_factory: pytest.TempPathFactory):
    """The demo's whole pipeline at a small scale, run once per test session.

    One training seed per training wind, one calibration and one validation seed per
    validation wind (13 deck landings on a real 2-worker LocalCluster), a 200-evaluation
    ladder, the LQ-optimal preset beside it (the demo's MPC costs ~2 CPU-s a flight); returns
    the
    :class:`cuetune.demo.DemoResult` (its folder is ``result.report.parent.parent``).
    """
    from cuetune.demo import run_demo

    out = tmp_path_factory.mktemp("demo") / "demo-out"
    return run_demo(out, budget=200, train_seeds=1, validation_seeds=1, calibration_seeds=1,
                    workers=2, drives=("heliflight-r-optimal",))


@pytest.fixture(scope="session")
def deck_landings(tmp_path_factory: pytest.TempPathFactory):
    """Five deck landings (seeds 0-4) at 25, 35 and 45 kt, ``{(wind_kt, seed): FlightRecord}``.

    Flown once per test session on the campaign engine (a real LocalCluster of 2 worker
    processes) and shared by the scenario and baseline tests; ``test_baseline_flyable`` checks
    them against the scenario's own ``deck_landing()``.
    """
    from cuetune.campaign import FlightCase, fly_cases

    keys = [(w, s) for w in (25.0, 35.0, 45.0) for s in range(5)]
    cases = [FlightCase.make("deck-landing", seed=s, wind_kt=w) for w, s in keys]
    recs = fly_cases(cases, workers=2, out_dir=tmp_path_factory.mktemp("deck-landings"))
    return dict(zip(keys, recs, strict=True))


@pytest.fixture(scope="session")
def direct_landing_35kt_s0():
    """The 35-kt, seed-0 deck landing flown here by the scenario itself (no campaign)."""
    from cuetune.scenarios import deck_landing

    return deck_landing(35.0, seed=0)
