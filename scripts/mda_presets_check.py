"""Check the family presets on JSBSim deck landings (issue 22): VMPE, worst limit use, ρ.

Flies the four AH-1S deck landings the presets were tuned and checked on (25 kt seed 0, 35 kt
seed 1, 45 kt seed 2, 30 kt seed 1000; a few minutes) and prints, per record and drive, the
VMPE (Eqn 14), the largest use of any limit (envelope or actuator stroke) and the mean
correlation, every drive judged by the shared chain (cuetune.mda.evaluate)::

    PYTHONPATH=src .venv/bin/python scripts/mda_presets_check.py [MORE_DRIVES...]
"""

from __future__ import annotations

import sys

import numpy as np

from cuetune.assess import prepare_record
from cuetune.mda import evaluate, load_drive
from cuetune.platform import load_platform
from cuetune.scenarios import deck_landing

FLIGHTS = ((25, 0), (35, 1), (45, 2), (30, 1000))


def main(extra: list[str]) -> None:
    plat = load_platform("heliflight-r")
    drives = [load_drive(n) for n in ("heliflight-r-baseline", "heliflight-r-optimal",
                                      "heliflight-r-adaptive", *extra)]
    print("record".ljust(18) + "".join(d.name[:30].rjust(34) for d in drives))
    for wind, seed in FLIGHTS:
        prep = prepare_record(deck_landing(wind_kt=wind, seed=seed), plat)
        cells = []
        for d in drives:
            s = evaluate(d, prep)
            use = max(float(np.max(s["env_use"])), float(np.max(s["leg_use"])))
            cells.append(f"{s['vmpe_nrmse_percent']:6.2f} % use {100 * use:5.1f} % "
                         f"rho {s['correlation_mean']:.3f}")
        print(f"{wind} kt seed {seed}".ljust(18) + "".join(c.rjust(34) for c in cells))


if __name__ == "__main__":
    main(sys.argv[1:])
