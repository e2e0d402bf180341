"""Airfoil benchmark: the panel solver against XFOIL, and inverse design with PARQNM.

1. Time per new geometry, 50 different NACA 4-digit sections with 160 panels, inviscid, alpha 4:
   XFOIL inside one running process (the time of 50 geometries minus that of one, over 49)
   against the panel solver one geometry per call and all 50 in one batched call. Anchor: XFOIL
   about 4 ms per new geometry. Goal: panel at most 1/4 of XFOIL's time single, 1/20 batched.
2. Inverse design NACA 0012 -> Cp of NACA 2412 at alpha 4, 16 CST variables, panel solver (target
   shape: the CST-8 fit of NACA 2412, whose Cp a CST-8 design can match exactly). Anchor: XFOIL
   inside SciPy's BFGS about 3500 evaluations and 29 s to rms dCp 2.5e-3. Goal: rms dCp <= 1e-3
   in at most 800 evaluations and 3 s.
3. XFOIL as the solver: PARQNM on 2 worker processes against 1 (goal: at least 1.8 times
   faster), and with 2n = 32 workers, each XFOIL run given the latency of a remote node, against
   QNMDIF (goal: at most 0.3 of its wall time). Each run stops at rms dCp 1e-3.

Run: ``.venv/bin/python benchmarks/bench_airfoil.py [--quick]``; writes the "airfoil" section
of docs/benchmarks.md.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine, table, write_section  # noqa: E402

from aerolab.airfoil import Airfoil, analyze, naca, xfoil  # noqa: E402
from aerolab.airfoil.inverse import (  # noqa: E402
    CpMismatch,
    Preconditioned,
    TargetCp,
    design,
    sensitivity_scaling,
)
from aerolab.airfoil.panel import default_threads, solve_arrays  # noqa: E402
from aerolab.airfoil.parameterization import CST  # noqa: E402
from aerolab.optimize import minimize, process_pool  # noqa: E402
from aerolab.optimize.problems import Costly  # noqa: E402

GOAL = 1e-3
# as `design` sets for XFOIL, whose Cp has 5 decimals
XFOIL_OPTIONS = {"maxfev": 800, "gtol": 1e-9, "fd_step": 1e-3, "fd_floor": 1e-4}


def best_of(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


# ----------------------------------------------------------------------------- 1. solver speed
def _interleaved_best(cases: dict, repeats: int) -> dict:
    """The best time of each case over ``repeats`` rounds, every round running every case once,
    so that a slow spell of the shared machine falls on all of them alike."""
    best = dict.fromkeys(cases, np.inf)
    for _ in range(repeats):
        for name, fn in cases.items():
            t0 = time.perf_counter()
            fn()
            best[name] = min(best[name], time.perf_counter() - t0)
    return best


def solver_speed(repeats: int):
    codes = [f"{m}{p}{t:02d}" for m in (0, 1, 2, 3, 4) for p in (2, 4) for t in (9, 11, 12, 15, 18)]
    foils = [naca(c, 160) for c in codes]
    assert len(foils) == 50 and len({f.name for f in foils}) == 50
    threads = default_threads()
    X = np.stack([f.x for f in foils])
    Y = np.stack([f.y for f in foils])

    def fresh():  # new Airfoil objects: each finds its leading edge again
        return [Airfoil(f.x, f.y, f.name) for f in foils]

    cases = {
        "xfoil one": lambda: xfoil.run_many(foils[:1], [4.0]),
        "xfoil fifty": lambda: xfoil.run_many(foils, [4.0]),
        "fresh": fresh,
        "analyze single": lambda: [analyze(f, 4.0) for f in fresh()],
        "analyze batched": lambda: analyze(fresh(), 4.0),
        "raw single": lambda: [solve_arrays(x, y, 4.0) for x, y in zip(X, Y, strict=True)],
        "raw one thread": lambda: solve_arrays(X, Y, 4.0, threads=1),
        "raw batched": lambda: solve_arrays(X, Y, 4.0),
    }
    t = _interleaved_best(cases, repeats)
    one = t["xfoil one"]
    x_new = (t["xfoil fifty"] - one) / 49
    per = {k: v / 50 for k, v in t.items()}
    single = per["analyze single"] - per["fresh"]
    batched = per["analyze batched"] - per["fresh"]
    ref = xfoil.run_many(foils, [4.0])
    ours = analyze(foils, 4.0)
    conv = [r.converged[0] for r in ref]
    dcl = max(abs(o.cl - r.cl[0]) for o, r, c in zip(ours, ref, conv, strict=True) if c)
    rows = [
        ["XFOIL, one process per geometry", one * 1e3, one / x_new, "-"],
        ["XFOIL, new geometry in a running process", x_new * 1e3, 1.0, "anchor 4 ms"],
        [
            "panel, solve_arrays() one per call",
            per["raw single"] * 1e3,
            per["raw single"] / x_new,
            "<= 0.25",
        ],
        [
            "panel, solve_arrays() 50 in one call, 1 thread",
            per["raw one thread"] * 1e3,
            per["raw one thread"] / x_new,
            "-",
        ],
        [
            f"panel, solve_arrays() 50 in one call, {threads} threads",
            per["raw batched"] * 1e3,
            per["raw batched"] / x_new,
            "<= 0.05",
        ],
        ["panel, analyze() one new Airfoil per call", single * 1e3, single / x_new, "-"],
        [
            f"panel, analyze() 50 new Airfoils in one call, {threads} threads",
            batched * 1e3,
            batched / x_new,
            "-",
        ],
    ]
    note = (
        f"XFOIL converged {sum(conv)} of 50; max |CL panel - CL XFOIL| over those: {dcl:.1e}. "
        "solve_arrays() is the panel solve (coordinates straight in, as inverse design calls "
        "it); the goals apply to it. analyze() on new Airfoil objects also finds each leading "
        "edge on the contour spline (for the chord and the quarter-chord point), which takes "
        "longer than the solve; an Airfoil keeps its leading edge once found. A batched call "
        f"splits its geometries over {threads} threads (the processors of this machine; 1 "
        "inside the engine's worker processes); XFOIL runs on one. Every round of the "
        f"{repeats} ran every row once, and each row keeps its best round."
    )
    return rows, note


# ----------------------------------------------------------------------------- 2. design
def _target():
    param, _ = CST.from_airfoil(naca("0012"), 8)
    shape = param.airfoil(param.fit(naca("2412")), "NACA 2412 (CST-8 fit)")
    return shape


def design_runs(quick: bool):
    from scipy.optimize import minimize as scipy_minimize

    shape = _target()
    target = TargetCp.from_airfoil(shape, 4.0)
    start = naca("0012")
    rows = []

    def add(label, run):
        hit = run.evaluations_to(GOAL)
        rows.append(
            [label, run.evaluations, "-" if hit is None else hit, run.wall_time, run.rms_dcp]
        )
        return run

    par = add("PARQNM (batches vectorized)", design(target, start, "cst:8", "parqnm"))
    add("QNMDIF", design(target, start, "cst:8", "qnmdif"))
    add("PARQNM, raw CST variables", design(target, start, "cst:8", precondition=False))
    exact = TargetCp.from_airfoil(naca("2412"), 4.0)
    add("PARQNM, target the exact NACA 2412", design(exact, start, "cst:8"))
    if not quick:
        param, x0 = CST.from_airfoil(start, 8)
        fun = CpMismatch(target, param)
        counter = {"n": 0}

        def counted(v):
            counter["n"] += 1
            return fun(v)

        t0 = time.perf_counter()
        res = scipy_minimize(counted, x0, method="BFGS", options={"maxiter": 400})
        wall = time.perf_counter() - t0
        rows.append(
            ["SciPy BFGS, raw CST variables", counter["n"], "-", wall, float(np.sqrt(res.fun))]
        )
    met = par.rms_dcp <= GOAL and par.evaluations <= 800 and par.wall_time <= 3.0
    return rows, met


# ----------------------------------------------------------------------------- 3. XFOIL
class _Stop:
    def __init__(self, rms):
        self.f = rms * rms

    def __call__(self, state):
        return state.fun <= self.f


def xfoil_parallel(latency: float, repeats: int = 3):
    shape = _target()
    start = naca("0012")
    target = TargetCp.from_airfoil(shape, 4.0, solver="xfoil")
    rows = []
    runs = {}  # the fastest run of each worker count
    for _ in range(repeats):  # 1 and 2 workers alternate, so a slow spell hits both alike
        for workers in (1, 2):
            with process_pool(workers) as pool:
                list(pool.map(abs, range(workers)))  # start the workers outside the timing
                run = design(target, start, "cst:8", solver="xfoil", executor=pool, rms_goal=GOAL)
            if workers not in runs or run.wall_time < runs[workers].wall_time:
                runs[workers] = run
    for workers, r in runs.items():
        rows.append(
            [
                f"PARQNM, {workers} process{'es' if workers > 1 else ''}",
                r.evaluations,
                r.wall_time,
                runs[1].wall_time / r.wall_time,
                r.rms_dcp,
            ]
        )
    speedup = runs[1].wall_time / runs[2].wall_time

    # the remote-node model: every XFOIL run also waits `latency` seconds
    param, x0 = CST.from_airfoil(start, 8)
    pre = Preconditioned(param, x0, sensitivity_scaling(target, param, x0))
    fun = Costly(CpMismatch(target, pre, solver="xfoil"), latency=latency)
    z0 = np.zeros(16)
    lat = {}
    t0 = time.perf_counter()
    lat["QNMDIF"] = minimize(
        fun,
        z0,
        method="qnmdif",
        options=XFOIL_OPTIONS,
        callback=_Stop(GOAL),
        quiet=True,
    )
    lat["QNMDIF"] = (lat["QNMDIF"], time.perf_counter() - t0)
    with ThreadPoolExecutor(32) as pool:  # each thread waits on its own XFOIL process
        t0 = time.perf_counter()
        res = minimize(
            fun,
            z0,
            method="parqnm",
            executor=pool,
            options=XFOIL_OPTIONS,
            callback=_Stop(GOAL),
            quiet=True,
        )
        lat["PARQNM, 32 workers"] = (res, time.perf_counter() - t0)
    base = lat["QNMDIF"][1]
    lat_rows = [
        [label, r.nfev, wall, wall / base, float(np.sqrt(r.fun))]
        for label, (r, wall) in lat.items()
    ]
    ratio = lat["PARQNM, 32 workers"][1] / base
    return rows, speedup, lat_rows, ratio


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats, shorter latency")
    args = parser.parse_args()
    if not xfoil.available():
        sys.exit("xfoil is not installed: run ./install.sh")
    repeats = 2 if args.quick else 5
    latency = 0.25 if args.quick else 1.0
    load_start = os.getloadavg()[0]
    t_start = time.perf_counter()
    speed_rows, speed_note = solver_speed(repeats)
    print(table(["solver", "ms per geometry", "/ XFOIL new geometry", "goal"], speed_rows))
    d_rows, d_met = design_runs(args.quick)
    d_table = table(
        ["run", "evaluations", f"evals to rms {GOAL:g}", "wall time [s]", "rms dCp"], d_rows
    )
    print(d_table)
    x_repeats = 3
    x_rows, speedup, lat_rows, ratio = xfoil_parallel(latency, x_repeats)
    x_table = table(["run", "evaluations", "wall time [s]", "speed-up", "rms dCp"], x_rows)
    l_table = table(["run", "evaluations", "wall time [s]", "/ QNMDIF", "rms dCp"], lat_rows)
    print(x_table)
    print(l_table)
    total = time.perf_counter() - t_start
    md = (
        "## Airfoil: panel solver against XFOIL, inverse design with PARQNM\n\n"
        f"`benchmarks/bench_airfoil.py{' --quick' if args.quick else ''}` on {machine()}, "
        f"{total:.0f} s. The machine was shared with other jobs while this ran (2 cores, "
        f"load average {load_start:.1f} at the start and {os.getloadavg()[0]:.1f} at the end), "
        "so absolute times are inflated and noisy; each ratio "
        "compares runs of the same script minutes apart. Times are the best of "
        f"{repeats} repeats where repeated.\n\n"
        "### Time per new geometry (50 NACA 4-digit sections, 160 panels, inviscid, alpha 4)\n\n"
        + table(["solver", "ms per geometry", "/ XFOIL new geometry", "goal"], speed_rows)
        + f"\n{speed_note}\n\n"
        "### Inverse design NACA 0012 -> Cp of NACA 2412, alpha 4, 16 CST variables (panel)\n\n"
        + d_table
        + "\nAnchor: XFOIL in SciPy's BFGS, about 3500 evaluations and 29 s to rms dCp 2.5e-3. "
        "Goal (PARQNM): rms dCp <= 1e-3 in <= 800 evaluations and <= 3 s: "
        f"**{'met' if d_met else 'not met'}**. Evaluations include the preconditioning batch "
        "(32 panel solves) where used. The target shape is the CST-8 fit of NACA 2412; with the "
        "exact NACA 2412 as target the rms stops at the CST-8 representation floor.\n\n"
        "### XFOIL as the solver (inviscid; a batch is one XFOIL process per worker), "
        "to rms dCp 1e-3\n\n"
        + x_table
        + f"\nBest of {x_repeats} runs per worker count, 1 and 2 processes alternating.\n"
        + f"\nGoal: 2 processes at least 1.8 times faster than 1: speed-up {speedup:.2f} "
        f"(**{'met' if speedup >= 1.8 else 'not met'}**).\n\n"
        f"Each XFOIL run also waits {latency * 1e3:g} ms, the latency of a remote node; PARQNM "
        "on 2n = 32 workers (threads, each waiting on its own XFOIL process) against QNMDIF:\n\n"
        + l_table
        + f"\nGoal: at most 0.3 of QNMDIF's wall time: {ratio:.2f} "
        f"(**{'met' if ratio <= 0.3 else 'not met'}**).\n"
    )
    write_section("airfoil", md)
    print(f"wrote the airfoil section of docs/benchmarks.md ({total:.0f} s)")


if __name__ == "__main__":
    main()
