"""Shared fixtures: small synthetic records, written to a temporary folder."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

G0 = 9.80665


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
    ladder; returns the
    :class:`cuetune.demo.DemoResult` (its folder is ``result.report.parent.parent``).
    """
    from cuetune.demo import run_demo

    out = tmp_path_factory.mktemp("demo") / "demo-out"
    return run_demo(out, budget=200, train_seeds=1, validation_seeds=1, calibration_seeds=1,
                    workers=2)
