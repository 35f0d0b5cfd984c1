"""The kernel's own branch-free sin/cos and asin against libm over wide ranges."""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from cuetune import kernel as K


@nb.njit(cache=False)
def _sincos_arr(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    s = np.empty_like(x)
    c = np.empty_like(x)
    for i in range(x.shape[0]):
        s[i], c[i] = K.sincos(x[i])
    return s, c


@nb.njit(cache=False)
def _asin_arr(x: np.ndarray) -> np.ndarray:
    out = np.empty_like(x)
    for i in range(x.shape[0]):
        out[i] = K.asin(x[i])
    return out


def _ulps(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.abs(a - b) / np.spacing(np.maximum(np.abs(b), np.finfo(float).tiny))


def test_sincos_matches_libm_over_wide_ranges() -> None:
    rng = np.random.default_rng(0)
    x = np.concatenate([rng.uniform(-4.0, 4.0, 200_000), rng.uniform(-1e5, 1e5, 200_000),
                        np.linspace(-10.0, 10.0, 20_001), np.array([0.0, -0.0, 1e-300, 1e-8]),
                        np.arange(-64, 65) * (math.pi / 4.0)])
    s, c = _sincos_arr(x)
    ref_s = np.array([math.sin(v) for v in x])
    ref_c = np.array([math.cos(v) for v in x])
    # absolute error within a few ulp of 1, relative error within 1e-15 away from the zeros
    assert np.max(np.abs(s - ref_s)) <= 4e-16
    assert np.max(np.abs(c - ref_c)) <= 4e-16
    big = np.abs(ref_s) > 1e-3
    assert np.max(np.abs(s[big] - ref_s[big]) / np.abs(ref_s[big])) < 1e-15
    big = np.abs(ref_c) > 1e-3
    assert np.max(np.abs(c[big] - ref_c[big]) / np.abs(ref_c[big])) < 1e-15
    small = np.abs(x) < 0.7  # no reduction: sin within 2 ulp down to tiny arguments
    assert np.max(_ulps(s[small], ref_s[small])) <= 2.0
    assert np.all(s[x == 0.0] == 0.0) and np.all(c[x == 0.0] == 1.0)


def test_sincos_non_finite_gives_nan() -> None:
    s, c = _sincos_arr(np.array([np.nan, np.inf, -np.inf]))
    assert np.all(np.isnan(s)) and np.all(np.isnan(c))


def test_asin_matches_libm_on_its_domain() -> None:
    rng = np.random.default_rng(1)
    x = np.concatenate([rng.uniform(-1.0, 1.0, 400_000), np.linspace(-1.0, 1.0, 40_001),
                        1.0 - np.logspace(-16, -1, 200), -(1.0 - np.logspace(-16, -1, 200)),
                        np.logspace(-300, -1, 300), np.array([0.0, 0.5, -0.5, 1.0, -1.0])])
    a = _asin_arr(x)
    ref = np.array([math.asin(v) for v in x])
    assert np.max(_ulps(a, ref)) <= 3.0
    assert K.asin(1.0) == 0.5 * math.pi and K.asin(-1.0) == -0.5 * math.pi
    assert np.all(np.isnan(_asin_arr(np.array([1.0 + 1e-15, -2.0, np.nan]))))


def test_stroke_limits_squared_decide_exactly_as_the_root_would() -> None:
    """The loop compares squared actuator lengths with :func:`K.stroke_limits_sq`'s ends:
    for every squared length near a limit (L², the ulps around it and the ends themselves)
    the verdict must be the one ``sqrt(x) < L_min`` / ``sqrt(x) > L_max`` gives."""
    rng = np.random.default_rng(3)
    lims = np.concatenate([rng.uniform(0.3, 4.0, 300), [1.0, 2.0, 1.5, 0.0, -1.0]])
    lo, hi = K.stroke_limits_sq(lims, lims)
    rounded = 0
    for lim, a, b in zip(lims, lo, hi, strict=True):
        c = lim * lim
        xs = [c, a, b, np.nextafter(a, -np.inf), np.nextafter(b, np.inf), 0.0]
        up = down = c
        for _ in range(8):
            up, down = np.nextafter(up, np.inf), np.nextafter(down, -np.inf)
            xs += [up, down]
        for x in xs:
            if x < 0.0:
                continue
            assert (math.sqrt(x) < lim) == (x < a), (lim, x)
            assert (math.sqrt(x) > lim) == (x > b), (lim, x)
        rounded += (a != c) or (b != c)
    # L² itself would be wrong for many limits: the test covers the cases that matter
    assert rounded > 50
    assert np.array_equal(K.stroke_limits_sq(np.array([np.inf, -np.inf]),
                                             np.array([np.inf, -np.inf]))[0], [np.inf, -np.inf])
