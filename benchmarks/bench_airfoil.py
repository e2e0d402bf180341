"""Airfoil benchmark: the panel solver against XFOIL, and inverse design with PARQNM.

1. Time per new geometry, 50 different NACA 4-digit sections with 160 panels, inviscid, alpha 4:
   XFOIL inside one running process (the time of 50 geometries minus that of one, over 49) and
   xfoil.sweep() on 2 threads (one XFOIL process a geometry, on the machine's cores), against the
   panel solver one geometry per call and all 50 in one batched call. Anchor: XFOIL about 4 ms
   per new geometry. Goals: the solve at most 1/4 of XFOIL's time single, 1/20 batched;
   analyze() on 50 new Airfoil objects in one call at most 1/20 of xfoil.sweep()'s time a
   geometry (issue 10). ``--speed`` runs this part alone.
2. Inverse design NACA 0012 -> Cp of NACA 2412 at alpha 4, 16 CST variables, panel solver (target
   shape: the CST-8 fit of NACA 2412, whose Cp a CST-8 design can match exactly). Anchor: XFOIL
   inside SciPy's BFGS about 3500 evaluations and 29 s to rms dCp 2.5e-3. Goal: rms dCp <= 1e-3
   in at most 800 evaluations and 3 s.
3. XFOIL as the solver: PARQNM on 2 worker processes against 1 (goal: at least 1.8 times
   faster), and with 2n = 32 workers, each XFOIL run given the latency of a remote node, against
   QNMDIF (goal: at most 0.3 of its wall time). Each run stops at rms dCp 1e-3.
4. The study (`aerolab airfoil study`, exact NACA 2412 target): PARQNM on the machine's cores
   and in-process against QNMDIF, the measured wall time and the modelled time of 2n processors
   with a 60 s solver (``--study-only``: this part alone).
5. ``params="auto"`` on realizable targets (NACA 4- and 5-digit, reflexed, thick,
   Karman-Trefftz) from NACA 0012 on one core, and the XFOIL + SciPy BFGS anchor on the exact
   NACA 2412 in the same run (``--auto-only``: this part alone). Goals: rms dCp <= 2e-3 and
   shape error <= 2e-3 chord in <= 3000 evaluations and <= 20 s each.
6. Viscous ``params="auto"`` (XFOIL, Re 1e6 and 3e5, Ncrit 9, 120 XFOIL panels) from NACA 0012 to
   the viscous Cp of exact NACA sections, in this process (``--viscous-only``: this part alone).
   Goal: rms dCp <= 3e-3 on every row.

Run: ``.venv/bin/python benchmarks/bench_airfoil.py [--quick] [--speed]``; writes the "airfoil"
section of docs/benchmarks.md (``--speed``: only its time per new geometry).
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
from _common import DOC, machine, table, write_section  # noqa: E402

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
SPEED_HEADERS = ["solver", "ms per geometry", "/ XFOIL new geometry", "/ XFOIL sweep", "goal"]
XFOIL_THREADS = 2  # xfoil.sweep's threads, each waiting on its own XFOIL process


def _call(fn):
    return fn()


def _interleaved_best(cases: dict, repeats: int) -> dict:
    """The best time of each case over ``repeats`` rounds, every round running every case once,
    so that a slow spell of the shared machine falls on all of them alike. A case is a callable,
    or a pair ``(setup, run)`` whose ``run(setup())`` alone is timed (new objects each round)."""
    best = dict.fromkeys(cases, np.inf)
    for _ in range(repeats):
        for name, case in cases.items():
            fn, arg = (case[1], case[0]()) if isinstance(case, tuple) else (_call, case)
            t0 = time.perf_counter()
            fn(arg)
            best[name] = min(best[name], time.perf_counter() - t0)
    return best


def solver_speed(repeats: int):
    codes = [f"{m}{p}{t:02d}" for m in (0, 1, 2, 3, 4) for p in (2, 4) for t in (9, 11, 12, 15, 18)]
    foils = [naca(c, 160) for c in codes]
    n = len(foils)
    assert n == 50 and len({f.name for f in foils}) == 50
    threads = default_threads()
    X = np.stack([f.x for f in foils])
    Y = np.stack([f.y for f in foils])

    def fresh():  # new Airfoil objects, made outside the timing: each finds its leading edge
        return [Airfoil(f.x, f.y, f.name) for f in foils]

    # warm-up, outside every timing: the compiled kernels load (or compile), the solver's
    # threads start, the XFOIL library and first processes start
    t0 = time.perf_counter()
    analyze(fresh()[: 2 * threads * 4], 4.0)
    warm_panel = time.perf_counter() - t0
    t0 = time.perf_counter()
    xfoil.sweep(foils[:XFOIL_THREADS], [4.0], executor=XFOIL_THREADS)
    warm_xfoil = time.perf_counter() - t0

    # XFOIL's strictest side-by-side time: the batch in XFOIL_THREADS running processes at once
    halves = [foils[k::XFOIL_THREADS] for k in range(XFOIL_THREADS)]
    pool = ThreadPoolExecutor(XFOIL_THREADS)
    cases = {
        "xfoil one": lambda: xfoil.run_many(foils[:1], [4.0]),
        "xfoil fifty": lambda: xfoil.run_many(foils, [4.0]),
        "xfoil sweep": lambda: xfoil.sweep(foils, [4.0], executor=XFOIL_THREADS),
        "xfoil halves": lambda: list(pool.map(lambda fs: xfoil.run_many(fs, [4.0]), halves)),
        "analyze single": (fresh, lambda fs: [analyze(f, 4.0) for f in fs]),
        "analyze batched": (fresh, lambda fs: analyze(fs, 4.0)),
        "raw single": lambda: [solve_arrays(x, y, 4.0) for x, y in zip(X, Y, strict=True)],
        "raw one thread": lambda: solve_arrays(X, Y, 4.0, threads=1),
        "raw batched": lambda: solve_arrays(X, Y, 4.0),
    }
    t = _interleaved_best(cases, repeats)
    pool.shutdown()
    one = t["xfoil one"]
    x_new = (t["xfoil fifty"] - one) / (n - 1)
    per = {k: v / n for k, v in t.items()}
    sweep = per["xfoil sweep"]
    ref = xfoil.run_many(foils, [4.0])
    ours = analyze(foils, 4.0)
    conv = [r.converged[0] for r in ref]
    dcl = max(abs(o.cl - r.cl[0]) for o, r, c in zip(ours, ref, conv, strict=True) if c)

    def row(label, seconds, goal="-"):
        return [label, seconds * 1e3, seconds / x_new, seconds / sweep, goal]

    rows = [
        row("XFOIL, one process per geometry", one),
        row("XFOIL, new geometry in a running process", x_new, "anchor 4 ms"),
        row(f"XFOIL, xfoil.sweep() on {XFOIL_THREADS} threads (a process each)", sweep),
        row(
            f"XFOIL, run_many() in {XFOIL_THREADS} processes at once ({n // XFOIL_THREADS} each)",
            per["xfoil halves"],
        ),
        row("panel, solve_arrays() one per call", per["raw single"], "<= 0.25 (new geometry)"),
        row(f"panel, solve_arrays() {n} in one call, 1 thread", per["raw one thread"]),
        row(
            f"panel, solve_arrays() {n} in one call, {threads} threads",
            per["raw batched"],
            "<= 0.05 (new geometry)",
        ),
        row("panel, analyze() one new Airfoil per call", per["analyze single"]),
        row(
            f"panel, analyze() {n} new Airfoils in one call, {threads} threads",
            per["analyze batched"],
            "<= 0.05 (sweep)",
        ),
    ]
    met = per["analyze batched"] <= 0.05 * sweep
    note = (
        f"XFOIL converged {sum(conv)} of {n}; max |CL panel - CL XFOIL| over those: {dcl:.1e}. "
        "solve_arrays() is the panel solve on coordinates (as inverse design calls it). "
        "analyze() gets new Airfoil objects each round (made outside the timing), so it finds "
        "every leading edge again: one batched search for the whole call "
        "(`geometry.leading_edge_arrays`). The goal of issue 10 (analyze() on many new "
        "airfoils in one call at most 1/20 of XFOIL's time a new geometry, both on the "
        f"machine's cores) compares it with xfoil.sweep() on {XFOIL_THREADS} threads, each "
        f"running one XFOIL process a geometry: {per['analyze batched'] / sweep:.3f} "
        f"(**{'met' if met else 'not met'}**). Against a new geometry inside one running XFOIL "
        f"process, which pays no process start, it is {per['analyze batched'] / x_new:.3f}, "
        f"and against the batch in {XFOIL_THREADS} such processes side by side (XFOIL on the "
        f"same cores) {per['analyze batched'] / per['xfoil halves']:.3f}. "
        f"A batched call splits its geometries over {threads} threads (the processors of this "
        "machine; 1 inside the engine's worker processes). Every round of the "
        f"{repeats} ran every row once, and each row keeps its best round. Warm-up, before "
        f"every timing: the first analyze() {warm_panel:.2f} s (the compiled kernels loaded "
        f"and the solver threads started), the first xfoil.sweep() {warm_xfoil:.2f} s."
    )
    return rows, note


SPEED_HEADING = (
    "### Time per new geometry (50 NACA 4-digit sections, 160 panels, inviscid, alpha 4)"
)


def speed_section(rows, note: str, preface: str = "") -> str:
    """The Markdown of the time-per-new-geometry part of the airfoil section."""
    return f"{SPEED_HEADING}\n\n{preface}" + table(SPEED_HEADERS, rows) + f"\n{note}\n\n"


def write_speed_section(rows, note: str, repeats: int, load_start: float) -> None:
    """Replace only the time-per-new-geometry part of docs/benchmarks.md's airfoil section (a
    ``--speed`` run), from its heading to the next heading of the section."""
    preface = (
        f"`benchmarks/bench_airfoil.py --speed` on {machine()} (shared with other jobs: load "
        f"average {load_start:.1f} at the start, {os.getloadavg()[0]:.1f} at the end); best of "
        f"{repeats} rounds.\n\n"
    )
    text = DOC.read_text()
    begin = text.index("<!-- begin airfoil -->")
    start = text.index("### Time per new geometry", begin)
    end = text.index("\n### ", start) + 1
    DOC.write_text(text[:start] + speed_section(rows, note, preface) + text[end:])
    print("wrote the time per new geometry of docs/benchmarks.md")


# ----------------------------------------------------------------------------- 2. design
def _target():
    param, _ = CST.from_airfoil(naca("0012"), 8)
    shape = param.airfoil(param.fit(naca("2412")), "NACA 2412 (CST-8 fit)")
    return shape


def design_runs(quick: bool):
    from scipy.optimize import minimize as scipy_minimize

    shape = _target()
    target = TargetCp.from_airfoil(shape, 4.0, n_panels=None)  # on the CST nodes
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


# ----------------------------------------------------------------------------- 4. the study
STUDY_HEADERS = [
    "run",
    "study",
    "evaluations",
    "rounds (2n procs)",
    "measured wall time [s]",
    "modelled time [h]",
    "rms dCp",
    "max shape error [c]",
]


def study_columns(solver_seconds: float = 60.0):
    """The study (`aerolab airfoil study`) as the command runs it, PARQNM on the machine's cores
    (its default) and in-process (``--workers 0``): each row's measured wall time on this
    machine and its modelled time (rounds x ``solver_seconds``, 2n processors). Returns the
    rows, the warm-up times and the measured and modelled PARQNM/QNMDIF ratios."""
    from aerolab.studies import airfoil_design

    rows, notes = [], []
    for workers in dict.fromkeys((airfoil_design.default_workers(), 0)):
        study = airfoil_design.run(workers=workers, solver_seconds=solver_seconds)
        where = f"{workers} processes" if workers > 1 else "in-process"
        par, seq = study.rows
        for r in study.rows:
            rows.append(
                [
                    r.label,
                    f"--workers {workers}",
                    r.evaluations,
                    r.rounds,
                    r.wall_time,
                    r.modelled_time / 3600.0,
                    r.rms_dcp,
                    r.max_shape_error,
                ]
            )
        notes.append(
            f"PARQNM {where}: warm-up {study.warmup_seconds:.2f} s (outside the timed runs); "
            f"measured PARQNM/QNMDIF {par.wall_time / seq.wall_time:.2f}, modelled "
            f"{par.modelled_time / seq.modelled_time:.3f}"
        )
    return rows, notes, par_params(study)


def par_params(study) -> str:
    return next(iter(study.runs.values())).params


def study_markdown(rows, notes, params: str, solver_seconds: float, header: str) -> str:
    """The study's section of docs/benchmarks.md."""
    return (
        "## Airfoil study: measured and modelled columns (`benchmarks/bench_airfoil.py`)\n\n"
        + header
        + "\n\n"
        "NACA 0012 to the Cp of the exact NACA 2412 at alpha 4, panel solver, parameterization "
        f"{params}, as `aerolab airfoil study` runs it. *Measured*: the wall time of each run "
        "on this machine, after the warm-up. *Modelled*: the paper's setting, 2n processors and "
        f"a solver of {solver_seconds:g} s a run: rounds x {solver_seconds:g} s (QNMDIF: every "
        "evaluation a round; PARQNM: every batch of up to 2n points).\n\n"
        + table(STUDY_HEADERS, rows)
        + "\n"
        + "".join(f"- {n}.\n" for n in notes)
    )


