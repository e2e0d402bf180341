"""Inverse design: find the shape whose pressure distribution matches a target.

The objective (`CpMismatch`) is a picklable frozen dataclass: a design vector goes through a
parameterization (CST or Hicks-Henne) to a contour, a solver (the panel method, or XFOIL) gives its
Cp, and the mismatch is the mean square difference from the target Cp over common x stations on
both surfaces, plus a quadratic penalty where the thickness (trailing edge included) falls below
``min_thickness``. With the panel solver the objective is vectorized: a whole batch of design
vectors (a PARQNM gradient stencil or line search) is one batched solve.

`design` runs it through `aerolab.optimize.minimize` (PARQNM by default) on any executor. By
default it first rescales the design variables (`Preconditioned`, `sensitivity_scaling`): one
batch of 2n central differences of the Cp residuals at the start shape (panel solver, as one
vectorized solve) gives their Jacobian ``J = U S V^T``, and the optimizer works on
``z = S V^T (v - v0)``. In ``z`` the Gauss-Newton Hessian of the mismatch at the start is the
identity; without it the CST coefficients (strongly correlated Bernstein modes to which Cp is very
unequally sensitive) make the problem so ill-conditioned that a quasi-Newton method needs
thousands of evaluations. The extra batch is counted in the evaluations reported.

The design variables are reported by name (`DesignResult.parameters`: ``cst_upper_0`` ...,
with bounds and units) in the parameterization's own variables, whatever the optimizer worked on.

``params="auto"`` (the default) is staged (`aerolab.airfoil.refine.design_auto`): such a CST-8
run, then normal-mode stages (`NormalModes`) solved by batched Levenberg-Marquardt, with the
designs' nodes placed by the rule of the target's (`TargetCp.from_airfoil` panels an airfoil
with ``repanel(n_panels)``), so that any realizable target is matched.
"""

from __future__ import annotations

import inspect
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from aerolab.airfoil.geometry import Airfoil, shape_error
from aerolab.airfoil.mismatch import (  # noqa: F401  (re-exported)
    CONSTRAINT_TOLERANCE,
    CONSTRAINT_WEIGHT,
    DCP_LEVEL,
    Constraints,
    CpMismatch,
    DesignFailures,
    DesignPoint,
    PointValues,
    Preconditioned,
    sensitivity_scaling,
    surface_mismatch,
)
from aerolab.airfoil.panel import solve_arrays
from aerolab.airfoil.parameterization import Parameterization, parse_spec
from aerolab.airfoil.target import (  # noqa: F401  (re-exported)
    CP_MAX,
    TargetCp,
    header_alpha,
    interp_sorted,
    split_surfaces,
    stations,
)
from aerolab.errors import InputError
from aerolab.optimize import minimize
from aerolab.optimize.executors import ExecutorLike
from aerolab.optimize.result import OptimizeResult
from aerolab.parameters import Parameters
from aerolab.results import Delegated
from aerolab.serialize import to_jsonable


def rms_against(target: TargetCp, airfoil: Airfoil, xs: np.ndarray) -> float:
    """rms Cp difference of ``airfoil`` (panel solver, its own nodes) from ``target`` at ``xs``."""
    _, _, cp, _ = solve_arrays(airfoil.x, airfoil.y, target.alpha_deg, target.mach, chord=1.0)
    (xu, cu), (xl, cl) = split_surfaces(airfoil.x, cp[0, 0])
    tu, tl = target.at(xs)
    du, dl = interp_sorted(xs, xu, cu) - tu, interp_sorted(xs, xl, cl) - tl
    return float(np.sqrt(0.5 * (np.mean(du**2) + np.mean(dl**2))))


