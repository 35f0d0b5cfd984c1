"""Turbulence over a rotor disc: translational disc averages and rotational gusts from one field.

The gust field is the isotropic Dryden field of each component (the 3-D spectrum behind the
MIL-F-8785C Dryden forms), frozen in the air mass (Taylor) and met by the rotor as it moves
through the air: the field is a function of the distance flown through the air, ``s = ∫ |v -
v_wind| dt`` (:func:`air_distance_step`), not of time, so an aircraft translating at 30 kt
across a 10-kt wind meets frequencies ``sqrt(30² + 10²) / 10 = 3.2`` times those of the hover
(:meth:`GustField.at_distance`). The spectra below are written for a sample along the mean
wind at the airspeed ``V`` of the hover; along the path the same field is read at ``s``.
A rotor of radius ``R`` answers two functionals of that field:

* the **disc average** of ``u, v, w`` (thrust and in-plane forces): for a plane wave of
  horizontal wavenumber ``k_h`` the average over the disc is ``A(k_h R) = 2 J1(x) / x``;
* the **least-squares gradient** of the field across the disc (blade flapping, hence the hub
  moments, answers the first harmonic of the inflow across the disc): the slope of the
  least-squares plane through a plane wave over the disc is ``i k G(k_h R)`` with
  ``G(x) = 8 J2(x) / x²`` (``∫ y e^{i k·r} dA / ∫ y² dA``; both -> 1 as ``x -> 0``).

Both are filters in wavenumber, applied to the 3-D spectrum before it is integrated over the
wavenumbers the record does not resolve (``k2, k3``): long wavelengths pass, short ones are
removed, and the 1-D spectrum of each channel along the wind follows (:func:`gust_psd`). The
equivalent rotational gusts are the rates of the air the rotor feels (JSBSim's convention,
``AeroPQR = PQR - TurbPQR``), in body axes (x forward into the wind, y right, z down):

* ``p_g = dw/dy``   (a downwash increasing to the right is a right roll of the air),
* ``q_g = -dw/dx``  (a downwash increasing forward pitches the air nose down),
* ``r_g = dv/dx``   (a rightward gust increasing forward yaws the air nose right),

``dx, dy`` being the least-squares gradients over the disc. ``p_g`` is uncorrelated with the
disc-averaged ``w``; ``q_g`` with ``w`` and ``r_g`` with ``v`` are partly coherent (in the
small-disc limit ``q_g = -(1/V) dw/dt`` along the wind).

Spectra (one-sided in frequency, ``k1 = 2 pi f / V``). With ``E(k) = (8/pi) sigma² L (kL)⁴ /
(1 + (kL)²)³`` (Dryden's energy spectrum, which gives exactly MIL-F-8785C's
``Phi_u = sigma² (2L/pi) / (1 + (L k1)²)`` and ``Phi_v,w = sigma² (L/pi) (1 + 3 (L k1)²) /
(1 + (L k1)²)²``, Hoblit 1988 ch. 2), ``Phi_ii = E/(4 pi k⁴) (k² - k_i²)``; its ``k3`` integral is
closed-form, ``(sigma²/4pi) [3 L⁴ c_i / a⁵ + d_i L² / a³]`` with ``a² = 1 + L² (k1² + k2²)`` and
``(c, d) = (k2², 1), (k1², 1), (k1² + k2², 0)`` for ``u, v, w``; the ``k2`` integral with the
filter weights is numerical (:func:`gust_psd`). Tests check the forms against the Dryden
spectra for a vanishing disc, the disc variance against a Monte Carlo over pairs of points, and
the generated records against their stated spectra with Welch's method.

Intensities and scale lengths: MIL-F-8785C's low-altitude model (:func:`milspec_low_altitude`)
for the land hover, the ship airwake's (:mod:`cuetune.scenarios.airwake`) for the deck landing.

Axes: the field's channels are in **wind axes** (x into the wind, y to its right, z down),
fixed in the air mass; :func:`wind_to_body` turns them into JSBSim's inputs, the translational
ones in north-east-down and the rotational ones in body axes with the heading relative to the
wind (a pirouette turns them through 360 deg; pitch and roll attitude are neglected in that
rotation, as they are small in these tasks).

Limitation of the 1-D sample along the path: a straight path at any angle to the wind meets
the field's statistics scaled in frequency by its airspeed, exactly; the longitudinal and
lateral roles of the channels (``u`` along the wind, ``q_g`` from the along-wind gradient) are
kept as for a path along the wind, and a curved path does not meet the air it flew through
before again (the field has no cross-path extent).

Generation (:class:`GustField`): Gaussian, by inverse FFT of independent complex amplitudes per
frequency bin with the 2x2 spectral matrices of ``(w, q_g)`` and ``(v, r_g)`` (Cholesky per
bin), exact in spectrum to the bin resolution, zero mean, seeded with ``numpy``.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from ..diskcache import cached_arrays
from ..errors import ScenarioError

FT = 0.3048
KT = 1852.0 / 3600.0

#: channels of a :class:`GustField` (translational m/s, rotational rad/s; body axes)
CHANNELS = ("u", "v", "w", "p", "q", "r")


def milspec_low_altitude(height_m: float, w20_mps: float) -> tuple[np.ndarray, np.ndarray]:
    """MIL-F-8785C low-altitude (below 1000 ft) intensities and scale lengths at ``height_m``.

    MIL-F-8785C §3.7.2.3, Figs 10 and 11 (as JSBSim's ``turb-type`` 3 below 1000 ft), with the
    height ``h`` in ft (at least 10 ft): ``L_w = h``, ``L_u = L_v = h / (0.177 + 0.000823 h)^1.2``,
    ``sigma_w = 0.1 W20``, ``sigma_u = sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4``.

    Returns
    -------
    sigma_mps, length_m : ndarray (3,)
        Point intensities [m/s] and scale lengths [m] for ``u, v, w``.
    """
    h_ft = max(height_m / FT, 10.0)
    k = 0.177 + 0.000823 * h_ft
    length = np.array([h_ft / k**1.2, h_ft / k**1.2, h_ft]) * FT
    sigma_w = 0.1 * w20_mps
    return np.array([sigma_w / k**0.4, sigma_w / k**0.4, sigma_w]), length


def disc_average_weight(x: np.ndarray) -> np.ndarray:
    """``A(x) = 2 J1(x) / x``: the disc average of a plane wave, ``x = k_h R`` (1 at 0)."""
    from scipy.special import j1

    x = np.asarray(x, dtype=float)
    out = np.ones_like(x)
    big = x > 1e-6
    out[big] = 2.0 * j1(x[big]) / x[big]
    return out


def disc_gradient_weight(x: np.ndarray) -> np.ndarray:
    """``G(x) = 8 J2(x) / x²``: least-squares slope over a disc of a plane wave over its true
    slope, ``x = k_h R`` (1 at 0)."""
    from scipy.special import jv

    x = np.asarray(x, dtype=float)
    out = np.ones_like(x)
    big = x > 1e-4
    out[big] = 8.0 * jv(2, x[big]) / x[big] ** 2
    return out


# k2 L grid for the wavenumber integrals (the integrand is even in k2): 0 and a log grid
_K2 = np.concatenate([[0.0], np.logspace(-4.0, 4.0, 3000)])


@functools.lru_cache(maxsize=256)
def _dimensionless_spectra(rho: float, kappa1: tuple[float, ...]) -> dict[str, np.ndarray]:
    """:func:`_integrate_spectra`, once per process and input, and read from the disk cache
    (:mod:`cuetune.diskcache`) when another process has integrated them (the same bits)."""
    return cached_arrays("dimensionless_spectra",
                         {"rho": float(rho), "kappa1": [float(k) for k in kappa1]},
                         (__file__,), lambda: _integrate_spectra(rho, kappa1))


def _integrate_spectra(rho: float, kappa1: tuple[float, ...]) -> dict[str, np.ndarray]:
    """Two-sided 1-D spectra per unit ``k1`` for ``sigma = L = 1`` and disc radius ``rho = R/L``.

    Keys: ``uu, vv, ww`` (disc averages), ``pp`` (``dw/dy``), ``qq`` (``dw/dx``), ``rr``
    (``dv/dx``), ``wq`` (``w`` with ``dw/dx``), ``vr`` (``v`` with ``dv/dx``), the cross terms
    as the real weight of the quadrature cross-spectrum (see :func:`gust_psd`).
    """
    k1 = np.asarray(kappa1)[:, None]
    k2 = _K2[None, :]
    a2 = 1.0 + k1**2 + k2**2
    kh = np.sqrt(k1**2 + k2**2)
    amp = disc_average_weight(kh * rho)
    grad = disc_gradient_weight(kh * rho)
    base = {
        "u": 3.0 * k2**2 / a2**2.5 + 1.0 / a2**1.5,
        "v": 3.0 * k1**2 / a2**2.5 + 1.0 / a2**1.5,
        "w": 3.0 * (k1**2 + k2**2) / a2**2.5,
    }
    c = 1.0 / (4.0 * math.pi)

    def integ(y: np.ndarray) -> np.ndarray:
        return 2.0 * c * np.trapezoid(y, _K2, axis=1)  # both signs of k2

    return {
        "uu": integ(base["u"] * amp**2),
        "vv": integ(base["v"] * amp**2),
        "ww": integ(base["w"] * amp**2),
        "pp": integ(base["w"] * (k2 * grad) ** 2),
        "qq": integ(base["w"] * (k1 * grad) ** 2),
        "rr": integ(base["v"] * (k1 * grad) ** 2),
        "wq": integ(base["w"] * amp * k1 * grad),
        "vr": integ(base["v"] * amp * k1 * grad),
    }


def gust_psd(
    f_hz: np.ndarray, sigma_mps: np.ndarray, length_m: np.ndarray, airspeed_mps: float,
    radius_m: float,
) -> dict[str, np.ndarray]:
    """One-sided spectra of the rotor-disc gust channels at frequencies ``f_hz`` (> 0).

    Parameters
    ----------
    f_hz : array, Hz
    sigma_mps, length_m : array (3,), m/s and m
        Point intensities and scale lengths of ``u, v, w``.
    airspeed_mps : float, m/s
        Mean wind carrying the frozen field (``k1 = 2 pi f / V``).
    radius_m : float, m
        Rotor radius (0: the point values, MIL-F-8785C's Dryden forms).

    Returns
    -------
    dict
        ``u, v, w`` [(m/s)²/Hz] (disc averages), ``p, q, r`` [(rad/s)²/Hz] (gradients),
        ``wq`` and ``vr``: the magnitude of the cross-spectra of ``w`` with ``dw/dx`` and of
        ``v`` with ``dv/dx``, [(m/s)(rad/s)/Hz]; the cross-spectra are ``-i`` times these
        (90 deg: ``dw/dx = -(1/V) dw/dt`` in the small-disc limit).
    """
    f = np.atleast_1d(np.asarray(f_hz, dtype=float))
    v = float(airspeed_mps)
    out: dict[str, np.ndarray] = {}
    # the dimensionless spectra on a log grid, interpolated (smooth in log k1)
    for i, (ax, grads) in enumerate((("u", ()), ("v", ("r", "vr")), ("w", ("p", "q", "wq")))):
        length = float(length_m[i])
        s2 = float(sigma_mps[i]) ** 2
        rho = round(float(radius_m) / length, 6)
        grid = np.logspace(-5.0, 5.0, 301)
        spec = _dimensionless_spectra(rho, tuple(grid))
        kappa = 2.0 * math.pi * f * length / v
        jac = 2.0 * (2.0 * math.pi / v)  # one-sided, per Hz
        lk = np.log(np.clip(kappa, grid[0], grid[-1]))

        def at(key: str, scale: float, spec=spec, lk=lk, grid=grid) -> np.ndarray:
            y = np.maximum(spec[key], 1e-300)
            return np.exp(np.interp(lk, np.log(grid), np.log(y))) * scale

        out[ax] = at(ax * 2, s2 * length * jac)
        for g in grads:
            # gradients carry 1/L² (k in 1/L units), cross terms 1/L
            if len(g) == 1:
                out[g] = at(g * 2, s2 / length * jac)
            else:
                out[g] = at(g, s2 * jac)
    return out


@dataclass(frozen=True)
class GustSpec:
    """What a :class:`GustField` is made of (SI; body axes, see the module docstring).

    ``sigma_mps`` and ``length_m`` are the point intensities and scale lengths of ``u, v, w``,
    ``airspeed_mps`` the mean wind, ``radius_m`` the rotor radius.
    """

    sigma_mps: tuple[float, float, float]
    length_m: tuple[float, float, float]
    airspeed_mps: float
    radius_m: float

    def psd(self, f_hz: np.ndarray) -> dict[str, np.ndarray]:
        """:func:`gust_psd` of this field."""
        return gust_psd(f_hz, np.array(self.sigma_mps), np.array(self.length_m),
                        self.airspeed_mps, self.radius_m)

    def rms(self) -> dict[str, float]:
        """rms of each channel [m/s, rad/s]: the integral of its spectrum (0 to 500 Hz)."""
        f = np.logspace(-5.0, math.log10(500.0), 4000)
        s = self.psd(f)
        return {c: float(math.sqrt(np.trapezoid(s[c], f))) for c in CHANNELS}


class GustField:
    """Gaussian rotor-disc gusts ``u, v, w`` [m/s], ``p, q, r`` [rad/s] along a path through air.

    Parameters
    ----------
    spec : GustSpec
    dt : float, s
        Time step of a hover into the wind at ``spec.airspeed_mps``: the field's resolution
        along the path is ``ds = airspeed * dt`` [m] (:attr:`distance_step_m`).
    n_steps : int
        Length in steps of ``ds`` (the FFT length is the next power of two, at least twice
        this, so that the record never wraps round).
    seed : int
        Seed of ``numpy.random.default_rng``.

    Attributes
    ----------
    data : ndarray (n_steps, 6)
        Channels in :data:`CHANNELS` order at the distances ``i * ds`` through the air, wind
        axes (x into the wind, y right, z down); :meth:`at_distance` reads it anywhere.
    """

    def __init__(self, spec: GustSpec, dt: float, n_steps: int, seed: int) -> None:
        self.spec = spec
        self.dt = float(dt)
        n_fft = 1 << max(int(math.ceil(math.log2(max(2 * n_steps, 16)))), 4)
        f = np.fft.rfftfreq(n_fft, self.dt)
        df = f[1]
        s = spec.psd(f[1:])
        rng = np.random.default_rng(seed)

        def z() -> np.ndarray:
            return (rng.standard_normal(f.size - 1) + 1j * rng.standard_normal(f.size - 1)) / (
                math.sqrt(2.0))

        spectra = np.zeros((6, f.size), dtype=complex)
        spectra[0, 1:] = np.sqrt(s["u"]) * z()
        # (w, q) and (v, r): Cholesky of [[S_aa, -i S_ab], [i S_ab, S_bb]] per bin
        for a, b, cross in (("w", "q", "wq"), ("v", "r", "vr")):
            za, zb = z(), z()
            xa = np.sqrt(s[a]) * za
            coef = np.where(s[a] > 0, s[cross] / np.maximum(s[a], 1e-300), 0.0)
            rest = np.sqrt(np.maximum(s[b] - coef * s[cross], 0.0))
            # turbulence axes (x downwind) to body axes (x into the wind): u, v and the x
            # derivative change sign; q_g = -dw/dx_body = +dw/dx_t, r_g = dv_b/dx_b = dv_t/dx_t
            xb = -1j * coef * xa + rest * zb
            ia, ib = CHANNELS.index(a), CHANNELS.index(b)
            spectra[ia, 1:] = xa
            spectra[ib, 1:] = xb
        spectra[3, 1:] = np.sqrt(s["p"]) * z()
        spectra[:, -1] = 0.0  # no Nyquist term
        amp = math.sqrt(df / 2.0) * n_fft
        series = np.fft.irfft(spectra * amp, n=n_fft, axis=1)[:, :n_steps]
        # u and v: turbulence axes (downwind) to body axes (into the wind)
        series[0] *= -1.0
        series[1] *= -1.0
        self.data = np.ascontiguousarray(series.T)
        self.distance_step_m = float(spec.airspeed_mps) * self.dt

    def __len__(self) -> int:
        return self.data.shape[0]

    @property
    def length_m(self) -> float:
        """Distance through the air the field covers [m]."""
        return (len(self) - 1) * self.distance_step_m

    def at_distance(self, s_m: float) -> np.ndarray:
        """The six channels (wind axes) at the distance ``s_m`` [m] flown through the air since
        the field's start, linearly interpolated; beyond :attr:`length_m` an error."""
        x = float(s_m) / self.distance_step_m
        if not (0.0 <= x <= len(self) - 1):
            raise ScenarioError(
                f"the aircraft flew {s_m:.0f} m through the air, beyond the {self.length_m:.0f} m "
                "of gust field made for the task (its max_ground_speed_mps is too small)")
        i = min(int(x), len(self) - 2)
        f = x - i
        return self.data[i] * (1.0 - f) + self.data[i + 1] * f


def air_distance_step(v_north_mps: float, v_east_mps: float, wind_north_mps: float,
                      wind_east_mps: float, dt_s: float) -> float:
    """Distance [m] flown through the air in ``dt_s``: the horizontal airspeed ``|v - v_wind|``
    (ground velocity minus the air's, north and east [m/s]) times ``dt_s`` (vertical motion is
    neglected: the field's gradients are across the disc, horizontal)."""
    return math.hypot(v_north_mps - wind_north_mps, v_east_mps - wind_east_mps) * dt_s


def wind_to_body(gust: np.ndarray, heading_rad: float,
                 wind_from_rad: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """A gust sample in wind axes to JSBSim's inputs.

    Parameters
    ----------
    gust : array (6,)
        ``u, v, w`` [m/s], ``p_g, q_g, r_g`` [rad/s] in wind axes (x into the wind).
    heading_rad : float, rad
        Aircraft heading (true, clockwise from north).
    wind_from_rad : float, rad
        Direction the wind blows from (wind axes' x), clockwise from north.

    Returns
    -------
    ned_mps : ndarray (3,)
        Translational gust north, east, down [m/s] (JSBSim's ``atmosphere/gust-*-fps`` frame).
    omega_body : ndarray (3,)
        Rotational gust in body axes [rad/s]: the horizontal vector ``(p_g, q_g)`` turned by
        the heading relative to the wind ``d = heading - wind_from`` (``p_b = cos d p + sin d
        q``, ``q_b = -sin d p + cos d q``), ``r_g`` (about the vertical) unchanged.
    """
    g = np.asarray(gust, dtype=float)
    cw, sw = math.cos(wind_from_rad), math.sin(wind_from_rad)
    ned = np.array([cw * g[0] - sw * g[1], sw * g[0] + cw * g[1], g[2]])
    d = heading_rad - wind_from_rad
    c, s = math.cos(d), math.sin(d)
    body = np.array([c * g[3] + s * g[4], -s * g[3] + c * g[4], g[5]])
    return ned, body
