"""`minimize`: the scipy-style entry point to PARQNM and QNMDIF."""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from aerolab.errors import InputError
from aerolab.optimize import quasi_newton
from aerolab.optimize.driver import check_options, drive
from aerolab.optimize.evaluate import Evaluator
from aerolab.optimize.executors import ExecutorLike
from aerolab.optimize.journal import RUN_LIMITS
from aerolab.optimize.result import OptimizeResult
from aerolab.parameters import Parameters

METHODS = {"parqnm": quasi_newton.parqnm, "qnmdif": quasi_newton.qnmdif}

_DEFAULTS: dict[str, Any] = {
    "maxiter": None,  # 200 n
    "maxfev": None,
    "gtol": 1e-6,
    "ftol": 1e-12,
    "xtol": 1e-12,
    "fd_step": None,  # relative step: 6e-6 central, 1.5e-8 forward
    "fd_floor": None,  # absolute floor of the step: fd_step
    "line_points": 8,
    "line_range": (0.25, 2.0),
    "line_refine": False,
    "line_search": "parabolic",  # QNMDIF only; or "backtracking"
    "eval_timeout": None,
    "speculative": "auto",
    "chunks_per_worker": 1,
    "min_chunk": 1,
}


def parse_bounds(bounds: Any, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper bound arrays from None, a sequence of (lo, hi) pairs or a scipy `Bounds`."""
    lb, ub = np.full(n, -np.inf), np.full(n, np.inf)
    if bounds is None:
        return lb, ub
    if hasattr(bounds, "lb") and hasattr(bounds, "ub"):
        lb = np.broadcast_to(np.asarray(bounds.lb, dtype=float), (n,)).copy()
        ub = np.broadcast_to(np.asarray(bounds.ub, dtype=float), (n,)).copy()
    else:
        pairs = list(bounds)
        if len(pairs) != n:
            raise InputError(f"bounds has {len(pairs)} pairs for {n} variables")
        for i, pair in enumerate(pairs):
            try:
                lo, hi = pair
            except (TypeError, ValueError):
                raise InputError(f"bounds[{i}] is not a (lower, upper) pair: {pair!r}") from None
            lb[i] = -np.inf if lo is None else float(lo)
            ub[i] = np.inf if hi is None else float(hi)
    bad = np.flatnonzero(~(lb <= ub))
    if bad.size:
        i = int(bad[0])
        raise InputError(f"bounds[{i}]: lower bound {lb[i]} exceeds upper bound {ub[i]}")
    return lb, ub


@dataclass(frozen=True)
class WithFixed:
    """``fun`` of the free values, called with every value of ``params`` (the fixed ones filled
    in, in the order of ``params.names``); picklable, and vectorized when ``fun`` is: a
    ``(k, n_free)`` batch becomes ``(k, len(params))``."""

    fun: Callable
    params: Parameters

    def __call__(self, x: np.ndarray, *args: Any) -> Any:
        return self.fun(self.params.full_vector(x), *args)


def free_problem(
    fun: Callable, x0: Any, bounds: Any
) -> tuple[Callable, np.ndarray, np.ndarray, np.ndarray, np.ndarray | None, Parameters | None]:
    """The objective of the free variables, their start, bounds and scales.

    ``x0`` is an array (then ``bounds`` gives the bounds and the scales are None) or
    `Parameters` (then the free values, their bounds and scales come from it; ``bounds`` must be
    None, and ``fun`` is wrapped in `WithFixed` when some parameters are fixed). Returns ``(fun,
    x0, lower, upper, scales, params)``, ``params`` being None for an array.
    """
    if isinstance(x0, Parameters):
        if bounds is not None:
            raise InputError(
                "x0 is Parameters, which carry their own bounds: leave out bounds= (set a "
                "parameter's lower and upper instead)"
            )
        if not x0.free_names:
            raise InputError("x0 has no free parameter")
        lb, ub = x0.bounds()
        wrapped = fun if len(x0.free_names) == len(x0) else WithFixed(fun, x0)
        return wrapped, _start(x0.free_values()), lb, ub, x0.scales(), x0
    x = _start(x0)
    lb, ub = parse_bounds(bounds, x.size)
    return fun, x, lb, ub, None, None


def _start(x0: Any) -> np.ndarray:
    x = np.asarray(x0, dtype=float).ravel()
    if x.size == 0:
        raise InputError("x0 is empty")
    if not np.all(np.isfinite(x)):
        raise InputError("x0 contains NaN or inf")
    return x


def _per_variable(value: Any, n: int, name: str) -> np.ndarray | None:
    if value is None:
        return None
    arr = np.asarray(value, dtype=float)
    try:
        arr = np.broadcast_to(arr, (n,)).copy()
    except ValueError:
        raise InputError(f"option {name!r} needs one value or {n}, got shape {arr.shape}") from None
    if not np.all(arr > 0):
        raise InputError(f"option {name!r} must be positive")
    return arr


def journal_problem(
    objective: Callable,
    method: str,
    options: dict[str, Any],
    lower: np.ndarray,
    upper: np.ndarray,
    scales: np.ndarray | None,
    params: Parameters | None,
) -> dict[str, Any]:
    """What binds a journal to a `minimize` run besides the objective's arguments: the user's
    objective, the method, the options but `RUN_LIMITS`, the bounds, the scales and, with
    `Parameters`, their names and fixed values (not the start values of the free ones)."""
    problem: dict[str, Any] = {
        "objective": objective,
        "method": method,
        "options": {k: v for k, v in options.items() if k not in RUN_LIMITS},
        "bounds": {"lower": lower, "upper": upper},
        "scales": scales,
    }
    if params is not None:
        problem["parameters"] = {
            "names": params.names,
            "fixed": {name: p.value for name, p in params.items() if not p.free},
        }
    return problem


def minimize(
    fun: Callable,
    x0: Parameters | Sequence[float] | np.ndarray,
    method: str = "parqnm",
    bounds: Any = None,
    executor: ExecutorLike = None,
    vectorized: bool = False,
    journal: str | os.PathLike[str] | None = None,
    options: dict[str, Any] | None = None,
    callback: Callable[[OptimizeResult], Any] | None = None,
    *,
    args: Sequence[Any] = (),
    quiet: bool = False,
    journal_repair: bool = False,
) -> OptimizeResult:
    """Minimize ``fun`` with a quasi-Newton method whose evaluations run in batches.

    Parameters
    ----------
    fun : callable
        ``fun(x, *args) -> float`` (or, with ``vectorized=True``, ``fun(X, *args) -> (k,)`` for
        ``X`` of shape ``(k, n)``). Must be picklable for process executors. When ``x0`` is
        `Parameters`, ``x`` holds the value of every parameter, fixed ones included, in the
        order of ``x0.names``.
    x0 : array_like or Parameters
        Starting point, shape ``(n,)``; or `aerolab.parameters.Parameters`, whose free values
        are optimized within their bounds (fixed parameters keep their values), and whose
        scales set the floor of the finite-difference steps (see ``fd_floor``).
    method : {"parqnm", "qnmdif"}
        ``"parqnm"``: the parallel quasi-Newton method (central-difference gradient of 2n points
        and a k-point line search, each one batch). ``"qnmdif"``: the sequential baseline
        (every point asked for on its own; forward differences switching to central when a
        direction fails and at the end; a line minimization by safeguarded parabolic
        interpolation).
    bounds : sequence of (lower, upper) or scipy.optimize.Bounds, optional
        Box bounds; None for an unbounded side. Not with `Parameters` (an `InputError`): they
        carry their bounds.
    executor : Executor, int, str or None
        Where evaluations run: None in-process; an int for a process pool of that many workers;
        a Dask scheduler address such as ``"tcp://127.0.0.1:8786"``; any
        `concurrent.futures.Executor` (`aerolab.optimize.process_pool`, Dask's
        ``Client.get_executor(pure=False)``, ``MPIPoolExecutor``).
    vectorized : bool
        Whether ``fun`` evaluates a whole ``(k, n)`` batch in one call.
    journal : path, optional
        JSON-lines journal: every evaluated point is appended as it arrives, and a run started
        again with the same journal replays it instead of evaluating again. The journal is
        bound to its problem (objective, args, method, options, bounds, scales, fixed parameters,
        ``vectorized``; see `aerolab.optimize.journal`): one written for another problem is an
        `InputError` naming what differs. The options that only stop the run (``maxiter``,
        ``maxfev``, ``gtol``, ``ftol``, ``xtol``) or schedule it (``eval_timeout``,
        ``chunks_per_worker``, ``min_chunk``) are not part of it, so a run can be resumed with a
        larger budget.
    options : dict, optional
        ``maxiter`` (200 n), ``maxfev``, ``gtol`` (1e-6, projected-gradient infinity norm),
        ``ftol`` (1e-12, relative reduction of f), ``xtol`` (1e-12, relative step),
        ``fd_step`` (relative finite-difference step, one value or one per variable; default
        6e-6 central, 1.5e-8 forward), ``fd_floor`` (absolute floor of the step, default
        ``fd_step`` times the parameter's ``scale``, 1 for an array ``x0``: the step of a
        variable is ``fd_step * max(|x|, scale)``), ``line_points`` (8), ``line_range``
        ((0.25, 2.0)), ``line_refine`` (False), ``eval_timeout`` (seconds per evaluation),
        for QNMDIF ``line_search`` ("parabolic": a line minimization, bracketing the minimum
        along the direction and closing in on it by safeguarded parabolic interpolation until
        the estimated directional derivative is 0.1 of its value at the start;
        "backtracking": back from the unit step to the first sufficient decrease), and
        for PARQNM ``speculative`` ("auto": gradient stencils of the most promising trial points
        go with the line search when the executor has workers to spare; True, False, or a
        number of trial points).
        With ``vectorized=True`` and an executor of several workers: ``chunks_per_worker`` (1:
        each batch is one call per worker; more: smaller chunks, taken by whichever worker is
        free, which evens out calls of uneven run time) and ``min_chunk`` (1: the fewest points
        per chunk when more chunks are asked for than that allows); see `Evaluator`.
    callback : callable, optional
        Called after each iteration with an `OptimizeResult` of the current state; returning
        True or raising StopIteration stops the run.
    args : tuple
        Extra arguments for ``fun``.
    quiet : bool
        No progress bar (there is none anyway when stderr is not a terminal).
    journal_repair : bool
        Keep the valid records of a journal with a bad line (the rest is dropped from the file)
        and bind a journal of an older aerolab, which has no record of its problem, to this one.

    Returns
    -------
    OptimizeResult
        ``x`` holds the free values; with `Parameters`, ``params`` is ``x0`` with them set.

    Examples
    --------
    >>> from aerolab.parameters import Parameter, Parameters
    >>> p = Parameters([Parameter("a", 0.0, lower=-1, upper=1), Parameter("b", 2.0, free=False)])
    >>> res = minimize(lambda v: (v[0] - 0.5) ** 2 + v[1], p)
    >>> round(res.params["a"].value, 6), res.params["b"].value
    (0.5, 2.0)
    """
    key = str(method).lower()
    if key not in METHODS:
        raise InputError(f"unknown method {method!r}; choose one of {', '.join(METHODS)}")
    objective = fun
    fun, x0, lb, ub, scales, params = free_problem(fun, x0, bounds)
    n = x0.size
    opts = check_options(options, _DEFAULTS, key)
    line_range = tuple(float(v) for v in opts["line_range"])
    if len(line_range) != 2 or not 0 < line_range[0] < line_range[1]:
        raise InputError(
            "option 'line_range' must be (q_min, q_max) with 0 < q_min < q_max, "
            f"got {opts['line_range']!r}"
        )
    if int(opts["line_points"]) < 1:
        raise InputError("option 'line_points' must be at least 1")
    if opts["line_search"] not in quasi_newton.LINE_SEARCHES:
        raise InputError(
            "option 'line_search' must be one of "
            f"{', '.join(map(repr, quasi_newton.LINE_SEARCHES))}, got {opts['line_search']!r}"
        )
    with Evaluator(
        fun,
        n,
        args=args,
        executor=executor,
        vectorized=vectorized,
        journal=journal,
        timeout=opts["eval_timeout"],
        chunks_per_worker=opts["chunks_per_worker"],
        min_chunk=opts["min_chunk"],
        problem=journal_problem(objective, key, opts, lb, ub, scales, params),
        journal_repair=journal_repair,
    ) as evaluator:
        settings = quasi_newton.Settings(
            maxiter=int(opts["maxiter"] or 200 * n),
            maxfev=opts["maxfev"],
            gtol=float(opts["gtol"]),
            ftol=float(opts["ftol"]),
            xtol=float(opts["xtol"]),
            fd_step=_per_variable(opts["fd_step"], n, "fd_step"),
            fd_floor=_per_variable(opts["fd_floor"], n, "fd_floor"),
            fd_scale=scales,
            line_points=int(opts["line_points"]),
            line_range=line_range,
            line_refine=bool(opts["line_refine"]),
            speculative=opts["speculative"],
            workers=evaluator.workers,
            line_search=str(opts["line_search"]),
        )
        algorithm = METHODS[key](x0, lb, ub, settings)
        return drive(
            algorithm,
            evaluator,
            key,
            maxfev=settings.maxfev,
            callback=callback,
            quiet=quiet,
            params=params,
        )