@dataclass(frozen=True, eq=False)
class DesignResult(Delegated):
    """The outcome of `design` (``success``, ``status`` and ``message`` are the optimizer's).

    Attributes
    ----------
    airfoil : Airfoil
        The designed shape.
    start : Airfoil
        The start shape (with its trailing edge closed when ``closed_te``).
    target : TargetCp
    rms_dcp : float
        Root mean square Cp difference at the stations (the square root of the mismatch).
    rms_dcp_start : float
    result : OptimizeResult
        The optimizer's result (x in the optimizer's variables, fun, nit, nfev, history ...).
    xs, cp_upper, cp_lower : ndarray
        Stations and the achieved Cp there.
    params : str
        The parameterization: its spec ("cst:8") or its class name.
    parameters, parameters_start : Parameters
        The design variables of the parameterization (``cst_upper_0`` ..., with bounds, scale and
        units) at the designed and at the start shape.
    solver : str
    method : str
    evaluations : int
        Objective evaluations with the design's solver, the preconditioning batch included when
        it used the same solver (the panel method).
    preconditioning_evaluations : int
        Panel solves of the preconditioning batch (0 without preconditioning).
    history_evaluations, history_rms : ndarray
        Convergence: evaluations so far and rms Cp difference (penalty included) at the start and
        after every iteration.
    wall_time : float
        Seconds, set-up included.
    points : tuple of DesignPoint
        Every design point (one for a single-point design; ``target``, ``cp_upper`` and
        ``cp_lower`` above are those of the first).
    constraints : tuple of dict
        The bounds of `Constraints` at the designed shape (`Constraints.report`), empty without.
    max_shape_error : float or None
        Largest distance of the designed contour from the target airfoil's
        (`aerolab.airfoil.geometry.shape_error`, chords), when the target is an airfoil's Cp.
    re : float or None
        Reynolds number of a viscous XFOIL design (None: inviscid).
    ncrit : float
        XFOIL's e^N factor of a viscous design.

    ``to_dict`` also gives ``failed_evaluations`` (how many evaluations failed) and
    ``failures`` (`failures`: their error texts, XFOIL's own words, with counts).
    """

    airfoil: Airfoil
    start: Airfoil
    target: TargetCp
    rms_dcp: float
    rms_dcp_start: float
    result: OptimizeResult
    xs: np.ndarray
    cp_upper: np.ndarray
    cp_lower: np.ndarray
    params: str
    parameters: Parameters
    parameters_start: Parameters
    solver: str
    method: str
    evaluations: int
    preconditioning_evaluations: int
    history_evaluations: np.ndarray
    history_rms: np.ndarray
    wall_time: float
    points: tuple[DesignPoint, ...] = ()
    constraints: tuple[dict[str, Any], ...] = ()
    max_shape_error: float | None = None
    re: float | None = None
    ncrit: float = 9.0

    @property
    def targets(self) -> tuple[TargetCp, ...]:
        """The targets of every design point."""
        return tuple(p.target for p in self.points) or (self.target,)

    @property
    def target_shape(self) -> Airfoil | None:
        """The target airfoil, when the target is an airfoil's Cp."""
        return self.target.shape

    @property
    def run(self) -> OptimizeResult:
        """The optimizer's run, whose ``success``, ``status`` and ``message`` the design reports."""
        return self.result

    @property
    def nfev(self) -> int:
        """Same as `evaluations`."""
        return self.evaluations

    def parameter_rows(self) -> list[dict[str, Any]]:
        """One dict per design variable: ``name``, ``start``, ``final``, ``lower``, ``upper``,
        ``units``."""
        return [
            {
                "name": name,
                "start": self.parameters_start[name].value,
                "final": p.value,
                "lower": p.lower,
                "upper": p.upper,
                "units": p.units,
            }
            for name, p in self.parameters.items()
        ]

    def failures(self) -> list[dict[str, Any]]:
        """The failed evaluations of the run, grouped by their error text (XFOIL's own words
        on a design it did not converge, or its timeout): ``[{"error", "count"}]``, the most
        frequent first."""
        counts: dict[str, int] = {}
        for text in self.result.evaluations.errors:
            counts[text] = counts.get(text, 0) + 1
        rows = sorted(counts.items(), key=lambda kv: -kv[1])
        return [{"error": text, "count": n} for text, n in rows]

    def evaluations_to(self, rms: float) -> int | None:
        """Evaluations needed to reach an rms Cp difference of ``rms`` (None: not reached)."""
        hit = np.flatnonzero(self.history_rms <= rms)
        return int(self.history_evaluations[hit[0]]) if hit.size else None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary: the contract's ``success``, ``status`` and ``message``, the design
        variables under ``parameters`` and the optimizer's full result under ``optimize``."""
        tu, tl = self.target.at(self.xs)
        return to_jsonable(
            {
                "rms_dcp": self.rms_dcp,
                "rms_dcp_start": self.rms_dcp_start,
                "evaluations": self.evaluations,
                "preconditioning_evaluations": self.preconditioning_evaluations,
                "iterations": int(self.result.nit),
                "wall_time": self.wall_time,
                "method": self.method,
                "success": self.success,
                "status": self.status,
                "message": self.message,
                "params": self.params,
                "parameters": self.parameter_rows(),
                "solver": self.solver,
                "re": self.re,
                "ncrit": self.ncrit if self.re is not None else None,
                "failed_evaluations": int(self.result.evaluations.failed),
                "failures": self.failures(),
                "alpha_deg": self.target.alpha_deg,
                "mach": self.target.mach,
                "target": self.target.name,
                "start": self.start.name,
                "te_gap": self.airfoil.te_gap,
                "max_thickness": self.airfoil.max_thickness,
                "history": {
                    "evaluations": self.history_evaluations,
                    "rms_dcp": self.history_rms,
                },
                "stations": self.xs,
                "cp_upper": self.cp_upper,
                "cp_lower": self.cp_lower,
                "target_cp_upper": tu,
                "target_cp_lower": tl,
                "airfoil_x": self.airfoil.x,
                "airfoil_y": self.airfoil.y,
                "alphas_deg": [t.alpha_deg for t in self.targets],
                "points": [p.to_dict() for p in self.points],
                "constraints": list(self.constraints),
                "max_shape_error": self.max_shape_error,
                "optimize": self.result.to_dict(),
            }
        )


