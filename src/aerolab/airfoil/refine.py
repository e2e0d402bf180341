"""One paneling rule for targets and designs, and the staged ("auto") inverse design.

The panel solver's Cp depends on where the nodes lie, not only on the shape: the same section on
two node sets (cosine in x, and the curvature-weighted rule of `Airfoil.repanel`) differs by rms
3e-3 to 5e-3 at the 60 stations of inverse design, most of it near the leading edge. So a design
whose nodes follow another rule than its target's cannot reach a smaller mismatch, and an
optimizer that moves nodes freely tunes the shape to make up for the node placement (a wrong
shape with a good Cp). `panel_nodes` is a rule that depends on the shape only, batched: nodes at
cosine steps of a curvature-stretched arc length on each surface, from the leading edge (the
point farthest from the trailing-edge midpoint) to the trailing edge, interpolated on a fine
polyline of the contour. `TargetCp.from_airfoil` panels its airfoil with it, and so does every
design of `NormalModes`; the same shape from different sources then gives the same Cp to about
1e-4.
"""

from __future__ import annotations

import dataclasses
import itertools
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from aerolab.airfoil.geometry import Airfoil, shape_error
from aerolab.airfoil.inverse import (
    DESIGN_KEYWORDS,
    Constraints,
    CpMismatch,
    DesignFailures,
    DesignResult,
    TargetCp,
    design,
    stations,
)
from aerolab.airfoil.parameterization import NormalModes
from aerolab.errors import InputError
from aerolab.optimize import executors
from aerolab.optimize.evaluate import MAX_ERRORS, BatchFailures, Evaluator
from aerolab.optimize.executors import ExecutorLike
from aerolab.optimize.result import EvaluationStats, IterationRecord, OptimizeResult
from aerolab.results import Status

#: Points of the fine polyline on which `panel_nodes` places the nodes (a curvature-weighted
#: repaneling of the contour spline, `Airfoil.repanel`).
FINE_POINTS = 800


def _cumulative(d: np.ndarray) -> np.ndarray:
    """Cumulative sums along axis 1 with a leading zero."""
    return np.concatenate([np.zeros((d.shape[0], 1)), np.cumsum(d, axis=1)], axis=1)


def _interp_rows(xq: np.ndarray, x: np.ndarray, *ys: np.ndarray) -> list[np.ndarray]:
    """Row-wise linear interpolation: ``y_r(xq_r)`` for each row ``r`` (``x`` increasing)."""
    k, m = x.shape
    j = np.empty(xq.shape, dtype=np.intp)
    for r in range(k):
        j[r] = np.searchsorted(x[r], xq[r], side="right") - 1
    j = np.clip(j, 0, m - 2)
    rows = np.arange(k)[:, None]
    x0, x1 = x[rows, j], x[rows, j + 1]
    t = np.clip((xq - x0) / np.where(x1 > x0, x1 - x0, 1.0), 0.0, 1.0)
    return [y[rows, j] + t * (y[rows, j + 1] - y[rows, j]) for y in ys]