# ----------------------------------------------------------------------------- 5. auto
#: Realizable targets of params="auto": (label, airfoil factory, alpha). Each starts from NACA
#: 0012 (with the target's trailing-edge gap, design()'s default).
REALIZABLE = [
    ("NACA 2412", lambda: naca("2412", 400), 4.0),
    ("NACA 4412", lambda: naca("4412", 400), 2.0),
    ("NACA 6409", lambda: naca("6409", 400), 3.0),
    ("NACA 23012", lambda: naca("23012", 400), 4.0),
    ("NACA 23015", lambda: naca("23015", 400), 2.0),
    ("NACA 23112 (reflexed)", lambda: naca("23112", 400), 3.0),
    ("NACA 25112 (reflexed)", lambda: naca("25112", 400), 3.0),
    ("NACA 0024", lambda: naca("0024", 400), 2.0),
    ("NACA 4424", lambda: naca("4424", 400), 3.0),
    ("NACA 23021", lambda: naca("23021", 400), 3.0),
    ("NACA 0006", lambda: naca("0006", 400), 2.0),
    ("Karman-Trefftz -0.1+0.1i, 10 deg", lambda: _karman_trefftz(-0.1 + 0.1j, 10.0), 3.0),
    ("Karman-Trefftz -0.08+0.05i, 5 deg", lambda: _karman_trefftz(-0.08 + 0.05j, 5.0), 2.0),
]
AUTO_HEADERS = [
    "section",
    "alpha [deg]",
    "rms dCp",
    "shape error [c]",
    "evaluations",
    "evals to rms 2e-3",
    "wall time [s], 1 core",
]


