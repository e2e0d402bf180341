"""Simulated annealing over discrete variables (Kirkpatrick, Gelatt & Vecchi 1983).

Each variable picks one element of its own list of choices. A move changes one variable to
another of its choices; it is accepted by the Metropolis rule, always when it lowers the
(penalized) objective and with probability exp(-delta / T) when it raises it. The temperature falls
geometrically, by ``cooling`` after every ``steps_per_temp`` moves, from ``T0`` (by default set so
that four in five uphill moves from the start would be accepted).

The random draws of a temperature stage (which variable each move changes, its new choice, the
uniform number of the Metropolis test) are made at once, at the start of the stage, by one
generator seeded with ``(seed, 0, stage)``; those of the calibration moves by one seeded with
``(seed, 1, 0)``. So move t's randomness depends on the seed and t alone (stages have a fixed
number of moves), and one generator per stage, not one per move, keeps the chain's own cost per
move at a few microseconds. Moves proposed while the chain stands still all start from the same
state, so ``batch`` of them can be evaluated at once and then examined in order: a batch never
crosses a stage, and the chain is the same one, move for move, whatever the batch size or the
executor, and a rerun replays a journal exactly.

Constraints come back from the objective as extra columns ``[f, c1, ..., cm]`` with ``c <= 0``
feasible; the chain minimizes ``f + penalty * sum(max(c, 0))``, and the best point reported is
the best feasible one visited whenever there is one.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from aerolab.errors import InputError
from aerolab.optimize.asktell import Ask, Incumbent, Iterate, Outcome
from aerolab.optimize.driver import check_options, drive
from aerolab.optimize.evaluate import Evaluator
from aerolab.optimize.result import OptimizeResult

_DEFAULTS: dict[str, Any] = {
    "T0": None,
    "cooling": 0.9,
    "steps_per_temp": None,  # 10 moves per variable
    "maxiter": 100,  # temperature stages
    "no_improve": 20,  # stop after this many stages without a better point
    "batch": 1,
    "penalty": 1e3,
    "calibration": 20,
    "eval_timeout": None,
}


@dataclass(frozen=True)
class _Choose:
    """Evaluate ``fun`` on the choices that an index vector selects (picklable)."""

    fun: Callable
    choices: tuple[tuple[Any, ...], ...]
    vectorized: bool = False

    def pick(self, idx: np.ndarray) -> tuple[Any, ...]:
        return tuple(c[int(i)] for c, i in zip(self.choices, idx, strict=True))

    def __call__(self, idx: np.ndarray, *args: Any) -> Any:
        if self.vectorized:
            return self.fun([self.pick(row) for row in np.atleast_2d(idx)], *args)
        return self.fun(self.pick(idx), *args)


def _penalized(values: Any, penalty: float) -> tuple[list[float], list[float], list[float]]:
    """Penalized objective, objective and summed constraint violation of each row.

    On Python floats: for the few rows of a batch that is several times faster than numpy's
    calls, and ``-inf + inf`` gives nan without a warning to silence.
    """
    v = np.asarray(values, dtype=float)
    if v.ndim == 1:
        f = v.tolist()
        return f, f, [0.0] * len(f)
    rows = v.tolist()
    f = [r[0] for r in rows]
    violation = [sum([max(c, 0.0) for c in r[1:]], 0.0) for r in rows]  # max(nan, 0.0) is nan
    return [a + penalty * b for a, b in zip(f, violation, strict=True)], f, violation


def _better(cost: float, violation: float, best_cost: float, best_violation: float) -> bool:
    """A feasible point beats any infeasible one; otherwise the lower penalized cost wins."""
    if (violation > 0) != (best_violation > 0):
        return not violation > 0
    return cost < best_cost


class _Draws:
    """The random draws of a run of moves, made at once by one generator.

    Move j changes variable ``var[j]`` (one of ``movable``) to choice ``pick[j]`` of its
    ``sizes - 1`` other choices, and is tested against the uniform number ``u[j]``.
    """

    def __init__(self, sizes: np.ndarray, movable: np.ndarray, key: list[int], n: int) -> None:
        rng = np.random.default_rng(key)
        var = movable[rng.integers(movable.size, size=n)]
        pick = rng.integers(0, sizes[var] - 1)
        u = rng.random(n)
        # Python lists: a move reads single elements, which are cheaper from a list
        self.var: list[int] = var.tolist()
        self.pick: list[int] = pick.tolist()
        self.u: list[float] = u.tolist()

    def proposals(self, state: np.ndarray, start: int, stop: int) -> np.ndarray:
        """Moves ``start`` to ``stop - 1``, each one from ``state``, as rows of index vectors."""
        X = np.empty((stop - start, state.size))
        X[:] = state
        for row, j in enumerate(range(start, stop)):  # a batch is a few moves: no numpy calls
            i, r = self.var[j], self.pick[j]
            X[row, i] = r if r < state[i] else r + 1
        return X


def _anneal(x0: np.ndarray, sizes: np.ndarray, seed: int, o: dict[str, Any]):
    """The annealing chain as an ask/tell generator over index vectors."""
    movable = np.flatnonzero(sizes > 1)
    penalty = float(o["penalty"])
    state = x0.astype(float)
    cost, f, violation = (float(a[0]) for a in _penalized((yield Ask(state[None, :])), penalty))
    if not np.isfinite(cost):
        return Outcome(state, f, None, 4, "the objective failed at the starting point")
    best, best_cost, best_f, best_violation = state.copy(), cost, f, violation
    yield Incumbent(best, best_f)
    if movable.size == 0:
        return Outcome(best, best_f, None, 0, "nothing to choose: every variable has one choice")
    T = o["T0"]
    if T is None:  # calibrate: uphill moves from the start accepted with probability 0.8
        n_trial = int(o["calibration"])
        trial = _Draws(sizes, movable, [seed, 1, 0], n_trial).proposals(state, 0, n_trial)
        c_trial = np.array(_penalized((yield Ask(trial)), penalty)[0])
        rise = c_trial[np.isfinite(c_trial)] - cost
        rise = rise[rise > 0]
        T = float(np.mean(rise) / -np.log(0.8)) if rise.size else max(abs(cost), 1.0) * 0.1
    T = float(T)
    per_stage = int(o["steps_per_temp"] or 10 * movable.size)
    batch = max(1, int(o["batch"]))
    stale = 0
    for stage in range(1, int(o["maxiter"]) + 1):
        improved = False
        draws = _Draws(sizes, movable, [seed, 0, stage], per_stage)
        t = 0  # move within the stage
        while t < per_stage:
            m = min(batch, per_stage - t)
            X = draws.proposals(state, t, t + m)
            c_new, f_new, v_new = _penalized((yield Ask(X)), penalty)
            for j, c in enumerate(c_new):
                delta = c - cost
                if delta <= 0 or (math.isfinite(delta) and draws.u[t + j] < math.exp(-delta / T)):
                    state, cost = X[j].copy(), c
                    if _better(cost, v_new[j], best_cost, best_violation):
                        best, best_cost, improved = state.copy(), cost, True
                        best_f, best_violation = f_new[j], v_new[j]
                        yield Incumbent(best, best_f)
                    t += j + 1
                    break
            else:
                t += m
        yield Iterate(best, best_f, float("nan"), T)
        stale = 0 if improved else stale + 1
        if stale >= int(o["no_improve"]):
            break
        T *= float(o["cooling"])
    if best_violation > 0:
        return Outcome(
            best, best_f, None, 2, f"no feasible point found (violation {best_violation:.3g})"
        )
    if stale >= int(o["no_improve"]):
        return Outcome(best, best_f, None, 0, f"no better point in {stale} temperature stages")
    return Outcome(best, best_f, None, 0, "temperature schedule completed")


def anneal(
    fun: Callable,
    choices: Sequence[Sequence[Any]],
    x0: Sequence[Any] | None = None,
    seed: int | None = None,
    maxfev: int | None = None,
    executor: Any = None,
    vectorized: bool = False,
    journal: str | None = None,
    options: dict[str, Any] | None = None,
    callback: Callable[[OptimizeResult], Any] | None = None,
    *,
    args: Sequence[Any] = (),
    quiet: bool = False,
) -> OptimizeResult:
    """Minimize ``fun`` over discrete choices by simulated annealing.

    Parameters
    ----------
    fun : callable
        ``fun(values, *args)`` with ``values`` a tuple holding the chosen element of each
        variable; returns a float, or a 1-D array ``[f, c1, ..., cm]`` with constraints
        ``c <= 0`` feasible. With ``vectorized=True`` it receives a list of such tuples and
        returns shape ``(k,)`` or ``(k, 1 + m)``.
    choices : sequence of sequences
        ``choices[i]`` lists what variable i may take (any picklable values).
    x0 : sequence, optional
        Starting values, one element of each ``choices[i]``; random (from ``seed``) when omitted.
    seed : int, optional
        Makes the run reproducible; the same seed gives the same chain on any executor and batch.
    maxfev : int, optional
        Budget of distinct evaluations.
    executor, vectorized, journal, callback, args, quiet
        As for `aerolab.optimize.minimize`.
    options : dict, optional
        ``T0`` (initial temperature; default calibrated from ``calibration`` = 20 moves out of
        ``x0``), ``cooling`` (0.9 per stage), ``steps_per_temp`` (10 per variable), ``maxiter``
        (100 stages), ``no_improve`` (stop after 20 stages without a better point), ``batch``
        (moves evaluated as one batch, 1), ``penalty`` (1e3, weight of the summed violations),
        ``eval_timeout``.

    Returns
    -------
    OptimizeResult
        ``x`` is a tuple of the chosen values of the best point found, ``fun`` its objective
        ``f``; ``success`` is False when that point violates a constraint.
    """
    opts = check_options(options, _DEFAULTS, "anneal")
    table = tuple(tuple(c) for c in choices)
    if not table:
        raise InputError("anneal needs at least one variable")
    for i, c in enumerate(table):
        if not c:
            raise InputError(f"choices[{i}] is empty")
    if not 0 < float(opts["cooling"]) < 1:
        raise InputError(f"option 'cooling' must lie in (0, 1), got {opts['cooling']!r}")
    if opts["T0"] is not None and not float(opts["T0"]) > 0:
        raise InputError(f"option 'T0' must be positive, got {opts['T0']!r}")
    sizes = np.array([len(c) for c in table])
    if seed is None:
        seed = int(np.random.SeedSequence().entropy % 2**63)
    if x0 is None:
        rng = np.random.default_rng([seed, 2])
        start = np.array([rng.integers(s) for s in sizes])
    else:
        if len(x0) != len(table):
            raise InputError(f"x0 has {len(x0)} values for {len(table)} variables")
        start = np.array([_index(table[i], v, i) for i, v in enumerate(x0)])
    chooser = _Choose(fun, table, bool(vectorized))
    with Evaluator(
        chooser,
        len(table),
        args=args,
        executor=executor,
        vectorized=vectorized,
        journal=journal,
        timeout=opts["eval_timeout"],
    ) as evaluator:
        return drive(
            _anneal(start, sizes, int(seed), opts),
            evaluator,
            "anneal",
            maxfev=maxfev,
            callback=callback,
            quiet=quiet,
            x_out=chooser.pick,
        )


def _index(options: tuple[Any, ...], value: Any, i: int) -> int:
    for j, c in enumerate(options):
        if c == value or (np.ndim(c) and np.array_equal(c, value)):
            return j
    raise InputError(f"x0[{i}] = {value!r} is not one of choices[{i}]")