def panel_nodes(X: np.ndarray, Y: np.ndarray, n_panels: int = 160) -> tuple[np.ndarray, np.ndarray]:
    """Nodes of a batch of contours given as fine polylines, by one rule of their shape.

    Parameters
    ----------
    X, Y : ndarray (k, M) or (M,)
        Fine polylines in Selig order (``M`` several times ``n_panels``; `FINE_POINTS`).
    n_panels : int
        Panels of the result (rounded up to even), half on each surface.

    Returns
    -------
    X, Y : ndarray (k, n_panels + 1)

    Notes
    -----
    On each polyline: arc length ``s``; curvature from the turning angle of the segments,
    smoothed over 5 points and capped at the ends by its median (the trailing-edge points
    are no curvature); the stretched arc length ``ds* = (1 + (kappa S)^0.7) ds`` of
    `Airfoil.repanel` (``S`` the perimeter); the leading edge, the point farthest from the
    trailing-edge midpoint (a parabola through the three farthest polyline points); on each
    surface, cosine steps in the stretched arc length from the leading edge. The nodes lie on
    the polyline (linear interpolation).
    """
    X = np.atleast_2d(np.asarray(X, dtype=float))
    Y = np.atleast_2d(np.asarray(Y, dtype=float))
    n = max(int(n_panels), 10)
    n += n % 2
    half = n // 2
    dx, dy = np.diff(X, axis=1), np.diff(Y, axis=1)
    ds = np.hypot(dx, dy)
    s = _cumulative(ds)
    total = s[:, -1:]
    # curvature at interior points: turning angle over the mean of the two segment lengths
    ang = np.arctan2(dy, dx)
    turn = np.angle(np.exp(1j * (ang[:, 1:] - ang[:, :-1])))
    kappa = np.abs(turn) / np.maximum(0.5 * (ds[:, 1:] + ds[:, :-1]), 1e-300)
    kappa = np.concatenate([kappa[:, :1], kappa, kappa[:, -1:]], axis=1)
    pad = np.concatenate([kappa[:, :1], kappa[:, :1], kappa, kappa[:, -1:], kappa[:, -1:]], axis=1)
    kappa = (pad[:, :-4] + pad[:, 1:-3] + pad[:, 2:-2] + pad[:, 3:-1] + pad[:, 4:]) / 5.0
    frac = s / total
    ends = (frac < 0.02) | (frac > 0.98)
    med = np.median(kappa, axis=1, keepdims=True)
    kappa = np.where(ends, np.minimum(kappa, med), kappa)
    w = 1.0 + (kappa * total) ** 0.7
    stretched = _cumulative(0.5 * (w[:, 1:] + w[:, :-1]) * ds)
    # leading edge: farthest from the trailing-edge midpoint, refined by a parabola in s
    tex = 0.5 * (X[:, :1] + X[:, -1:])
    tey = 0.5 * (Y[:, :1] + Y[:, -1:])
    dist = np.hypot(X - tex, Y - tey)
    rows = np.arange(X.shape[0])
    i = np.clip(np.argmax(dist, axis=1), 1, X.shape[1] - 2)
    s0, s1, s2 = s[rows, i - 1], s[rows, i], s[rows, i + 1]
    d0, d1, d2 = dist[rows, i - 1], dist[rows, i], dist[rows, i + 1]
    # vertex of the parabola through (s0, d0), (s1, d1), (s2, d2)
    num = (s1 - s0) ** 2 * (d1 - d2) - (s1 - s2) ** 2 * (d1 - d0)
    den = (s1 - s0) * (d1 - d2) - (s1 - s2) * (d1 - d0)
    ok = np.abs(den) > 1e-300
    s_le = np.where(ok, s1 - 0.5 * num / np.where(ok, den, 1.0), s1)
    s_le = np.clip(s_le, s0, s2)
    (sig_le,) = _interp_rows(s_le[:, None], s, stretched)
    t = 0.5 * (1.0 - np.cos(np.pi * np.linspace(0.0, 1.0, half + 1)))
    sig_end = stretched[:, -1:]
    target = np.concatenate([sig_le * t, sig_le + (sig_end - sig_le) * t[1:]], axis=1)
    (snew,) = _interp_rows(target, stretched, s)
    snew[:, half] = s_le
    xn, yn = _interp_rows(snew, s, X, Y)
    return xn, yn


# ------------------------------------------------------------------------------ staged design


#: Weight of the nose guard of `StageResiduals` (as ``sqrt(CpMismatch.penalty)``: a nose 1e-3
#: chord ahead of the target's is worth a Cp residual of 1e-2).
NOSE_WEIGHT = 10.0


@dataclass(frozen=True, eq=False)
class StageResiduals:
    """Residual vectors of a batch of designs: `CpMismatch.objective_residuals` (Cp residuals,
    thickness shortfalls, constraint violations) and one more, the nose guard,
    `NOSE_WEIGHT` times how far the design's foremost node lies ahead of ``x_front`` (the
    target's smallest x): the stations lie in 0 < x < 1, so a nose that grows forward is
    nearly invisible to the Cp residuals (a thick section's nose wandered 3e-3 chord ahead
    without it). Sums of squares of a row: the stage's objective. Picklable, for worker
    processes. When XFOIL fails on some designs of a batch, `BatchFailures` with the residuals
    of the others and XFOIL's reasons (as `CpMismatch.evaluate`)."""

    fun: CpMismatch
    x_front: float = -np.inf

    def __call__(self, V: np.ndarray) -> np.ndarray:
        V = np.asarray(V, dtype=float)
        try:
            values, errors = self.fun.solve(np.atleast_2d(V)), None
        except DesignFailures as exc:  # XFOIL failed on some designs: NaN rows
            values, errors = exc.values, exc.errors
        R = self.fun.residuals_of(*self.fun.station_cp(values))
        ahead = np.maximum(self.x_front - values.X.min(axis=1), 0.0)
        out = np.hstack([R, self.fun.penalty_residuals(values), NOSE_WEIGHT * ahead[:, None]])
        if errors is not None:
            raise BatchFailures(out, errors)
        return out[0] if V.ndim == 1 else out