def _karman_trefftz(zeta0: complex, tau_deg: float, n: int = 4001) -> Airfoil:
    """The exact Karman-Trefftz contour (as in tests/test_airfoil_auto.py), unit chord."""
    k = 2.0 - tau_deg / 180.0
    radius, beta = abs(1.0 - zeta0), -np.angle(1.0 - zeta0)
    zeta = zeta0 + radius * np.exp(1j * (-beta + np.linspace(0.0, 2.0 * np.pi, n)))
    with np.errstate(all="ignore"):
        r = ((zeta - 1.0) / (zeta + 1.0)) ** k
        z = k * (1.0 + r) / (1.0 - r)
    z[0] = z[-1] = k
    return Airfoil(z.real, z.imag, f"KT {zeta0}").normalize()


def realizable_targets():
    """params="auto" on every REALIZABLE section, the panel solver on one thread."""
    from aerolab.airfoil.geometry import shape_error

    rows = []
    old = os.environ.get("AEROLAB_NUM_THREADS")
    os.environ["AEROLAB_NUM_THREADS"] = "1"  # one core: the batched solve is not split
    try:
        design(TargetCp.from_airfoil(naca("2412"), 4.0), naca("0012"), options={"maxfev": 60})
        for label, make, alpha in REALIZABLE:
            true = make()
            run = design(TargetCp.from_airfoil(true, alpha), naca("0012"))
            hit = run.evaluations_to(2e-3)
            rows.append(
                [
                    label,
                    alpha,
                    run.rms_dcp,
                    shape_error(run.airfoil, true),
                    run.evaluations,
                    "-" if hit is None else hit,
                    run.wall_time,
                ]
            )
            print(table(AUTO_HEADERS, rows[-1:]).splitlines()[-1], flush=True)
    finally:
        if old is None:
            os.environ.pop("AEROLAB_NUM_THREADS", None)
        else:
            os.environ["AEROLAB_NUM_THREADS"] = old
    return rows