@dataclass(frozen=True)
class _StopAt:
    """Callback: stop once the objective is at or below ``fun``."""

    fun: float

    def __call__(self, state: OptimizeResult) -> bool:
        return bool(state.fun <= self.fun)


def design(
    target: TargetCp | Sequence[TargetCp],
    start: Airfoil,
    params: str | tuple[Parameterization, np.ndarray] = "auto",
    method: str = "parqnm",
    executor: ExecutorLike = None,
    solver: str = "panel",
    journal: str | None = None,
    options: dict[str, Any] | None = None,
    n_panels: int = 160,
    min_thickness: float | np.ndarray = 0.0,
    closed_te: bool = False,
    precondition: bool = True,
    rms_goal: float | None = None,
    xs: np.ndarray | None = None,
    quiet: bool = True,
    journal_repair: bool = False,
    te_gap: float | None = None,
    weights: Sequence[float] | None = None,
    constraints: Constraints | None = None,
    re: float | None = None,
    ncrit: float = 9.0,
    xfoil_timeout: float = 30.0,
    xfoil_panels: int = 0,
) -> DesignResult:
    """Inverse design: the shape from ``start`` whose Cp best matches ``target``.

    Parameters
    ----------
    target : TargetCp or sequence of TargetCp
        The target Cp, or one per design point (see `CpMismatch`).
    start : Airfoil
    params : str or (parameterization, x0)
        "auto" (default): a CST-8 stage, then stages of smooth normal modes on its result
        solved by Levenberg-Marquardt (`aerolab.airfoil.refine.design_auto`; any realizable
        target to rms 2e-3 within 3000 evaluations); "cst:N" (N CST coefficients per surface
        fitted to ``start``), "hh:N" (N Hicks-Henne bumps per surface on ``start``), "nm:N"
        (N normal modes on ``start``, `NormalModes`), or a parameterization object with its
        start vector.
    method : str
        Any `aerolab.optimize.minimize` method: "parqnm" (default), "qnmdif".
    executor : None, int, str or Executor
        Where evaluations run (see `aerolab.optimize.minimize`): None in-process (each batch is
        one vectorized panel solve or one XFOIL process; with an executor, one per worker), an
        int for that many worker processes, a Dask scheduler address, or any
        `concurrent.futures.Executor`.
    solver : {"panel", "xfoil"}
    journal : path, optional
        Evaluation journal for resuming; bound to the problem (target, start, parameterization,
        solver, panels, stations, options...): a journal of another design is refused.
    options : dict, optional
        Optimizer options (``maxfev`` 800 and ``gtol`` 1e-9 unless given, ``line_points`` ...;
        with XFOIL ``fd_step`` 1e-3 and ``fd_floor`` 1e-4, as its Cp has 5 decimals).
        ``chunks_per_worker`` stays 1 with either solver: with XFOIL every further chunk is one
        more XFOIL start, which cost more than the load balance gained (measured on 2 workers:
        2 or 4 chunks per worker 5-15 % slower than 1).
    n_panels : int
        Panels of the design contours. A target from `TargetCp.from_airfoil` should be paneled
        with the same count (its ``n_panels``, 160 by default; the command line passes
        ``--panels`` to both): NACA 2412 on 120 or 320 panels differs from its Cp on 160 by
        rms 1.6e-3 and 5.8e-4, a floor of the design.
    min_thickness : float or ndarray
        Thickness floor of the penalty (see `CpMismatch`; 0: thickness kept positive).
    closed_te : bool
        Close the trailing edge of the design (the start shape is closed first, so every design
        has a sharp trailing edge): the same as ``te_gap=0``.
    precondition : bool
        Work in the sensitivity-scaled variables of `sensitivity_scaling` (one extra batch of
        ``2 n`` panel solves).
    rms_goal : float, optional
        Stop as soon as the rms Cp difference is at or below this.
    xs : ndarray, optional
        Stations of the mismatch (default `stations`).
    quiet : bool
        No progress bar.
    journal_repair : bool
        Keep the valid records of a journal with a bad line (see `aerolab.optimize.minimize`).
    te_gap : float, optional
        Trailing-edge gap of the designs (chord units): the start shape is given it
        (`Airfoil.set_te_gap`) before it is parameterized. Default: 0 with ``closed_te``, else
        the target airfoil's gap when the (first) target is an airfoil's Cp (`TargetCp.shape`),
        else the start's own.
    weights : sequence of float, optional
        Weight of each design point in the mismatch (default equal).
    constraints : Constraints, optional
        CL and CM bounds per design point and bounds on the largest thickness (quadratic
        penalty; `DesignResult.constraints` reports them at the designed shape).
    re : float, optional
        Reynolds number: design with XFOIL's viscous Cp (``solver="xfoil"``); the targets should
        come from `TargetCp.from_airfoil` with the same ``re``, ``ncrit`` and ``xfoil_panels``.
    ncrit : float
        XFOIL's e^N factor (viscous).
    xfoil_timeout : float
        Seconds one design may take in XFOIL at one angle (its per-point timeout; see
        `CpMismatch`).
    xfoil_panels : int
        XFOIL's node count for its own paneling of each design (see `CpMismatch`; 0: 160).

    Returns
    -------
    DesignResult
    """
    if isinstance(params, str) and params.strip().lower() == "auto":
        from aerolab.airfoil.refine import design_auto

        given = locals()
        return design_auto(target, start, **{k: given[k] for k in DESIGN_KEYWORDS})
    t0 = time.perf_counter()
    points = tuple(target) if isinstance(target, list | tuple) else (target,)
    if not points:
        raise InputError("inverse design needs at least one target")
    target = points[0]
    gap = _design_te_gap(start, target, te_gap, closed_te)
    if gap is not None:
        start = start.set_te_gap(gap)
    if isinstance(params, str):
        param, x0 = parse_spec(params, start, n_panels=n_panels)
        label = params
    else:
        param, x0 = params
        label = type(param).__name__
        if (closed_te or te_gap == 0) and getattr(param, "te_thickness", 0.0) > 0:
            raise InputError("closed_te: the given CST has an open trailing edge")
    x0 = np.asarray(x0, dtype=float)
    base, v0 = param, x0
    xs = stations() if xs is None else np.asarray(xs, dtype=float)
    n_pre = 0
    if precondition:
        T = sensitivity_scaling(points, param, x0, xs, weights=weights)
        n_pre = 2 * x0.size
        param = Preconditioned(param, x0, T)
        x0 = np.zeros(x0.size)
    fun = CpMismatch(
        points,
        param,
        solver=solver,
        xs=xs,
        min_thickness=min_thickness,
        weights=None if weights is None else tuple(weights),
        constraints=constraints,
        xfoil_timeout=xfoil_timeout,
        re=re,
        ncrit=ncrit,
        xfoil_panels=xfoil_panels,
    )
    opts: dict[str, Any] = {"gtol": 1e-9, "maxfev": 800}
    if solver == "xfoil":
        # XFOIL writes Cp with 5 decimals: finite-difference steps well above that noise
        opts.update(fd_step=1e-3, fd_floor=1e-4)
    opts.update(options or {})
    res = minimize(
        fun,
        x0,
        method=method,
        executor=executor,
        vectorized=True,  # an executor gets one chunk of each batch per worker
        journal=journal,
        options=opts,
        callback=None if rms_goal is None else _StopAt(float(rms_goal) ** 2),
        quiet=quiet,
        journal_repair=journal_repair,
    )
    # the best and the start point in one solve (with XFOIL: one process, not four)
    try:
        solved = fun.solve(np.vstack([res.x, x0]))
    except DesignFailures as exc:  # XFOIL failed on the start (its point was flagged in the run)
        solved = exc.values
    cu, cl = fun.station_cp(solved)
    mis = np.sum(fun.residuals_of(cu, cl) ** 2, axis=1)
    rms, rms0 = (float(v) for v in np.sqrt(mis))
    f0 = float(mis[1] + fun.penalties(solved)[1])
    offset = n_pre if solver == "panel" else 0
    # evaluations so far: the start point, then the evaluator's count after each iteration
    counts = np.concatenate([[1], np.cumsum([int(rec.nfev) for rec in res.history])]) + offset
    values = np.sqrt(np.maximum([f0] + [float(rec.fun) for rec in res.history], 0.0))
    alphas = ", ".join(f"{p.alpha_deg:g}" for p in points)
    name = f"design ({start.name} to {target.name}, alpha {alphas})"
    v = param.to_base(res.x) if isinstance(param, Preconditioned) else np.asarray(res.x)
    designed = param.airfoil(res.x, name)
    designed_points = fun.points_of(solved, cu, cl)
    rows = fun.constraint_rows(solved)
    shape = target.shape
    return DesignResult(
        airfoil=designed,
        start=start,
        target=target,
        rms_dcp=rms,
        rms_dcp_start=rms0,
        result=res,
        xs=xs,
        cp_upper=cu[0, 0],
        cp_lower=cl[0, 0],
        params=label,
        parameters=base.parameters(v),
        parameters_start=base.parameters(v0),
        solver=solver,
        method=str(method).lower(),
        evaluations=int(res.nfev) + offset,
        preconditioning_evaluations=n_pre,
        history_evaluations=counts,
        history_rms=values,
        wall_time=time.perf_counter() - t0,
        points=designed_points,
        constraints=rows,
        max_shape_error=None if shape is None else shape_error(designed, shape),
        re=None if re is None else float(re),
        ncrit=float(ncrit),
    )


#: `design`'s keywords after ``params``: those of ``params="auto"`` (`refine.design_auto`),
#: which passes them on to its CST stage.
DESIGN_KEYWORDS = tuple(inspect.signature(design).parameters)[3:]


def _design_te_gap(
    start: Airfoil, target: TargetCp, te_gap: float | None, closed_te: bool
) -> float | None:
    """The trailing-edge gap to give the start (chord units), or None to keep its own."""
    if te_gap is not None:
        if not (np.isfinite(te_gap) and 0.0 <= te_gap < 0.1):
            raise InputError(f"te_gap must be in [0, 0.1) chords, got {te_gap}")
        gap = float(te_gap)
    elif closed_te:
        gap = 0.0
    elif target.shape is not None:
        # the distance between the trailing-edge points in chords (`Airfoil.te_gap`); a CST
        # design puts both at x = 1, so its gap is this distance
        gap = float(target.shape.te_gap / target.shape.chord)
    else:
        return None
    # a gap within 1e-6 chord of the start's is the same gap: the start is kept as it is
    return None if abs(start.te_gap / start.chord - gap) < 1e-6 else gap