def backward_steps(X: np.ndarray) -> np.ndarray:
    """How far the nodes of each contour run backwards in x, ``(k,)``: the root sum of
    squares of the x steps towards the trailing edge's opposite on each surface (split at the
    node of smallest x). Zero for a contour whose surfaces each run one way in x, as every
    section's do and as the coordinate reader requires."""
    X = np.atleast_2d(X)
    steps = np.diff(X, axis=1)  # Selig order: x falls over the upper surface, rises over the lower
    upper = np.arange(steps.shape[1])[None, :] < np.argmin(X, axis=1)[:, None]
    wrong = np.where(upper, np.maximum(steps, 0.0), np.maximum(-steps, 0.0))
    return np.sqrt(np.sum(wrong**2, axis=1))


def target_front(targets: Sequence[TargetCp]) -> float:
    """The smallest x of the targets' Cp (the nose of a target airfoil on its nodes)."""
    return float(min(min(t.x_upper.min(), t.x_lower.min()) for t in targets))


#: Half-width (chord) of the window around a free transition point in which a viscous stage
#: weighs the Cp residuals by `TRANSITION_WEIGHT`: XFOIL's Cp jumps at transition (a laminar
#: bubble), and a shape change far upstream moves the jump, so there the residual is neither
#: smooth nor linear in the shape. NACA 23012 at 2 deg (Re 1e6) from NACA 0012 stalled at rms
#: 3.8e-3 with the target's lower-surface jump near x = 0.95 mismatched: its Levenberg-Marquardt
#: steps predicted 2.1e-3 and gave 1.5e-2, and the shape had bent by 1.7e-3 chord at 0.6-0.8 c
#: to trade one residual against the other.
TRANSITION_WINDOW = 0.03
#: Weight of the Cp residuals inside a transition window while the windows are on.
TRANSITION_WEIGHT = 0.2


def transition_weights(fun: CpMismatch, xtr: np.ndarray | None) -> np.ndarray:
    """Weights of the Cp rows of a stage's residual vector (`StageResiduals`; its penalty and
    nose rows follow, weight 1): `TRANSITION_WEIGHT` for the stations within
    `TRANSITION_WINDOW` of a free transition point of the stage's base (``xtr``, ``(m, 2)``:
    upper and lower of each design point, NaN where unknown) or of the target's
    (`TargetCp.transition`), 1 elsewhere."""
    ns = fun.xs.size
    w = np.ones(2 * len(fun.targets) * ns)
    for j, t in enumerate(fun.targets):
        for side in range(2):
            points = [] if xtr is None else [xtr[j, side]]
            points += [] if t.transition is None else [t.transition[side]]
            near = np.zeros(ns, dtype=bool)
            for x in points:
                if np.isfinite(x) and x < 1.0:  # 1: no transition ahead of the trailing edge
                    near |= np.abs(fun.xs - x) < TRANSITION_WINDOW
            start = (2 * j + side) * ns
            w[start : start + ns][near] = TRANSITION_WEIGHT
    return w


