"""Motion drive algorithms beyond the CWA, behind one interface (docs/mda.md).

* :mod:`.base`: the contract of a family (:class:`MotionDrive`, :class:`ParamSpec`);
* :mod:`.registry`: ``family = "..."`` files and presets (:func:`load_drive`);
* :mod:`.score`: the shared back end, a trajectory judged as the kernel judges the CWA;
* families: :mod:`.cwa`, :mod:`.optimal` (LQ-optimal washout), :mod:`.adaptive` (coordinated
  adaptive washout), :mod:`.mpc` (model predictive cueing).
"""

from .base import MotionDrive, ParamSpec, Stepper, check_trajectory
from .registry import FAMILIES, family_class, list_drive_presets, load_drive, load_mts_or_drive
from .score import assess_drive, evaluate, trajectory_signals, trajectory_sums

__all__ = ["FAMILIES", "MotionDrive", "ParamSpec", "Stepper", "assess_drive",
           "check_trajectory", "evaluate", "family_class", "list_drive_presets", "load_drive",
           "load_mts_or_drive", "trajectory_signals", "trajectory_sums"]
