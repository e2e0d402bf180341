"""System-identification benchmark: time to convergence of the output-error estimator on the three
CASES.md set-ups (real flight data) and on the C-160 stall model (simulated quasi-steady stall),
against SciPy's ``least_squares`` driving the same simulation, in the same run.

The SciPy fit minimises the same maximum-likelihood cost (det R, R diagonal) the way one does with
a least-squares solver: the relaxation strategy, weighted least squares with R fixed, then R from
the residuals, repeated until det R changes by less than 1e-4 (the estimator's criterion). Two
variants: SciPy's own forward-difference Jacobian (one simulation per parameter, each call one
simulation), and a Jacobian from the same batched n + 1 simulation the estimator uses.

Run: ``.venv/bin/python benchmarks/bench_sysid.py [--quick] [--data DIR]``; writes the "sysid"
section of docs/benchmarks.md. ``--quick`` leaves out the C-160 case (the slowest).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import machine, table, write_section  # noqa: E402

from aerolab.flight import get_case  # noqa: E402


class Counted:
    """The estimator's batch objective with a count of simulated parameter vectors."""

    def __init__(self, obj, n_samples: int, ny: int) -> None:
        self.obj, self.shape, self.count = obj, (n_samples, ny), 0

    def __call__(self, X: np.ndarray) -> np.ndarray:
        X = np.atleast_2d(X)
        self.count += X.shape[0]
        return self.obj(X).reshape(X.shape[0], *self.shape)


def scipy_fit(case, data, batched_jac: bool, tol: float = 1e-4, max_outer: int = 30):
    """det R by relaxation with ``least_squares``; returns the row values and the optimum."""
    est = case.estimator()
    start = time.perf_counter()
    obj, full, zs = est.problem(data)
    z = np.concatenate(zs, axis=0)
    sim = Counted(obj, *z.shape)
    lower, upper = full.bounds()
    theta = np.clip(full.free_values(), lower, upper)
    e = z - sim(theta)[0]
    r = np.mean(e**2, axis=0)
    det = float(np.prod(r))
    nit = 0
    for _ in range(max_outer):
        w = 1.0 / np.sqrt(r)

        def resid(th, w=w):
            return ((z - sim(th)[0]) * w).ravel()

        def jac(th, w=w):
            delta = np.where(th != 0, 1e-6 * np.abs(th), 1e-6)
            Y = sim(np.vstack([th[None], th[None] + np.diag(delta)]))
            S = (Y[1:] - Y[0][None]) / delta[:, None, None]
            return -(S * w).reshape(th.size, -1).T

        sol = least_squares(
            resid,
            theta,
            jac=jac if batched_jac else "2-point",
            bounds=(lower, upper),
            method="trf",
            x_scale="jac",
        )
        nit += sol.nfev
        theta = sol.x
        e = z - sim(theta)[0]
        r = np.mean(e**2, axis=0)
        new = float(np.prod(r))
        change = abs(det - new) / det
        det = new
        if change < tol:
            break
    wall = time.perf_counter() - start
    return wall, nit, sim.count, det, theta


def ours(case, data, method: str):
    est = case.estimator(method=method).fit(data)
    return est


def bench_case(name: str, data_dir, rows: list, summary: dict) -> None:
    case = get_case(name)
    data = case.load(data_dir)
    print(f"{name}: aerolab ...", flush=True)
    gn = ours(case, data, "gn")
    lm = ours(case, data, "lm")
    base = gn.wall_time
    rows.append(
        [name, "aerolab GN (batched n+1)", gn.nit, gn.nfev, gn.wall_time, gn.det_r, 1.0, 0.0]
    )
    rows.append(
        [
            name,
            "aerolab LM (batched n+1)",
            lm.nit,
            lm.nfev,
            lm.wall_time,
            lm.det_r,
            lm.wall_time / base,
            float(np.max(np.abs(lm.x - gn.x) / gn.std)),
        ]
    )
    for batched in (True, False):
        label = "SciPy least_squares, " + ("batched Jacobian" if batched else "2-point Jacobian")
        print(f"{name}: {label} ...", flush=True)
        wall, nit, nsim, det, theta = scipy_fit(case, data, batched)
        rows.append(
            [
                name,
                label,
                nit,
                nsim,
                wall,
                det,
                wall / base,
                float(np.max(np.abs(theta - gn.x) / gn.std)),
            ]
        )
        summary.setdefault(name, []).append(wall / base)
    summary[name + " time"] = base


def goal_text(names: list[str], summary: dict) -> str:
    real = [n for n in names if n != "c160-asymmetric-stall"]
    faster = [n for n in real if all(r > 1 for r in summary[n])]
    fast = [n for n in real if summary[n + " time"] < 1.0]
    slow = [n for n in real if n not in fast]
    return (
        f"Faster than SciPy: {len(faster)} of {len(real)} real-data cases. Under 1 s in this "
        f"run: {', '.join(f'`{n}`' for n in fast) or 'none'}"
        + (
            f"; above 1 s: {', '.join(f'`{n}`' for n in slow)} (this shared machine)"
            if slow
            else ""
        )
        + "."
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="leave out the C-160 case")
    parser.add_argument(
        "--data",
        default=None,
        help="folder of the flight data (default: $AEROLAB_SYSID_DATA or ../shared/sysid_data)",
    )
    args = parser.parse_args()
    names = ["hfb320-longitudinal", "attas-lateral", "attas-qs-stall"]
    if not args.quick:
        names.append("c160-asymmetric-stall")
    rows: list = []
    summary: dict = {}
    for name in names:
        bench_case(name, args.data if name != "c160-asymmetric-stall" else None, rows, summary)
    headers = [
        "case",
        "method",
        "iterations / LS nfev",
        "simulations",
        "wall time [s]",
        "det R",
        "time / aerolab GN",
        "max abs(dtheta) / std vs GN",
    ]
    lines = []
    for name in names:
        t = summary[name + " time"]
        ratios = ", ".join(f"{x:.2f}" for x in summary[name])
        lines.append(
            f"- `{name}`: aerolab GN converged in **{t:.2f} s**; SciPy took "
            f"{ratios} times as long (batched / 2-point Jacobian)."
        )
    md = [
        "## System identification: output error against SciPy least_squares "
        "(`benchmarks/bench_sysid.py`)",
        "",
        f"Machine: {machine()}; run {time.strftime('%Y-%m-%d')}"
        + (" (--quick)" if args.quick else "")
        + ". Shared machine (several jobs on 2 cores): absolute times are noisy, the ratios "
        "within a case come from the same run.",
        "",
        "Each fit starts from the case's start values (CASES.md; the C-160 case from its default "
        "stall parameters with the 8 initial states of the simulated quasi-steady stall free). "
        "aerolab: Gauss-Newton with step halving (and Levenberg-Marquardt), det R converged to "
        "a relative change of 1e-4, the n + 1 simulations of each iteration as one batched "
        "simulation. SciPy: `least_squares` (trf) on the residuals weighted by R^-1/2, R "
        "re-estimated after each solve until det R changes by less than 1e-4 (relaxation); "
        "'simulations' counts parameter vectors simulated. The last column is the largest "
        "distance from the aerolab GN optimum in its standard deviations.",
        "",
        table(headers, rows),
        *lines,
        "",
        "Goal (issue 4): each real-data case converged in under 1 s and faster than SciPy on "
        "the same case. " + goal_text(names, summary),
    ]
    write_section("sysid", "\n".join(md))
    print("\n".join(md))


if __name__ == "__main__":
    main()