#: Normal modes of the refinement stages after the CST stage; the last one repeats while a
#: stage still lowers the rms by more than `STAGE_GAIN`.
SCHEDULE = (24, 48, 96)
#: Relative rms decrease below which an iteration ends its stage.
STALL = 0.05
#: Relative rms decrease below which a stage of the last mode count ends the refinement once
#: the rms is within `NEAR_FLOOR` times `FLOOR` (there the stages creep by about 10 % each:
#: NACA 23021 went from 3.7e-4 to 2.7e-4 in five more stages, 1000 evaluations); above it,
#: `STALL`.
STAGE_GAIN = 0.15
NEAR_FLOOR = 2.5
#: Central-difference step of the mode amplitudes with viscous XFOIL (chord units): above the
#: noise of its boundary-layer convergence (about 1e-4 in Cp). Measured on the exact NACA 2412
#: at 4 deg, Re 1e6 from NACA 0012: 3e-4 reaches rms 2.5e-3 (1162 evaluations), 1e-4 stalls at
#: 3.0e-3, 1e-3 at 4.8e-3.
VISCOUS_FD_STEP = 3e-4
#: rms Cp difference at which the refinement ends: the same section taken from different
#: sources (coordinates at 120 to 640 panels) and paneled by `panel_nodes` differs from itself
#: by rms 4e-5 to 3e-4, so a smaller mismatch is matching that noise, not the shape.
FLOOR = 2e-4
#: Weight of the bending of a stage's displacement (`NormalModes.bending`) in its objective:
#: ``SMOOTHING**2`` times the integral of the squared second derivative. A smooth correction
#: (integral about 0.1) costs some 1e-9, below a matched design's mismatch (1e-7); a kink of
#: the contour 1e-4 chord deep (integral about 1e4) costs 1e-4, a thousand times more (3e-5
#: let designs to non-realizable targets fold at the nose again).
SMOOTHING = 3e-5
#: The stiffest bending weight: a stage whose result runs backwards in x somewhere (a fold the
#: coordinate reader refuses, `backward_steps`) is done again from its base with three times
#: the weight, up to this.
STIFFEST = 3e-4
#: Damping factors of the Levenberg-Marquardt candidates, relative to the largest singular value.
DAMPING = (1e-5, 1e-4, 1e-3, 1e-2, 1e-1, 1.0)


@dataclass(frozen=True)
class Refined:
    """The outcome of `refine`: the last stage's parameterization and design vector."""

    modes: NormalModes
    v: np.ndarray
    fun: float
    nfev: int
    history: tuple[IterationRecord, ...]
    status: Status
    message: str
    evaluations: EvaluationStats = EvaluationStats()


def _jacobian(plus: np.ndarray, minus: np.ndarray, r: np.ndarray, step: float) -> np.ndarray | None:
    """The residual Jacobian ``(len(r), m)`` from the ``m`` plus and minus steps: central
    differences, one-sided ones (against the centre ``r``) for a mode whose other point failed
    (a viscous XFOIL point does not always converge), a zero column (the mode held this
    iteration) where both failed or where the centre failed too; None when no column is left."""
    ok_p = np.all(np.isfinite(plus), axis=1)
    ok_m = np.all(np.isfinite(minus), axis=1)
    if not np.all(np.isfinite(r)):  # a failed centre: central differences only
        ok_p = ok_m = ok_p & ok_m
    if not np.any(ok_p | ok_m):
        return None
    J = np.zeros((plus.shape[1], plus.shape[0]))
    both, fwd, bwd = ok_p & ok_m, ok_p & ~ok_m, ~ok_p & ok_m
    J[:, both] = (plus[both] - minus[both]).T / (2.0 * step)
    J[:, fwd] = (plus[fwd] - r).T / step
    J[:, bwd] = (r - minus[bwd]).T / step
    return J


def padded(weights: np.ndarray | None, n: int) -> np.ndarray:
    """``weights`` followed by ones, ``n`` long (all ones for None)."""
    w = np.ones(n)
    if weights is not None:
        w[: len(weights)] = weights
    return w


