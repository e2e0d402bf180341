"""PARQNM, the parallel quasi-Newton method, and QNMDIF, its sequential baseline.

Both are BFGS methods on the inverse Hessian with finite-difference gradients, written as ask/tell
generators (see `aerolab.optimize.asktell`).

PARQNM (parallel): every gradient is a batch of 2n central-difference points; the line search is
a batch of k trial steps (`linesearch.parallel_grid`). With more workers than the trial points
need, the gradient stencils of the most promising trials ride along with the line-search batch,
so the next gradient is already known when one of them wins.

QNMDIF (sequential, after Kennelly's routine, which follows Gill and Murray): every evaluation
is asked for on its own, one point after the other, as on the one processor of the paper's
baseline. Forward differences (n points) until a forward-difference direction fails to reduce f
in the line search, central differences (2n points) from then on; the same switch when the run
stalls on forward differences, and convergence is only declared on a central-difference
gradient. The line search is a sequential line minimization by safeguarded parabolic
interpolation (`linesearch.parabolic`), or with ``line_search="backtracking"`` the first
sufficient decrease (`linesearch.backtracking`).

Bounds are handled by projection: variables held at a bound by the gradient are fixed for the
step, trial points are clipped into the box, convergence uses the projected gradient.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import partial

import numpy as np

from aerolab.optimize import gradient, linesearch
from aerolab.optimize.asktell import Ask, Iterate, Outcome
from aerolab.results import Status


@dataclass(frozen=True)
class Settings:
    """Options common to both methods (see `aerolab.optimize.minimize`)."""

    maxiter: int
    maxfev: int | None
    gtol: float
    ftol: float
    xtol: float
    fd_step: np.ndarray | None
    fd_floor: np.ndarray | None
    line_points: int
    line_range: tuple[float, float]
    line_refine: bool
    speculative: int | str | bool
    workers: int
    line_search: str = "parabolic"
    """QNMDIF's line search: "parabolic" (a line minimization) or "backtracking"."""
    fd_scale: np.ndarray | None = None
    """Typical magnitude of each variable (`Parameter.scale`): the default floor of the
    finite-difference steps is ``fd_step * fd_scale``, so that ``h = fd_step max(|x|, scale)``;
    None: 1 for every variable."""


def projected_gradient_norm(x, g, lb, ub) -> float:
    """Infinity norm of x - P(x - g): zero exactly at a bound-constrained stationary point."""
    return float(np.max(np.abs(x - np.clip(x - g, lb, ub)))) if x.size else 0.0


def _free(x, g, lb, ub) -> np.ndarray:
    return ~(((x <= lb) & (g > 0)) | ((x >= ub) & (g < 0)))


def _direction(H, g, free) -> np.ndarray:
    p = np.zeros_like(g)
    idx = np.flatnonzero(free)
    p[idx] = -H[np.ix_(idx, idx)] @ g[idx]
    return p


def bfgs_update(H: np.ndarray, s: np.ndarray, y: np.ndarray, first: bool) -> np.ndarray:
    """BFGS update of the inverse Hessian; skipped when the curvature s.y is not positive."""
    sy = float(s @ y)
    if not sy > 1e-12 * np.linalg.norm(s) * np.linalg.norm(y):
        return H
    if first:  # scale the initial matrix (Nocedal & Wright, eq. 6.20)
        H = np.eye(s.size) * (sy / float(y @ y))
    rho = 1.0 / sy
    V = np.eye(s.size) - rho * np.outer(s, y)
    return V @ H @ V.T + rho * np.outer(s, s)


def _initial_scale(x, g) -> float:
    gmax = float(np.max(np.abs(g))) if g.size else 0.0
    return 0.1 * max(1.0, float(np.max(np.abs(x)))) / gmax if gmax > 0 else 1.0


