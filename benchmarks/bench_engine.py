"""Engine benchmark: PARQNM, QNMDIF and SciPy's BFGS on Rosenbrock-10, side by side.

1. CPU-bound evaluations (about 20 ms of computation each): PARQNM on 2 worker processes against
   PARQNM serial (goal: speed-up >= 1.8), with QNMDIF and SciPy's BFGS serial for reference.
2. The paper's setting: each evaluation waits about 50 ms on a remote solver, PARQNM with 2n
   workers (threads, each waiting on its evaluation) against QNMDIF (goal: PARQNM's wall time
   at most 0.25 of QNMDIF's).
3. Dask overhead: 0.5 s evaluations through a local Dask cluster against a process pool of the
   same size (goal: under 5 %).

Run: ``.venv/bin/python benchmarks/bench_engine.py [--quick]``; writes the "engine" section of
docs/benchmarks.md.
"""

from __future__ import annotations

import argparse
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
from scipy.optimize import minimize as scipy_minimize

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine, table, write_section  # noqa: E402

from aerolab.optimize import minimize, process_pool  # noqa: E402
from aerolab.optimize.problems import Costly, rosenbrock  # noqa: E402

N = 10


def ours(label, fun, x0, **kwargs):
    res = minimize(fun, x0, quiet=True, **kwargs)
    err = float(np.max(np.abs(res.x - 1)))
    return [label, res.nit, res.nfev, res.wall_time, err]


def scipys(label, fun, x0):
    start = time.perf_counter()
    res = scipy_minimize(fun, x0, method="BFGS")
    wall = time.perf_counter() - start
    return [label, res.nit, res.nfev, wall, float(np.max(np.abs(res.x - 1)))]


def with_ratios(rows, base_label):
    base = next(r[3] for r in rows if r[0] == base_label)
    return [[*r, base / r[3]] for r in rows]


def cpu_bound(seconds: float):
    fun = Costly(rosenbrock, cpu=seconds)
    x0 = np.zeros(N)
    rows = [ours("PARQNM serial", fun, x0)]
    with process_pool(2) as pool:
        pool.submit(int, 0).result()  # start the workers outside the timing
        rows.append(ours("PARQNM, 2 processes", fun, x0, executor=pool))
    rows.append(ours("QNMDIF serial", fun, x0, method="qnmdif"))
    rows.append(scipys("SciPy BFGS serial", fun, x0))
    return with_ratios(rows, "PARQNM serial")


def latency_bound(seconds: float):
    fun = Costly(rosenbrock, latency=seconds)
    x0 = np.zeros(N)
    rows = [ours("QNMDIF serial", fun, x0, method="qnmdif")]
    # 2n workers that wait on remote solvers: threads (a local pool is capped at 4 processes
    # a CPU, executors.max_workers, and a process that only waits needs no core of its own)
    with ThreadPoolExecutor(2 * N) as pool:
        list(pool.map(time.sleep, [0.2] * (2 * N)))  # start every worker outside the timing
        rows.append(ours(f"PARQNM, {2 * N} threads", fun, x0, executor=pool))
    rows.append(scipys("SciPy BFGS serial", fun, x0))
    return with_ratios(rows, "QNMDIF serial")


def dask_overhead(seconds: float, iterations: int):
    from distributed import Client, LocalCluster

    fun = Costly(rosenbrock, latency=seconds)
    x0 = np.array([-1.2, 1.0])
    options = {"maxiter": iterations}
    with process_pool(2) as pool:
        list(pool.map(time.sleep, [0.2, 0.2]))
        list(pool.map(fun, [x0, x0]))  # each worker unpickles the objective once, untimed
        pool_res = minimize(fun, x0, executor=pool, options=options, quiet=True)
    with (
        LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cluster,
        Client(cluster) as client,
    ):
        client.run(fun, x0)  # the same untimed warm-up on every Dask worker
        dask_res = minimize(
            fun, x0, executor=client.get_executor(pure=False), options=options, quiet=True
        )
    assert np.array_equal(pool_res.x, dask_res.x)
    ideal = sum(np.ceil(k / 2) for k in pool_res.evaluations.batch_computed) * seconds
    return [
        ["process pool, 2 workers", pool_res.nfev, pool_res.wall_time, pool_res.wall_time / ideal],
        [
            "Dask LocalCluster, 2 workers",
            dask_res.nfev,
            dask_res.wall_time,
            dask_res.wall_time / ideal,
        ],
    ], dask_res.wall_time / pool_res.wall_time - 1.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="shorter evaluations, for a smoke run")
    args = parser.parse_args()
    cpu, latency, dask_eval = (0.002, 0.005, 0.05) if args.quick else (0.02, 0.05, 0.5)
    headers = ["run", "iterations", "evaluations", "wall time [s]", "max abs(x - 1)", "speed-up"]

    print("1. CPU-bound evaluations ...", flush=True)
    cpu_rows = cpu_bound(cpu)
    speedup = next(r[-1] for r in cpu_rows if r[0] == "PARQNM, 2 processes")
    print("2. latency-bound evaluations ...", flush=True)
    lat_rows = latency_bound(latency)
    parqnm_row = next(r for r in lat_rows if r[0].startswith("PARQNM"))
    time_ratio = 1.0 / parqnm_row[-1]
    print("3. Dask overhead ...", flush=True)
    dask_rows, overhead = dask_overhead(dask_eval, iterations=4)

    md = [
        "## Engine: PARQNM, QNMDIF and SciPy BFGS on Rosenbrock-10 (`benchmarks/bench_engine.py`)",
        "",
        f"Machine: {machine()}; run {time.strftime('%Y-%m-%d')}"
        + (" (--quick)" if args.quick else "")
        + ". Start at the origin, default options.",
        "",
        f"### 1. CPU-bound evaluations ({cpu * 1e3:g} ms of computation each)",
        "",
        "Speed-up is the wall time of PARQNM serial over the row's.",
        "",
        table(headers, cpu_rows),
        f"PARQNM on 2 processes against serial: speed-up **{speedup:.2f}** (goal >= 1.8, ideal 2).",
        "",
        f"### 2. Remote-solver latency ({latency * 1e3:g} ms wait per evaluation, "
        f"2n = {2 * N} workers)",
        "",
        "Speed-up is the wall time of QNMDIF serial over the row's.",
        "",
        table(headers, lat_rows),
        f"PARQNM's wall time is **{time_ratio:.3f}** of QNMDIF's (goal <= 0.25).",
        "",
        f"### 3. Dask overhead ({dask_eval:g} s evaluations, Rosenbrock-2, 4 iterations)",
        "",
        "The last column is the wall time over the ideal: the sum over batches of",
        "ceil(points computed / workers) x evaluation time.",
        "",
        table(["executor", "evaluations", "wall time [s]", "wall / ideal"], dask_rows),
        f"Dask against the process pool: overhead **{overhead * 100:.1f} %** (goal < 5 %).",
    ]
    write_section("engine", "\n".join(md))
    print("\n".join(md))


if __name__ == "__main__":
    main()