def _stage(
    evaluator: Evaluator,
    m: int,
    r0: np.ndarray,
    budget: int,
    step: float,
    nit0: int,
    goal: float = -1.0,
    max_iter: int = 12,
    sequential: bool = False,
    smooth: np.ndarray | None = None,
    row_weights: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, int, list[IterationRecord], bool]:
    """Levenberg-Marquardt iterations on one stage's modes from ``v = 0``: each a batch of
    ``2 m`` central differences for the Jacobian, then one batch of candidate steps (one per
    `DAMPING` factor); the best candidate is taken if it lowers the objective. A mode whose
    difference pair has one failed evaluation (XFOIL) takes the one-sided difference, one
    with both failed sits out that iteration (`_jacobian`). The stage ends at
    an rms of ``goal``, after an iteration that gains less than `STALL`, or when no candidate
    is lower. ``sequential`` asks for one point at a time (the serial baseline's way: the same
    points, each its own solver run). ``smooth`` (rows ``S``, linear in ``v``) adds
    ``|S v|^2`` to the objective: its rows join the Jacobian and the residuals exactly, with no
    evaluation. ``row_weights`` multiply the first residuals in the objective
    (`transition_weights`); the goal and the records are on the plain residuals (the mismatch
    the design reports). A failed centre ``r0`` (XFOIL on the stage's base) is stepped off:
    its residuals are taken as the mean of the central-difference pairs around it."""
    L = np.zeros((0, m)) if smooth is None else np.asarray(smooth, dtype=float)
    w = np.ones(r0.size)  # the row weights, sized to the residuals once they are known

    def objective(vs: np.ndarray, rs: np.ndarray) -> np.ndarray:
        with np.errstate(invalid="ignore"):  # a failed point's rows (inf) under a zero weight
            rows = np.sum((np.atleast_2d(rs) * w) ** 2, axis=1)
        return rows + np.sum((np.atleast_2d(vs) @ L.T) ** 2, axis=1)

    def evaluate(X: np.ndarray) -> np.ndarray:
        if not sequential:
            return evaluator.evaluate(X)[0]
        return np.vstack([evaluator.evaluate(x[None])[0] for x in X])

    v = np.zeros(m)
    r = r0
    used = 0
    records: list[IterationRecord] = []
    stalled = False
    for _ in range(max_iter):
        if used + 2 * m + len(DAMPING) > budget:
            break
        t0 = time.perf_counter()
        E = step * np.eye(m)
        R = evaluate(np.vstack([v + E, v - E]))
        used += 2 * m
        J = _jacobian(R[:m], R[m:], r, step)
        if J is None:
            stalled = True
            break
        w = padded(row_weights, J.shape[0])
        r_lin = r
        if not np.all(np.isfinite(r)):  # a failed centre (XFOIL on the stage's base)
            r = np.full(J.shape[0], np.inf)  # (a failed point is one inf)
            # its residuals as the mean of the pairs around it, to second order in the step
            pairs = np.all(np.isfinite(R[:m]), axis=1) & np.all(np.isfinite(R[m:]), axis=1)
            r_lin = 0.5 * np.mean(R[:m][pairs] + R[m:][pairs], axis=0)
        U, S, Vt = np.linalg.svd(np.vstack([w[:, None] * J, L]), full_matrices=False)
        g = U.T @ np.concatenate([w * r_lin, L @ v])
        C = np.array([v - Vt.T @ (S / (S**2 + (lam * S[0]) ** 2) * g) for lam in DAMPING])
        RC = evaluate(C)
        used += len(DAMPING)
        vals = np.where(np.all(np.isfinite(RC), axis=1), objective(C, RC), np.inf)
        j = int(np.argmin(vals))
        old = float(objective(v, r)[0])
        old = old if np.isfinite(old) else np.inf  # a failed centre: any solved step is better
        if not vals[j] < old:
            stalled = True
            break
        records.append(
            IterationRecord(
                nit=nit0 + len(records) + 1,
                fun=float(np.sum(RC[j] ** 2)),
                grad_norm=float(np.max(np.abs(2.0 * (J.T @ (w**2 * r_lin) + L.T @ (L @ v))))),
                step=float(np.linalg.norm(C[j] - v)),
                nfev=2 * m + len(DAMPING),
                wall_time=time.perf_counter() - t0,
            )
        )
        v, r = C[j], RC[j]
        if np.sqrt(np.sum(r**2)) <= goal or np.sqrt(vals[j]) > (1.0 - STALL) * np.sqrt(old):
            break
    return v, r, used, records, stalled