def _stop(f_old, f_new, step, x, s: Settings) -> str | None:
    if f_old - f_new <= s.ftol * max(abs(f_old), abs(f_new), 1.0):
        return "relative reduction of f below ftol"
    if step <= s.xtol * (1.0 + float(np.linalg.norm(x))):
        return "step below xtol"
    return None


def _accept(H, first, x, f, g, line, g_new, lb, ub, s: Settings):
    """Move to the line search's point ``line.x`` (gradient ``g_new`` there), as both methods
    do: BFGS update of ``H``, the iterate reported; returns ``(H, x, f, g, reason)`` with
    ``reason`` the stopping criterion met, or None."""
    step_vec = line.x - x
    H = bfgs_update(H, step_vec, g_new - g, first)
    step = float(np.linalg.norm(step_vec))
    yield Iterate(line.x, line.f, projected_gradient_norm(line.x, g_new, lb, ub), step, g_new)
    return H, line.x, line.f, g_new, _stop(f, line.f, step, line.x, s)


def parqnm(x0: np.ndarray, lb: np.ndarray, ub: np.ndarray, s: Settings):
    """PARQNM generator (see the module docstring)."""
    n = x0.size
    rel, floor = _fd(s, n, gradient.CENTRAL_STEP)
    x = np.clip(x0, lb, ub)
    g, f = yield from gradient.central(x, None, rel, floor, lb, ub)
    if not np.isfinite(f):
        return Outcome(x, f, None, Status.ALL_FAILED, "the objective failed at the starting point")
    H = np.eye(n) * _initial_scale(x, g)
    first = True
    k = s.line_points
    n_spec = _speculative_count(s, n)
    speculate = (
        partial(_stencils_near_unit_step, count=n_spec, rel=rel, floor=floor, lb=lb, ub=ub)
        if n_spec
        else None
    )
    for _it in range(1, s.maxiter + 1):
        pg = projected_gradient_norm(x, g, lb, ub)
        if pg <= s.gtol:
            return Outcome(x, f, g, Status.SUCCESS, "projected gradient below gtol")
        free = _free(x, g, lb, ub)
        p = _direction(H, g, free)
        if not g @ p < 0:  # not a descent direction: restart from steepest descent
            H = np.eye(n) * _initial_scale(x, g)
            first = True
            p = _direction(H, g, free)

        line = yield from linesearch.parallel_grid(
            x, f, p, lb, ub, k, s.line_range, s.line_refine, speculate=speculate
        )
        if line.q == 0.0 and not first:
            # the quasi-Newton model is stale: one more try along steepest descent
            H = np.eye(n) * _initial_scale(x, g)
            first = True
            p = _direction(H, g, free)
            line = yield from linesearch.parallel_grid(
                x, f, p, lb, ub, k, s.line_range, s.line_refine
            )
        if line.q == 0.0:
            return Outcome(x, f, g, Status.NO_PROGRESS, "line search found no decrease")
        g_new, _ = yield from gradient.central(line.x, line.f, rel, floor, lb, ub)
        H, x, f, g, reason = yield from _accept(H, first, x, f, g, line, g_new, lb, ub, s)
        first = False
        if reason:
            return Outcome(x, f, g, Status.SUCCESS, reason)
    return Outcome(x, f, g, Status.LIMIT, "maximum number of iterations reached")


def _fd(s: Settings, n: int, default: float) -> tuple[np.ndarray, np.ndarray]:
    """Relative steps and their absolute floors for finite differences: the floor is
    ``fd_floor`` where given, else the relative step times the variable's scale (1 unless the
    run started from `Parameters`)."""
    rel = s.fd_step if s.fd_step is not None else np.full(n, default)
    if s.fd_floor is not None:
        return rel, s.fd_floor
    return rel, (rel if s.fd_scale is None else rel * s.fd_scale)


def _stencils_near_unit_step(qs, pts, count, rel, floor, lb, ub) -> np.ndarray:
    """Gradient stencils of the ``count`` trial points nearest q = 1, where the BFGS model puts
    the minimum along the search direction."""
    order = np.argsort(np.abs(np.log(qs)))[:count]
    return np.vstack([gradient.central_stencil(pts[j], rel, floor, lb, ub) for j in order])


