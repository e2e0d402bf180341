"""Line searches as ask/tell sub-generators.

`parallel_grid` is PARQNM's: k trial steps q equally spaced in [q_min, q_max] along the direction,
evaluated as one batch, the best kept; the grid moves down when no trial improves and up when the
best sits at the far end, and an optional second, finer batch refines around the best.
`parabolic` is the sequential baseline's (QNMDIF's, after Gill and Murray's safeguarded
steplength algorithm): one trial at a time, a line *minimization* that brackets the minimum along
the direction and closes in on it by safeguarded parabolic interpolation. `backtracking` is the
cheaper alternative (``options={"line_search": "backtracking"}``): one trial at a time, stepping
back by safeguarded parabolic interpolation until the first sufficient decrease (Armijo).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from aerolab.optimize.asktell import Ask


@dataclass(frozen=True)
class _LineResult:
    """Outcome of a line search: the step ``q``, the point and its value (q = 0: no decrease).

    A step inside an optimizer, not a result of a run: private, and off the result contract."""

    q: float
    x: np.ndarray
    f: float
    trials: int


def _points(x, p, qs, lb, ub):
    return np.clip(x + np.outer(qs, p), lb, ub)


def parallel_grid(
    x: np.ndarray,
    f0: float,
    p: np.ndarray,
    lb: np.ndarray,
    ub: np.ndarray,
    k: int = 8,
    q_range: tuple[float, float] = (0.25, 2.0),
    refine: bool = False,
    max_batches: int = 12,
    speculate: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
):
    """Parallel grid line search (generator yielding `Ask`, returning `_LineResult`).

    ``speculate(qs, points)`` may return extra rows to evaluate with the first batch (the gradient
    stencils of the most promising trial points).
    """
    lo, hi = q_range
    best = _LineResult(0.0, x, f0, 0)
    trials = 0
    spacing = (hi - lo) / max(k - 1, 1)
    for batch in range(max_batches):
        qs = np.linspace(lo, hi, k) if k > 1 else np.array([hi])
        pts = _points(x, p, qs, lb, ub)
        extra = speculate(qs, pts) if (speculate is not None and batch == 0) else None
        X = pts if extra is None or not len(extra) else np.vstack([pts, extra])
        F = (yield Ask(X))[:k]
        trials += k
        j = int(np.argmin(F))
        if F[j] < best.f:
            best = _LineResult(float(qs[j]), pts[j], float(F[j]), trials)
        spacing = (hi - lo) / max(k - 1, 1)
        if best.q == 0.0:
            # nothing better: look closer to the current point
            if np.max(np.abs(pts[0] - x)) <= 1e-14 * (1 + np.max(np.abs(x))):
                break
            lo, hi = lo / k, lo * (k - 1) / k
        elif j == k - 1 and best.q == qs[-1] and np.all(np.isfinite(F)) and F[-1] < F[-2]:
            width = hi - lo
            lo, hi = hi + width / (k - 1), hi + 4 * width  # still going down: look further
        else:
            break
    if refine and best.q > 0.0 and k > 1:
        qs = best.q + spacing * np.linspace(-0.5, 0.5, k + 2)[1:-1]
        qs = qs[qs > 0]
        pts = _points(x, p, qs, lb, ub)
        F = yield Ask(pts)
        trials += len(qs)
        j = int(np.argmin(F))
        if F[j] < best.f:
            best = _LineResult(float(qs[j]), pts[j], float(F[j]), trials)
    return _LineResult(best.q, best.x, best.f, trials)


def backtracking(
    x: np.ndarray,
    f0: float,
    slope: float,
    p: np.ndarray,
    lb: np.ndarray,
    ub: np.ndarray,
    q0: float = 1.0,
    c1: float = 1e-4,
    max_trials: int = 30,
):
    """Sequential backtracking line search with safeguarded parabolic interpolation.

    One trial point per batch. The next trial is the minimum of the parabola through ``f0``, the
    slope ``g . p`` at q = 0 and the last trial, kept within [0.1 q, 0.5 q] of the last step.
    Stops at the first step with f(q) <= f0 + c1 q slope (Armijo). Generator yielding `Ask`,
    returning `_LineResult` (q = 0 when no step decreased f).
    """
    q = q0
    for trial in range(1, max_trials + 1):
        xq = np.clip(x + q * p, lb, ub)
        if np.max(np.abs(xq - x)) <= 1e-14 * (1 + np.max(np.abs(x))):
            break
        fq = float((yield Ask(xq[None, :]))[0])
        if np.isfinite(fq) and fq <= f0 + c1 * q * slope:
            return _LineResult(q, xq, fq, trial)
        if np.isfinite(fq):
            denom = 2.0 * (fq - f0 - slope * q)
            q_new = -slope * q * q / denom if denom > 0 else 0.5 * q
        else:
            q_new = 0.5 * q
        q = float(np.clip(q_new, 0.1 * q, 0.5 * q))
    return _LineResult(0.0, x, f0, max_trials)


@dataclass(frozen=True)
class _Parabola:
    """A parabola along the line, as its curvature ``c`` (half the second derivative) and its
    derivative ``d_ref`` at ``q_ref``: the derivative at q is ``d_ref + 2 c (q - q_ref)``."""

    c: float
    q_ref: float
    d_ref: float

    def slope(self, q: float) -> float:
        return self.d_ref + 2.0 * self.c * (q - self.q_ref)

    def vertex(self) -> float:
        return self.q_ref - self.d_ref / (2.0 * self.c)


def _through_slope(f0: float, slope: float, q1: float, f1: float) -> _Parabola | None:
    """The parabola with value ``f0`` and derivative ``slope`` at 0, through (q1, f1)."""
    if not (np.isfinite(f1) and q1 > 0):
        return None
    return _Parabola((f1 - f0 - slope * q1) / (q1 * q1), 0.0, slope)


def _through_three(q: list[float], f: list[float]) -> _Parabola | None:
    """The parabola through three points (distinct abscissae, in increasing order)."""
    if not all(np.isfinite(f)):
        return None
    d12 = (f[1] - f[0]) / (q[1] - q[0])
    d23 = (f[2] - f[1]) / (q[2] - q[1])
    return _Parabola((d23 - d12) / (q[2] - q[0]), 0.5 * (q[0] + q[1]), d12)


def _model(qs: list[float], fs: list[float], i: int, f0: float, slope: float):
    """The parabola that models f along the line around the best point ``qs[i]``: through it and
    its two neighbours when it has both, through the last three points when it is the farthest,
    else (or where one of those failed) through f0 with the slope at 0 and the best trial (the
    nearest one while none is lower than f0)."""
    model = None
    if 0 < i < len(qs) - 1:
        model = _through_three(qs[i - 1 : i + 2], fs[i - 1 : i + 2])
    elif i >= 2:
        model = _through_three(qs[i - 2 : i + 1], fs[i - 2 : i + 1])
    if model is None:
        k = max(i, 1)
        model = _through_slope(f0, slope, qs[k], fs[k])
    return model


def _moving_range(x: np.ndarray, p: np.ndarray, lb: np.ndarray, ub: np.ndarray) -> float:
    """The largest step beyond which the point clipped into the bounds no longer moves."""
    with np.errstate(divide="ignore", invalid="ignore"):
        reach = np.where(p > 0, (ub - x) / p, np.where(p < 0, (lb - x) / p, 0.0))
    return float(np.max(reach)) if reach.size else 0.0


_GOLDEN = 0.5 * (3.0 - np.sqrt(5.0))  # 0.382: golden-section fraction


def parabolic(
    x: np.ndarray,
    f0: float,
    slope: float,
    p: np.ndarray,
    lb: np.ndarray,
    ub: np.ndarray,
    q0: float = 1.0,
    eta: float = 0.1,
    rtol: float = 1e-3,
    margin: float = 0.1,
    expand: float = 4.0,
    max_trials: int = 20,
    min_step: np.ndarray | None = None,
):
    """Sequential line minimization by safeguarded parabolic interpolation (Gill and Murray).

    One trial point per batch along ``x + q p`` (clipped into the bounds), starting at
    ``q = q0``. While no trial has a lower f than ``f0`` the step goes back to the minimum of the
    parabola through ``f0``, the slope ``g . p`` at q = 0 and the nearest trial, kept within
    [0.1, 0.5] of that trial's step. Once a trial is lower, the minimum is bracketed (the best
    trial between two higher points) or, while the best is the farthest trial, sought beyond it
    (up to ``expand`` times its step). Each next trial is the vertex of the parabola through the
    best trial and its neighbours, safeguarded: inside the interval of uncertainty, at least
    ``margin`` of its width from either end, and at least ``rtol`` times the best step from the
    best trial; golden section where the parabola is not convex.

    Stops, the best trial taken, when the derivative of that parabola at the best trial has
    fallen to ``eta`` times the slope at q = 0 (Gill and Murray's condition on the directional
    derivative, with the derivative estimated from the function values), when the interval of
    uncertainty is narrower than ``2 rtol`` times the best step, at the bounds, or after
    ``max_trials``. Without a decrease it gives up once a trial would move every variable by no
    more than ``min_step`` (QNMDIF passes its finite-difference steps: below them the gradient
    that set the direction says nothing). Generator yielding `Ask`, returning `_LineResult`
    (q = 0 when no step decreased f).
    """
    qs, fs, xs = [0.0], [float(f0)], [x]
    q_cap = _moving_range(x, p, lb, ub)
    t = min(float(q0), q_cap)
    trials = 0
    while trials < max_trials and t > 0:
        xt = np.clip(x + t * p, lb, ub)
        if np.max(np.abs(xt - x)) <= 1e-14 * (1 + np.max(np.abs(x))):
            break  # the step no longer moves the point
        j = int(np.searchsorted(qs, t))
        if any(abs(t - qs[k]) <= 1e-14 * t for k in (j - 1, j) if 0 <= k < len(qs)):
            break  # a step already tried (rounding): nothing new to learn
        ft = float((yield Ask(xt[None, :]))[0])
        trials += 1
        qs.insert(j, t)
        fs.insert(j, ft if np.isfinite(ft) else np.inf)
        xs.insert(j, xt)
        i = int(np.argmin(fs))  # the first of equal values: q = 0 wins a tie
        u = qs[i]
        model = _model(qs, fs, i, f0, slope)
        if i == 0:  # no decrease yet: step back towards q = 0
            hi = qs[1]
            v = model.vertex() if model is not None and model.c > 0 else 0.5 * hi
            t = float(np.clip(v, margin * hi, 0.5 * hi))
            if min_step is not None and np.all(np.abs(t * p) <= min_step):
                break  # below the finite-difference steps: the direction has failed
            continue
        if model is not None and abs(model.slope(u)) <= eta * abs(slope):
            break  # the directional derivative has fallen enough
        lo = qs[i - 1]
        convex = model is not None and model.c > 0
        if i == len(qs) - 1:  # the best is the farthest trial: the minimum may lie beyond
            if u >= q_cap:
                break  # on the bounds
            v = model.vertex() if convex else np.inf
            if v <= u:  # the minimum is back between lo and u
                t = float(np.clip(v, lo + margin * (u - lo), u - margin * (u - lo)))
            else:
                t = float(np.clip(v, u + margin * (u - lo), min(expand * u, q_cap)))
            continue
        hi = qs[i + 1]
        width = hi - lo
        if width <= 2.0 * rtol * u:
            break  # the interval of uncertainty is small enough
        if convex:
            v = model.vertex()
        elif hi - u > u - lo:
            v = u + _GOLDEN * (hi - u)
        else:
            v = u - _GOLDEN * (u - lo)
        t = float(np.clip(v, lo + margin * width, hi - margin * width))
        if abs(t - u) < rtol * u:  # a trial next to the best one tells nothing new
            t = u + rtol * u if hi - u > u - lo else u - rtol * u
    i = int(np.argmin(fs))
    if i == 0:
        return _LineResult(0.0, x, f0, trials)
    return _LineResult(qs[i], xs[i], fs[i], trials)