def xfoil_bfgs_anchor(maxiter: int = 200):
    """The issue's anchor: XFOIL (inviscid) under SciPy's plain BFGS, NACA 0012 -> XFOIL's Cp of
    the exact NACA 2412 at 4 deg, 16 CST variables (forward differences of 1e-4: XFOIL's Cp has
    5 decimals), one XFOIL process an evaluation; and params="auto" with the panel solver on
    the panel Cp of the same section, side by side."""
    from scipy.optimize import minimize as scipy_minimize

    from aerolab.airfoil.geometry import shape_error

    true = naca("2412")
    start = naca("0012")
    target = TargetCp.from_airfoil(true, 4.0, solver="xfoil")
    param, x0 = CST.from_airfoil(start, 8)
    fun = CpMismatch(target, param, solver="xfoil")
    counter = {"n": 0, "best": np.inf}

    def counted(v):
        counter["n"] += 1
        try:
            f = float(fun(v))
        except Exception:  # noqa: BLE001 - a design XFOIL cannot solve: a bad point for BFGS
            return 1.0
        counter["best"] = min(counter["best"], f)
        return f

    t0 = time.perf_counter()
    res = scipy_minimize(counted, x0, method="BFGS", options={"maxiter": maxiter, "eps": 1e-4})
    wall = time.perf_counter() - t0
    anchor = ["XFOIL + SciPy BFGS, cst:8", counter["n"], wall, float(np.sqrt(res.fun))]
    anchor.append(shape_error(param.airfoil(res.x), true))
    old = os.environ.get("AEROLAB_NUM_THREADS")
    os.environ["AEROLAB_NUM_THREADS"] = "1"
    try:
        ours = design(TargetCp.from_airfoil(true, 4.0), start)
    finally:
        if old is None:
            os.environ.pop("AEROLAB_NUM_THREADS", None)
        else:
            os.environ["AEROLAB_NUM_THREADS"] = old
    mine = ["panel + auto (PARQNM, then LM)", ours.evaluations, ours.wall_time, ours.rms_dcp]
    mine.append(shape_error(ours.airfoil, true))
    mine.append(ours.evaluations_to(anchor[3]))  # evaluations to the anchor's final rms
    return [anchor, mine]


