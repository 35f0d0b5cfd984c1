"""``cuetune optimise --family optimal|adaptive|...``: tune a non-CWA family's parameters."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from rich.markup import escape
from rich.table import Table

from ..errors import CuetuneError
from ._common import console

#: evaluations of ``optimise --family`` when --budget is left at the CWA's default
FAMILY_DEFAULT_BUDGET = 300


def family_start(family: str, mts: str) -> Any:
    """The drive a family's search starts from: ``--mts`` when it is a file or preset of that
    family, else the family's Heliflight-R preset (``heliflight-r-<family>``)."""
    from ..mda import list_drive_presets, load_drive

    if mts == "heliflight-r-baseline":  # the option's default: the family's own preset
        preset = f"heliflight-r-{family}"
        if preset not in list_drive_presets():
            from ..mda import family_class

            return family_class(family)(name=preset)
        mts = preset
    start = load_drive(mts)
    if start.FAMILY != family:
        raise CuetuneError(f"--mts {mts}: a {start.FAMILY!r} drive, but --family {family}: "
                           f"give a file of family {family!r} (or leave --mts out)")
    return start


def optimise_family(recs: list, family: str, mts: str, platform: str, budget: int, seed: int,
                    axes: Any, robust: str, margin: float, out: Path | None,
                    history: Path | None, name: str | None, json_out: Path | None) -> None:
    """Run :func:`cuetune.mda.tune.optimise_drive` and print, write its result."""
    from ..fileio import write_atomically, write_text_atomically
    from ..mda.tune import optimise_drive

    start = family_start(family, mts)
    console.print(f"CMA-ES over the {len(start.names)} parameters of family {family!r} "
                  f"(start {escape(start.name)}) on {len(recs)} record(s), budget {budget}",
                  highlight=False)
    res = optimise_drive(recs, start, platform, axes=axes, margin=margin, budget=budget,
                         seed=seed, robust=robust, name=name)
    t = Table(title=f"{family}: start and best (limit use at most {100 * (1 - margin):.0f} %)",
              title_justify="left")
    for col in ("", "VMPE", "worst limit use %", "inside"):
        t.add_column(col, justify="left" if not col else "right")
    t.add_row("start", f"{res.start_objective:.4g}", f"{100 * res.start_use:.1f}",
              "yes" if res.start_use <= 1 - margin else "no")
    t.add_row("best", f"{res.objective:.4g}", f"{100 * res.worst_use:.1f}",
              "yes" if res.feasible else "no")
    console.print(t)
    if not res.feasible:
        console.print("[dark_orange]no parameter set inside the limits was found: the best "
                      "written is outside them (lower --margin, raise --budget)[/]")
    if out:
        res.drive.save(out)
        console.print(f"best {family} drive written to {escape(str(out))}", highlight=False)
    else:
        console.print(escape(res.drive.to_toml()), highlight=False)
    if history:
        import pandas as pd

        frame = pd.DataFrame(res.history)
        write_atomically(history, lambda tmp: frame.to_csv(tmp, index=False))
    if json_out:
        write_text_atomically(json_out, json.dumps({
            "family": family, "start": start.name, "best": res.drive.name,
            "parameters": res.drive.values, "objective": res.objective,
            "worst_limit_use": res.worst_use, "feasible": res.feasible,
            "start_objective": res.start_objective, "start_worst_limit_use": res.start_use,
            "evaluations": res.evaluations}, indent=2))


def refuse_cwa_only(family: str, **given: Any) -> None:
    """Refuse CWA-only options with a family (their names in the message)."""
    bad = [k for k, v in given.items() if v]
    if bad:
        opts = ", ".join("--" + b.replace("_", "-") for b in bad)
        raise CuetuneError(f"--family {family}: {opts} work only for the CWA (leave them out; "
                           "the family's own bounds are in its file's [bounds] table)")