def _speculative_count(s: Settings, n: int) -> int:
    if s.speculative is False:
        return 0
    spare = max(0, (s.workers - s.line_points) // (2 * n)) if n else 0
    if s.speculative is True:
        return max(1, spare)
    if s.speculative == "auto":
        return spare
    return int(s.speculative)


def qnmdif(x0: np.ndarray, lb: np.ndarray, ub: np.ndarray, s: Settings):
    """QNMDIF generator (see the module docstring)."""
    n = x0.size
    x = np.clip(x0, lb, ub)
    f = float((yield from _single(x)))
    if not np.isfinite(f):
        return Outcome(x, f, None, Status.ALL_FAILED, "the objective failed at the starting point")
    central = False

    search = LINE_SEARCHES[s.line_search]

    def grad(x, f, central):
        if central:
            g, _ = yield from one_at_a_time(
                gradient.central(x, f, *_fd(s, n, gradient.CENTRAL_STEP), lb, ub)
            )
            return g
        return (
            yield from one_at_a_time(
                gradient.forward(x, f, *_fd(s, n, gradient.FORWARD_STEP), lb, ub)
            )
        )

    g = yield from grad(x, f, central)
    H = np.eye(n) * _initial_scale(x, g)
    first = True
    for _it in range(1, s.maxiter + 1):
        while True:
            if projected_gradient_norm(x, g, lb, ub) <= s.gtol:
                if central:
                    return Outcome(x, f, g, Status.SUCCESS, "projected gradient below gtol")
                central = True  # confirm convergence on a central-difference gradient
                g = yield from grad(x, f, central)
                continue
            free = _free(x, g, lb, ub)
            p = _direction(H, g, free)
            slope = float(g @ p)
            if not slope < 0:
                H = np.eye(n) * _initial_scale(x, g)
                first = True
                p = _direction(H, g, free)
                slope = float(g @ p)
            if search is linesearch.parabolic:
                rel = gradient.CENTRAL_STEP if central else gradient.FORWARD_STEP
                h = gradient.steps(x, *_fd(s, n, rel))  # the gradient's own steps
                line = yield from search(x, f, slope, p, lb, ub, min_step=h)
            else:
                line = yield from search(x, f, slope, p, lb, ub)
            if line.q > 0.0:
                break
            if not central:  # the forward-difference direction failed: switch to central
                central = True
                g = yield from grad(x, f, central)
                continue
            if not first:
                H = np.eye(n) * _initial_scale(x, g)
                first = True
                continue
            return Outcome(x, f, g, Status.NO_PROGRESS, "line search found no decrease")
        g_new = yield from grad(line.x, line.f, central)
        H, x, f, g, reason = yield from _accept(H, first, x, f, g, line, g_new, lb, ub, s)
        first = False
        if reason:
            if central:
                return Outcome(x, f, g, Status.SUCCESS, reason)
            central = True  # stalled on forward differences: go on with central ones
            g = yield from grad(x, f, central)
    return Outcome(x, f, g, Status.LIMIT, "maximum number of iterations reached")


LINE_SEARCHES = {"parabolic": linesearch.parabolic, "backtracking": linesearch.backtracking}
"""QNMDIF's line searches, by the name of the ``line_search`` option."""


def one_at_a_time(sub):
    """Run the ask/tell sub-generator ``sub`` asking for one point per batch: each of its
    batches is asked for row by row, in order, and the values handed back together."""
    reply = None
    try:
        while True:
            message = sub.send(reply)
            if isinstance(message, Ask):
                values = np.empty(len(message.X))
                for k, row in enumerate(message.X):
                    values[k] = (yield Ask(row[None, :]))[0]
                reply = values
            else:
                reply = yield message
    except StopIteration as stop:
        return stop.value


def _single(x):
    F = yield Ask(x[None, :])
    return F[0]
