"""The classical washout (CWA) as a family of the MDA interface.

A thin wrapper of a :class:`cuetune.tuning.MotionTuningSet`: its parameters are the 16 tuned
coefficients (:data:`cuetune.tuning.TUNED_NAMES`) with the MTS's own bounds, its trajectory is
the compiled kernel's platform motion (:func:`cuetune.ocp.chain.mts_trajectory`). Scored by the
shared chain (:mod:`cuetune.mda.score`) it gives the kernel's own metrics: the check that the
interface judges every family as the CWA is judged.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .. import kernel as K
from ..errors import TuningError
from ..ocp.chain import Trajectory, mts_trajectory
from ..tuning import TUNED_NAMES, MotionTuningSet, _validate, load_mts
from .base import MotionDrive, ParamSpec, Setting

_UNITS = {"k": "-", "wn": "rad/s"}


def _specs(mts: MotionTuningSet) -> tuple[ParamSpec, ...]:
    lo, hi = mts.tuned_bounds()
    v = mts.tuned_vector()
    out = []
    for i, n in enumerate(TUNED_NAMES):
        coef = n.split(".")[1]
        # the MTS may sit outside its own search bounds: widen the spec's default bounds so
        # that the value is legal (the search still starts from the clipped value)
        out.append(ParamSpec(n, float(v[i]), float(min(lo[i], v[i])), float(max(hi[i], v[i])),
                             _UNITS[coef], f"CWA channel {n.split('.')[0]}: "
                             + ("gain" if coef == "k" else "break frequency"),
                             valid_lo=0.0 if coef == "k" else 1e-9,
                             valid_hi=10.0 if coef == "k" else 100.0))
    return tuple(out)


class CwaDrive(MotionDrive):
    """The CWA of one MTS through the MDA interface (see the module docstring)."""

    FAMILY = "cwa"

    def __init__(self, values: Mapping[str, float] | None = None, *,
                 mts: MotionTuningSet | str | Path = "heliflight-r-baseline", name: str = "",
                 description: str = "", bounds: Mapping[str, Sequence[float]] | None = None,
                 settings: Mapping[str, Setting] | None = None, where: str = "") -> None:
        base = load_mts(mts)
        if values:
            base = base.with_tuned(dict(values))
        if bounds:
            base = base.model_copy(update={"bounds": {**base.bounds, **{
                k: (float(a), float(b)) for k, (a, b) in bounds.items()}}})
            base = _validate(base.model_dump(), where or f"MTS {base.name!r}")
        if name:
            base = base.model_copy(update={"name": name})
        if settings:
            raise TuningError(f"{where or base.name}: the CWA family has no [settings]")
        self.mts = base
        self.SPECS = _specs(base)  # per instance: the bounds are the MTS's
        super().__init__(None, name=base.name, description=description or base.description,
                         where=where or f"MTS {base.name!r}")

    @classmethod
    def from_mts_dict(cls, data: dict[str, Any], where: str, default_name: str = ""
                      ) -> CwaDrive:
        """From the parsed TOML of a CWA file (``family`` already removed)."""
        data = dict(data)
        data.setdefault("name", default_name or "mts")
        return cls(mts=_validate(data, where), where=where)

    def with_values(self, values: np.ndarray | Mapping[str, float], name: str | None = None
                    ) -> CwaDrive:
        mts = self.mts.with_tuned(dict(values) if isinstance(values, Mapping)
                                  else np.asarray(values, dtype=float))
        if name is not None:
            mts = mts.model_copy(update={"name": name})
        return CwaDrive(mts=mts)

    def trajectory(self, prep: K.Prepared) -> Trajectory:
        """The kernel's platform motion for this MTS (:func:`cuetune.ocp.chain.mts_trajectory`)."""
        return mts_trajectory(self.mts.to_params(), prep)

    def streamer(self, prep: K.Prepared) -> _CwaStepper:
        return _CwaStepper(K.Streamer(self.mts.to_params(), prep))

    def to_toml(self) -> str:
        """The MTS file as :meth:`cuetune.tuning.MotionTuningSet.to_toml` writes it."""
        return self.mts.to_toml()


class _CwaStepper:
    def __init__(self, streamer: K.Streamer) -> None:
        self._s = streamer

    def step(self, f_rc: np.ndarray, omega: np.ndarray, omega_dot: np.ndarray) -> np.ndarray:
        o = self._s.step(f_rc, omega, omega_dot)
        return np.concatenate([o[K.O_POS:K.O_POS + 3], o[K.O_BETA:K.O_BETA + 3],
                               o[K.O_VEL:K.O_VEL + 3], o[K.O_BETA_D:K.O_BETA_D + 3],
                               o[K.O_ACC:K.O_ACC + 3], o[K.O_BETA_DD:K.O_BETA_DD + 3]])


DRIVE = CwaDrive