def refine(
    target: TargetCp | Sequence[TargetCp],
    base: Airfoil,
    *,
    weights: Sequence[float] | None = None,
    constraints: Constraints | None = None,
    schedule: tuple[int, ...] = SCHEDULE,
    solver: str = "panel",
    xs: np.ndarray | None = None,
    min_thickness: float | np.ndarray = 0.0,
    n_panels: int = 160,
    executor: ExecutorLike = None,
    journal: str | None = None,
    maxfev: int = 2800,
    rms_goal: float | None = None,
    fd_step: float | None = None,
    nit0: int = 0,
    xfoil: dict[str, Any] | None = None,
    sequential: bool = False,
) -> Refined:
    """Stages of normal modes (`NormalModes`) on ``base``, each solved by Levenberg-Marquardt.

    Stage ``k`` moves the fine polyline of stage ``k - 1``'s result along its normals by
    ``schedule[k]`` modes (the last count repeats); each stage starts at ``v = 0`` on its own
    base, so the node spacing stays that of the rule and the linearization is fresh. A stage
    ends when an iteration lowers the rms by less than `STALL` (relative) or finds no better
    candidate; the refinement ends at ``rms_goal``, at ``maxfev`` evaluations, or when a stage
    of the last mode count lowers the rms by less than `STALL` (`STAGE_GAIN` near the floor),
    or at an rms of `FLOOR`. With viscous XFOIL the stages first weigh the stations near the
    transition points down (`transition_weights`, the rules on the weighted rms); when those
    have converged, the stages go on with every station at full weight.

    Parameters
    ----------
    target : TargetCp or sequence of TargetCp
    base : Airfoil
        The shape to refine (its spline is sampled afresh for the first stage).
    weights, constraints : see `CpMismatch`
    schedule : tuple of int
        Modes of each stage.
    solver, xs, min_thickness : see `CpMismatch`
    n_panels : int
        Panels of the designs.
    executor : None, int, str or Executor
        Where the batches run (see `aerolab.optimize.minimize`).
    journal : path, optional
        Stage ``k``'s evaluations go to ``{journal}.nm{k}`` (each bound to its stage).
    maxfev : int
        Evaluations of all stages together.
    rms_goal : float, optional
    fd_step : float, optional
        Central-difference step of the mode amplitudes (chord units): 1e-6 with the panel
        solver, 1e-4 with XFOIL (5 decimals of Cp), `VISCOUS_FD_STEP` with viscous XFOIL.
    nit0 : int
        Iteration number before the first stage (for the records).
    xfoil : dict, optional
        XFOIL settings of `CpMismatch` (``re``, ``ncrit``, ``xfoil_timeout``,
        ``xfoil_panels``).
    sequential : bool
        Ask for one point at a time instead of each iteration's two batches (the same points
        and answers; each point its own solver run, as in the serial QNMDIF baseline).

    Returns
    -------
    Refined
    """
    if not schedule or any(int(m) < 2 for m in schedule):
        raise InputError(f"refinement schedule needs mode counts of at least 2, got {schedule}")
    viscous = solver == "xfoil" and (xfoil or {}).get("re") is not None
    if fd_step is None:
        fd_step = VISCOUS_FD_STEP if viscous else (1e-4 if solver == "xfoil" else 1e-6)
    step = float(fd_step)
    goal = -1.0 if rms_goal is None else float(rms_goal)
    used = 0
    records: list[IterationRecord] = []
    polyline, resample = base, True
    r: np.ndarray | None = None
    status, message = Status.LIMIT, f"evaluation limit ({maxfev}) reached"
    prev_end = np.inf
    stats = EvaluationStats()
    modes: NormalModes | None = None
    v = np.zeros(0)
    targets = tuple(target) if isinstance(target, list | tuple) else (target,)
    front = target_front(targets) - 1e-5  # within 1e-5 chord: no guard
    windows = viscous and TRANSITION_WINDOW > 0.0  # until their stages converge, then without
    with executors.resolved(executor) as pool:
        for k in itertools.count():
            m = int(schedule[min(k, len(schedule) - 1)])
            if modes is not None and used + 2 * m + len(DAMPING) + 1 > maxfev:
                break
            modes_k = NormalModes(polyline, m, n_panels, resample=resample)
            fun = CpMismatch(
                target,
                modes_k,
                solver=solver,
                xs=stations() if xs is None else xs,
                min_thickness=min_thickness,
                weights=None if weights is None else tuple(weights),
                constraints=constraints,
                **(xfoil or {}),
            )
            path = None if journal is None else f"{journal}.nm{k + 1}"
            problem = {"stage": k + 1, "modes": m, "step": step}
            with Evaluator(
                StageResiduals(fun, front),
                m,
                executor=pool,
                vectorized=True,
                journal=path,
                problem=problem,
            ) as ev:
                if r is None:  # the first base; later ones start where the last stage ended
                    R0, _ = ev.evaluate(np.zeros((1, m)))
                    used += 1
                    r = R0[0]  # not finite where XFOIL failed on it: the stage steps off it
                modes, v = modes_k, np.zeros(m)
                if float(np.sqrt(np.sum(r**2))) <= goal:
                    stats = _merged(stats, ev.stats)
                    status, message = Status.SUCCESS, f"rms goal {goal:g} reached"
                    break
                r_base, weight, n = r, SMOOTHING, 0
                row_weights = None
                if windows:  # where the base's transition lies: one more solve
                    n += 1
                    try:
                        xtr = fun.solve(np.zeros((1, m))).xtr
                    except DesignFailures as exc:
                        xtr = exc.values.xtr
                    row_weights = transition_weights(fun, None if xtr is None else xtr[0])
                while True:
                    v, r, spent, recs, _ = _stage(
                        ev,
                        m,
                        r_base,
                        maxfev - used - n,
                        step,
                        nit0 + len(records),
                        goal,
                        sequential=sequential,
                        smooth=weight * modes_k.bending(),
                        row_weights=row_weights,
                    )
                    n += spent
                    folded = backward_steps(modes_k.coordinates(v[None])[0])[0] > 1e-9
                    if not folded or weight >= STIFFEST:
                        break
                    weight *= 3.0  # the stage folded the contour: again, with a stiffer strip
                stats = _merged(stats, ev.stats)
            used += n
            records.extend(recs)
            rms = float(np.sqrt(np.sum(r**2)))
            if not np.isfinite(rms):  # no stage step solved
                status = Status.NO_PROGRESS
                message = "XFOIL failed on the refinement's base and on every step from it"
                break
            if rms <= goal:
                status, message = Status.SUCCESS, f"rms goal {goal:g} reached"
                break
            if rms <= FLOOR:
                status = Status.SUCCESS
                message = f"converged: rms {rms:.2g} is below the paneling floor {FLOOR:g}"
                break
            gain = STAGE_GAIN if rms <= NEAR_FLOOR * FLOOR else STALL
            seen = float(np.sqrt(np.sum((r * padded(row_weights, r.size)) ** 2)))
            if k >= len(schedule) - 1 and seen > (1.0 - gain) * prev_end:
                if windows:  # the windowed stages have converged: on, with every station
                    windows, prev_end = False, np.inf
                else:
                    status = Status.SUCCESS
                    message = (
                        f"converged: a stage of {m} normal modes lowered the rms by less than "
                        f"{gain:.0%}"
                    )
                    break
            else:
                prev_end = seen
            X, Y = modes.polylines(v)
            polyline, resample = Airfoil(X[0], Y[0], base.name), False
    assert modes is not None and r is not None
    return Refined(modes, v, float(np.sum(r**2)), used, tuple(records), status, message, stats)