ANCHOR_HEADERS = ["run", "evaluations", "wall time [s]", "rms dCp", "shape error [c]"]


def auto_section(t0: float, flag: str) -> str:
    load = os.getloadavg()[0]
    rows = realizable_targets()
    r_table = table(AUTO_HEADERS, rows)
    print(r_table)
    anchor = xfoil_bfgs_anchor() if xfoil.available() else []
    a_table = (
        table(ANCHOR_HEADERS, [r[:5] for r in anchor]) if anchor else "(xfoil not installed)\n"
    )
    print(a_table)
    worst = max(r[2] for r in rows), max(r[3] for r in rows), max(r[4] for r in rows)
    slowest = max(r[6] for r in rows)
    met = worst[0] <= 2e-3 and worst[1] <= 2e-3 and worst[2] <= 3000 and slowest <= 20
    ratio = ""
    if anchor:
        ratio = (
            f"params=auto against the anchor: {anchor[1][1] / anchor[0][1]:.2f} of its "
            f"evaluations and {anchor[1][2] / anchor[0][2]:.2f} of its wall time, at rms "
            f"{anchor[1][3]:.2g} against {anchor[0][3]:.2g}"
        )
        hit = anchor[1][5]
        ratio += (
            "; auto never reached the anchor's final rms.\n"
            if hit is None
            else f"; auto passed the anchor's final rms after {hit} evaluations "
            f"({hit / anchor[0][1]:.2f} of the anchor's).\n"
        )
    return (
        "## Airfoil: any realizable target with params=auto\n\n"
        f"`benchmarks/bench_airfoil.py{' ' + flag if flag else ''}` on {machine()}, "
        f"{time.perf_counter() - t0:.0f} s, load average {load:.1f} at the start and "
        f"{os.getloadavg()[0]:.1f} at the end (a shared, noisy machine: one run each). "
        "NACA 0012 to the panel Cp of each section (on its `repanel(160)` nodes, the rule of "
        "the designs), `design()`'s defaults (params auto, PARQNM for the CST stage, 3000 "
        "evaluations at most), the panel solver on one thread (`AEROLAB_NUM_THREADS=1`).\n\n"
        + r_table
        + f"\nGoals: rms dCp <= 2e-3, shape error <= 2e-3 chord, <= 3000 evaluations and "
        f"<= 20 s on one core: worst rms {worst[0]:.2g}, worst shape error {worst[1]:.2g}, "
        f"most evaluations {worst[2]}, slowest {slowest:.1f} s "
        f"(**{'met' if met else 'not met'}**).\n\n"
        "### The anchor: XFOIL under SciPy's BFGS, in the same run\n\n"
        "NACA 0012 to the exact NACA 2412 at 4 deg. The anchor: XFOIL 6.99 inviscid as the "
        "solver (its own Cp of NACA 2412 as the target), 16 CST variables, "
        "`scipy.optimize.minimize(method='BFGS', eps=1e-4)` (forward differences above XFOIL's "
        "5 decimals), one XFOIL process per evaluation. Ours: the panel solver, params auto. "
        "The issue quotes 3523 evaluations, 29 s, rms 2.5e-3 for the anchor; on the exact "
        "section a CST-8 design, the anchor's included, stops at the CST-8 floor (about "
        "1e-2).\n\n" + a_table + "\n" + ratio
    )


