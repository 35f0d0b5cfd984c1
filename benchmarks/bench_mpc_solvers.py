"""Which QP solver for the MPC family: the same QP sequence solved by DAQP, OSQP, Clarabel,
PIQP and ProxQP, per-step time (update + solve) and agreement with the best objective.

The sequence is recorded from one run of :class:`cuetune.mda.mpc.MpcDrive` on a synthetic
six-axis record on the Heliflight-R (``--scale`` 2 drives it into its limits). Each solver is
set up once and then given, per step, only what changes (the cost vector, the bounds, the
stroke rows), warm-started as its API allows. The envelope and stroke rows are soft in DAQP
(the family's solver) and hard in the others (none of them has soft rows): the comparison is
only fair on the steps where DAQP needed no softness, which the output counts.

Only DAQP is a dependency of cuetune; the others are optional here (``pip install osqp piqp
proxsuite``); a missing one is skipped.

Usage::

    python benchmarks/bench_mpc_solvers.py [--seconds 20] [--scale 2.0] [--blocks 10]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import scipy.sparse as sp

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))


def record_sequence(seconds: float, scale: float, blocks: int) -> tuple:
    """Run the MPC once and keep every step's QP data; returns (H, n_u, steps, plans)."""
    from physics_util import PLATFORM, multisine_record

    from cuetune.assess import prepare_record
    from cuetune.mda.mpc import MpcDrive

    prep = prepare_record(multisine_record(seconds, seed=3, scale=scale), PLATFORM)
    drive = MpcDrive(settings={"n_blocks": blocks})
    ctl = drive.controller(prep)
    ctl.record_qp = []
    plans = []
    inp = prep.inputs
    for k in range(prep.n):
        ctl.step(inp[k, 0:3], inp[k, 3:6], inp[k, 6:9])
        plans.append(ctl.plan.copy())
    return ctl.H, ctl.n_u, ctl.record_qp, np.array(plans), ctl.stats


def _objective(h: np.ndarray, q: np.ndarray, x: np.ndarray) -> float:
    return float(0.5 * x @ h @ x + q @ x)


class Daqp:
    name = "daqp"

    def __init__(self, h, n_u, first):
        import daqp

        q, a, lo, hi = first
        self.m = daqp.Model()
        sense = np.zeros(lo.size, dtype=np.intc)
        sense[n_u:] = 8
        self.m.setup(h, q, a, hi, lo, sense)
        self.m.settings = {"rho_soft": 1e-6, "iter_limit": 2000}

    def solve(self, q, a, lo, hi):
        if a is None:
            self.m.update(f=q, bupper=hi, blower=lo)
        else:
            self.m.update(f=q, A=a, bupper=hi, blower=lo)
        x, _, flag, _ = self.m.solve()
        return np.asarray(x), flag >= 1


class Osqp:
    name = "osqp"

    def __init__(self, h, n_u, first):
        import osqp

        q, a, lo, hi = first
        self.n_u = n_u
        full = np.vstack([np.eye(n_u), a])
        self.s = osqp.OSQP()
        self.a_sp = sp.csc_matrix(full)
        self.s.setup(sp.triu(sp.csc_matrix(h), format="csc"), q, self.a_sp, lo, hi,
                     verbose=False, eps_abs=1e-6, eps_rel=1e-6, polishing=False,
                     warm_starting=True, max_iter=20000)

    def solve(self, q, a, lo, hi):
        if a is None:
            self.s.update(q=q, l=lo, u=hi)
        else:
            full = sp.csc_matrix(np.vstack([np.eye(self.n_u), a]))
            self.s.update(q=q, l=lo, u=hi, Ax=full.data)
        r = self.s.solve()
        return np.asarray(r.x), r.info.status_val in (1, 2)


class Clarabel:
    name = "clarabel"

    def __init__(self, h, n_u, first):
        self.h = sp.triu(sp.csc_matrix(h), format="csc")
        self.n_u = n_u

    def solve(self, q, a, lo, hi):
        import clarabel

        if a is not None:
            self.a = a
        full = np.vstack([np.eye(self.n_u), self.a])
        ok = np.isfinite(hi)
        rows = sp.csc_matrix(np.vstack([full, -full]))
        b = np.concatenate([hi, -lo])
        st = clarabel.DefaultSettings()
        st.verbose = False
        s = clarabel.DefaultSolver(self.h, q, rows, b, [clarabel.NonnegativeConeT(b.size)], st)
        del ok
        r = s.solve()
        return np.asarray(r.x), str(r.status) in ("Solved", "AlmostSolved")