def _merged(a: EvaluationStats, b: EvaluationStats) -> EvaluationStats:
    """Counters of two evaluators (or of one evaluator's new batches) added up."""
    counts = {
        k: getattr(a, k) + getattr(b, k)
        for k in ("requested", "computed", "replayed", "cached", "failed", "resubmitted")
    }
    return EvaluationStats(
        **counts,
        batch_wall_times=a.batch_wall_times + b.batch_wall_times,
        batch_computed=a.batch_computed + b.batch_computed,
        errors=(a.errors + b.errors)[:MAX_ERRORS],
    )


#: Evaluations of the CST stage of ``params="auto"`` (it reaches its floor in 150 to 250).
CST_EVALUATIONS = 200
#: Default evaluation budget of ``params="auto"``, both stages together.
AUTO_MAXFEV = 3000


def design_auto(
    target: TargetCp | Sequence[TargetCp],
    start: Airfoil,
    *,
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
    """``design(params="auto")``: a CST-8 stage, then normal-mode refinement (`refine`).

    The CST stage (``method`` on 16 sensitivity-scaled CST coefficients fitted to ``start``,
    at most `CST_EVALUATIONS`) finds the gross shape; `refine` then moves the contour along
    its normals in stages of 24, 48 and 96 smooth modes. ``options["maxfev"]`` (default
    `AUTO_MAXFEV`) bounds both stages together; the other options go to the CST stage. The
    other arguments are those of `aerolab.airfoil.inverse.design`. With ``method="qnmdif"``
    (the serial baseline) the refinement, too, asks for one point at a time. The result's
    ``parameters`` are the last stage's mode amplitudes (``nm_0`` ...; their start values 0,
    that stage's base).
    """
    given = locals()  # the keywords of design() (DESIGN_KEYWORDS), for the CST stage
    t0 = time.perf_counter()
    opts = dict(options or {})
    maxfev = int(opts.pop("maxfev", AUTO_MAXFEV))
    if maxfev < 1:
        raise InputError(f"maxfev must be at least 1, got {maxfev}")
    xf = {
        "re": re,
        "ncrit": ncrit,
        "xfoil_timeout": xfoil_timeout,
        "xfoil_panels": xfoil_panels,
    }
    with executors.resolved(executor) as pool:
        first = design(
            target,
            start,
            "cst:8",
            **{
                **{k: given[k] for k in DESIGN_KEYWORDS},
                "executor": pool,
                "options": {**opts, "maxfev": min(CST_EVALUATIONS, maxfev)},
            },
        )
        left = maxfev - first.evaluations
        if (rms_goal is not None and first.rms_dcp <= rms_goal) or left < 10:
            return _relabel(first, t0)
        ref = refine(
            first.targets,
            first.airfoil,
            weights=weights,
            constraints=constraints,
            solver=solver,
            xs=first.xs,
            min_thickness=min_thickness,
            n_panels=n_panels,
            executor=pool,
            journal=journal,
            maxfev=left,
            rms_goal=rms_goal,
            nit0=int(first.result.nit),
            xfoil=xf,
            sequential=str(method).lower() == "qnmdif",
        )
    if not np.isfinite(ref.fun):  # the refinement could not start: the CST stage's design
        stats = _merged(first.result.evaluations, ref.evaluations)
        msg = f"CST stage: {first.message}; refinement: {ref.message}"
        result = dataclasses.replace(first.result, message=msg, evaluations=stats)
        return dataclasses.replace(
            _relabel(first, t0), result=result, evaluations=first.evaluations + ref.nfev
        )
    fun = CpMismatch(
        first.targets,
        ref.modes,
        solver=solver,
        xs=first.xs,
        min_thickness=min_thickness,
        weights=None if weights is None else tuple(weights),
        constraints=constraints,
        **xf,
    )
    try:
        solved = fun.solve(ref.v[None])
    except DesignFailures as exc:  # XFOIL failed on the design now (it solved in the run)
        solved = exc.values
    cu, cl = fun.station_cp(solved)
    rms = float(np.sqrt(np.sum(fun.residuals_of(cu, cl) ** 2)))
    evaluations = first.evaluations + ref.nfev
    history = tuple(first.result.history) + ref.history
    counts = np.concatenate(
        [first.history_evaluations, first.evaluations + np.cumsum([r.nfev for r in ref.history])]
    )
    values = np.concatenate(
        [first.history_rms, np.sqrt(np.maximum([r.fun for r in ref.history], 0.0))]
    )
    wall = time.perf_counter() - t0
    label = f"{first.method}+lm"
    result = OptimizeResult(
        x=ref.v,
        fun=ref.fun,
        jac=None,
        nit=len(history),
        nfev=evaluations - first.preconditioning_evaluations,
        success=ref.status == Status.SUCCESS,
        status=ref.status,
        message=f"CST stage: {first.message}; refinement: {ref.message}",
        method=label,
        history=history,
        evaluations=_merged(first.result.evaluations, ref.evaluations),
        wall_time=wall,
    )
    designed = ref.modes.airfoil(ref.v, first.airfoil.name)
    shape = first.target.shape
    return DesignResult(
        airfoil=designed,
        start=first.start,
        target=first.target,
        rms_dcp=rms,
        rms_dcp_start=first.rms_dcp_start,
        result=result,
        xs=first.xs,
        cp_upper=cu[0, 0],
        cp_lower=cl[0, 0],
        params="auto",
        parameters=ref.modes.parameters(ref.v),
        parameters_start=ref.modes.parameters(),
        solver=solver,
        method=label,
        evaluations=evaluations,
        preconditioning_evaluations=first.preconditioning_evaluations,
        history_evaluations=counts,
        history_rms=values,
        wall_time=wall,
        points=fun.points_of(solved, cu, cl),
        constraints=fun.constraint_rows(solved),
        max_shape_error=None if shape is None else shape_error(designed, shape),
        re=first.re,
        ncrit=first.ncrit,
    )


def _relabel(run: DesignResult, t0: float) -> DesignResult:
    """A CST-stage result as the result of ``params="auto"``."""
    return dataclasses.replace(run, params="auto", wall_time=time.perf_counter() - t0)
