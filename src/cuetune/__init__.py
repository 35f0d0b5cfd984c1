"""cuetune: assess and tune the motion cueing of flight simulators.

The Vestibular Motion Perception Error (VMPE) method: an aircraft's time history runs through a
Classical Washout Algorithm tuned by a Motion Tuning Set (MTS), the platform's kinematics and
limits, and models of the otoliths and semicircular canals; what the pilot would perceive in the
simulator is compared with what they would perceive in the aircraft.

Python entry points::

    import cuetune
    rec = cuetune.load_record("flight.csv")
    result = cuetune.assess(rec, cuetune.load_mts("heliflight-r-baseline"),
                            cuetune.load_platform("heliflight-r"))
    result.vmpe_nrmse_percent, result.signals
    b = cuetune.bound(rec, "heliflight-r")   # achievable optimum U and lower bound L
    b.optimum_vmpe_nrmse_percent, b.lower_bound_value, b.within_limits
"""

# first: the modules below read it (provenance, campaign hashes, reports)
__version__ = "0.4.0"

from .assess import Assessment, assess  # noqa: E402
from .errors import CuetuneError  # noqa: E402
from .ocp import BoundResult, bound  # noqa: E402
from .platform import Platform, load_platform  # noqa: E402
from .records import FlightRecord, load_record  # noqa: E402
from .tuning import MotionTuningSet, load_mts  # noqa: E402

__all__ = [
    "Assessment",
    "BoundResult",
    "CuetuneError",
    "FlightRecord",
    "MotionTuningSet",
    "Platform",
    "assess",
    "bound",
    "load_mts",
    "load_platform",
    "load_record",
    "__version__",
]