class Piqp:
    name = "piqp"

    def __init__(self, h, n_u, first):
        import piqp

        q, a, lo, hi = first
        self.n_u = n_u
        self.s = piqp.DenseSolver()
        self.s.settings.verbose = False
        self.s.setup(np.asfortranarray(h), q, None, None, np.asfortranarray(a), lo[n_u:],
                     hi[n_u:], lo[:n_u], hi[:n_u])

    def solve(self, q, a, lo, hi):
        n = self.n_u
        if a is None:
            self.s.update(c=q, h_l=lo[n:], h_u=hi[n:], x_l=lo[:n], x_u=hi[:n])
        else:
            self.s.update(c=q, G=np.asfortranarray(a), h_l=lo[n:], h_u=hi[n:], x_l=lo[:n],
                          x_u=hi[:n])
        status = self.s.solve()
        return np.asarray(self.s.result.x), str(status).endswith("PIQP_SOLVED")


class Proxqp:
    name = "proxsuite"

    def __init__(self, h, n_u, first):
        import proxsuite

        q, a, lo, hi = first
        self.n_u = n_u
        self.qp = proxsuite.proxqp.dense.QP(n_u, 0, a.shape[0], True)
        self.qp.settings.eps_abs = 1e-6
        self.qp.settings.initial_guess = (
            proxsuite.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT)
        self.qp.init(h, q, None, None, a, lo[n_u:], hi[n_u:], lo[:n_u], hi[:n_u])

    def solve(self, q, a, lo, hi):
        import proxsuite

        n = self.n_u
        if a is None:
            self.qp.update(g=q, l=lo[n:], u=hi[n:], l_box=lo[:n], u_box=hi[:n])
        else:
            self.qp.update(g=q, C=a, l=lo[n:], u=hi[n:], l_box=lo[:n], u_box=hi[:n])
        self.qp.solve()
        ok = self.qp.results.info.status == proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED
        return np.asarray(self.qp.results.x), ok


def replay(cls, h, n_u, steps) -> dict:
    """Solve every recorded QP with one solver; times per step, failures, objectives."""
    solver = cls(h, n_u, steps[0])
    times, objs, fails, xs = [], [], 0, []
    for q, a, lo, hi in steps:
        t0 = time.perf_counter()
        x, ok = solver.solve(q, a, lo, hi)
        times.append(time.perf_counter() - t0)
        fails += not ok
        xs.append(x)
        objs.append(_objective(h, q, x) if ok else np.nan)
    return {"times": np.array(times), "obj": np.array(objs), "fails": fails, "x": np.array(xs)}


def _violation(steps, xs) -> np.ndarray:
    out = np.empty(len(steps))
    a_last = None
    for i, ((_, a, lo, hi), x) in enumerate(zip(steps, xs, strict=True)):
        a_last = a if a is not None else a_last
        r = np.concatenate([x, a_last @ x])
        out[i] = max(np.max(lo - r), np.max(r - hi), 0.0)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--scale", type=float, default=2.0)
    ap.add_argument("--blocks", type=int, default=10)
    args = ap.parse_args(argv)
    h, n_u, steps, _, stats = record_sequence(args.seconds, args.scale, args.blocks)
    print(f"{len(steps)} QPs, {n_u} variables, {steps[0][1].shape[0]} rows + {n_u} bounds; "
          f"DAQP in the run: soft rows violated at the first point on {stats.soft_violated} "
          f"steps, clamp acted on {stats.clamped}")
    res = {}
    for cls in (Daqp, Osqp, Clarabel, Piqp, Proxqp):
        try:
            res[cls.name] = replay(cls, h, n_u, steps)
        except ImportError:
            print(f"{cls.name}: not installed, skipped")
    best = np.nanmin(np.vstack([r["obj"] for r in res.values()]), axis=0)
    scale = np.maximum(np.abs(best), 1e-9)
    print(" solver      p50 [ms]  p99 [ms]  max [ms]  failed  obj above best p99 [rel]"
          "  violation max")
    for name, r in res.items():
        t = r["times"] * 1e3
        gap = (r["obj"] - best) / scale
        viol = _violation(steps, r["x"])
        print(f" {name:10s} {np.percentile(t, 50):9.3f} {np.percentile(t, 99):9.3f} "
              f"{t.max():9.3f} {r['fails']:7d}  {np.nanpercentile(gap, 99):24.2e}"
              f"  {viol.max():13.2e}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