# ----------------------------------------------------------------------------- 6. viscous
#: Viscous targets: (section, alpha, Reynolds number), 120 XFOIL panels, Ncrit 9.
VISCOUS = [
    ("2412", 2.0, 1e6),
    ("2412", 3.0, 1e6),
    ("2412", 4.0, 1e6),
    ("4412", 2.0, 1e6),
    ("4412", 3.0, 1e6),
    ("23012", 2.0, 1e6),
    ("23012", 3.0, 1e6),
    ("2412", 3.0, 3e5),
]
VISCOUS_PANELS = 120
VISCOUS_HEADERS = [
    "section, alpha, Re",
    "rms dCp start",
    "rms dCp",
    "evaluations",
    "failed",
    "shape error [c]",
    "wall time [s]",
]


def viscous_section(t0: float, flag: str) -> str:
    load = os.getloadavg()[0]
    rows = []
    for sec, alpha, re in VISCOUS:
        true = naca(sec, 160)
        kw = {"solver": "xfoil", "re": re, "xfoil_panels": VISCOUS_PANELS}
        target = TargetCp.from_airfoil(true, alpha, **kw)
        run = design(
            target,
            naca("0012", 160),
            "auto",
            n_panels=VISCOUS_PANELS,
            rms_goal=3e-3,
            options={"maxfev": 1500},
            **kw,
        )
        rows.append(
            [
                f"NACA {sec}, {alpha:g} deg, {re:.0e}",
                run.rms_dcp_start,
                run.rms_dcp,
                run.evaluations,
                run.result.evaluations.failed,
                run.max_shape_error,
                run.wall_time,
            ]
        )
        print(table(VISCOUS_HEADERS, rows[-1:]).splitlines()[-1], flush=True)
    v_table = table(VISCOUS_HEADERS, rows)
    worst = max(r[2] for r in rows)
    return (
        "## Airfoil: viscous design with params=auto\n\n"
        f"`benchmarks/bench_airfoil.py{' ' + flag if flag else ''}` on {machine()}, "
        f"{time.perf_counter() - t0:.0f} s, load average {load:.1f} at the start and "
        f"{os.getloadavg()[0]:.1f} at the end (a shared, noisy machine: one run each). "
        "NACA 0012 to XFOIL's viscous Cp of each exact section (Ncrit 9, "
        f"{VISCOUS_PANELS} XFOIL panels for target and designs), `design()` with params auto, "
        '`rms_goal=3e-3`, at most 1500 evaluations, in this process. "failed": evaluations '
        "XFOIL did not converge on, after the retry from neighbouring angles.\n\n"
        + v_table
        + f"\nGoal: rms dCp <= 3e-3 on every row: worst {worst:.2g} "
        f"(**{'met' if worst <= 3e-3 else 'not met'}**).\n"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats, shorter latency")
    parser.add_argument(
        "--speed",
        action="store_true",
        help="only the time per new geometry (rewrites only that part of docs/benchmarks.md)",
    )
    parser.add_argument(
        "--study-only", action="store_true", help="only the study's measured and modelled columns"
    )
    parser.add_argument(
        "--auto-only",
        action="store_true",
        help="only the realizable targets of params=auto and the XFOIL+BFGS anchor",
    )
    parser.add_argument(
        "--viscous-only", action="store_true", help="only the viscous designs of params=auto"
    )
    args = parser.parse_args()
    if args.viscous_only:
        if not xfoil.available():
            sys.exit("xfoil is not installed: run ./install.sh")
        write_section("airfoil-viscous", viscous_section(time.perf_counter(), "--viscous-only"))
        print("wrote the airfoil-viscous section of docs/benchmarks.md")
        return
    if args.study_only:
        _study_section(time.perf_counter(), "--study-only")
        return
    if args.auto_only:
        write_section("airfoil-auto", auto_section(time.perf_counter(), "--auto-only"))
        print("wrote the airfoil-auto section of docs/benchmarks.md")
        return
    if not xfoil.available():
        sys.exit("xfoil is not installed: run ./install.sh")
    repeats = 2 if args.quick else 5
    latency = 0.25 if args.quick else 1.0
    load_start = os.getloadavg()[0]
    t_start = time.perf_counter()
    speed_rows, speed_note = solver_speed(repeats)
    print(table(SPEED_HEADERS, speed_rows))
    print(speed_note)
    if args.speed:
        write_speed_section(speed_rows, speed_note, repeats, load_start)
        return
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
        + speed_section(speed_rows, speed_note)
        + "### Inverse design NACA 0012 -> Cp of NACA 2412, alpha 4, 16 CST variables (panel)\n\n"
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
    _study_section(time.perf_counter(), "--quick" if args.quick else "")
    flag = "--quick" if args.quick else ""
    write_section("airfoil-auto", auto_section(time.perf_counter(), flag))
    write_section("airfoil-viscous", viscous_section(time.perf_counter(), flag))


def _study_section(t0: float, flag: str) -> None:
    load = os.getloadavg()[0]
    rows, notes, params = study_columns()
    print(table(STUDY_HEADERS, rows))
    header = (
        f"`benchmarks/bench_airfoil.py{' ' + flag if flag else ''}` on {machine()}, "
        f"{time.perf_counter() - t0:.0f} s, load average {load:.1f} at the start and "
        f"{os.getloadavg()[0]:.1f} at the end (a shared, noisy machine: one run each)."
    )
    write_section("airfoil-study", study_markdown(rows, notes, params, 60.0, header))
    print("wrote the airfoil-study section of docs/benchmarks.md")


if __name__ == "__main__":
    main()
