"""Result types of the optimizers: scipy's field names, plus an iteration history."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from aerolab.parameters import Parameters
from aerolab.results import Result, Status


@dataclass(frozen=True)
class IterationRecord:
    """One iteration of an optimizer.

    Attributes
    ----------
    nit : int
        Iteration number, starting at 1.
    fun : float
        Objective value at the end of the iteration.
    grad_norm : float
        Infinity norm of the projected gradient (NaN for methods without a gradient).
    step : float
        Euclidean length of the step taken in this iteration (for annealing: the temperature).
    nfev : int
        Distinct points evaluated (computed or replayed) in this iteration.
    wall_time : float
        Seconds spent in this iteration.
    """

    nit: int
    fun: float
    grad_norm: float
    step: float
    nfev: int
    wall_time: float


@dataclass(frozen=True)
class EvaluationStats:
    """Counters of the batch evaluator.

    ``requested`` points were asked for; of those, ``computed`` were evaluated by the objective,
    ``replayed`` came from the journal of an earlier run and ``cached`` repeated a point already
    known in this run. ``failed`` counts computed or replayed points whose evaluation failed.
    ``batch_wall_times`` holds the seconds spent on each batch and ``batch_computed`` how many
    of its points were computed. ``errors`` holds the error text of each failed point, in the
    order they failed (the first `aerolab.optimize.evaluate.MAX_ERRORS`).
    """

    requested: int = 0
    computed: int = 0
    replayed: int = 0
    cached: int = 0
    failed: int = 0
    resubmitted: int = 0
    batch_wall_times: tuple[float, ...] = ()
    batch_computed: tuple[int, ...] = ()
    errors: tuple[str, ...] = ()


@dataclass(frozen=True)
class OptimizeResult(Result):
    """The outcome of `minimize` or `anneal`, with scipy's field names.

    Attributes
    ----------
    x : numpy.ndarray or tuple
        The solution (for `anneal`: a tuple with the chosen element of each variable). When the
        run started from `Parameters`, the values of the free parameters, in order.
    fun : float
        Objective value at ``x``.
    jac : numpy.ndarray or None
        Gradient estimate at ``x`` (None for `anneal`).
    nit : int
        Iterations performed.
    nfev : int
        Distinct points evaluated (computed in this run or replayed from its journal).
    success : bool
        Whether a convergence criterion was met.
    status : Status
        ``SUCCESS`` (0) converged, ``LIMIT`` (1) iteration or evaluation limit, ``NO_PROGRESS``
        (2) no further progress possible, ``STOPPED`` (3) by the callback, ``ALL_FAILED`` (4)
        every evaluation failed.
    message : str
        What ended the run.
    method : str
        Name of the method.
    history : tuple of IterationRecord
        One record per iteration.
    evaluations : EvaluationStats
        Counters of the evaluator.
    wall_time : float
        Seconds for the whole run.
    """

    x: Any
    fun: float
    jac: np.ndarray | None
    nit: int
    nfev: int
    success: bool
    status: Status
    message: str
    method: str = ""
    history: tuple[IterationRecord, ...] = field(default=())
    evaluations: EvaluationStats = field(default_factory=EvaluationStats)
    wall_time: float = 0.0

    params: Parameters | None = None
    """The solution as `aerolab.parameters.Parameters` (the free values set to ``x``, the fixed
    ones kept) when ``x0`` was given as Parameters; None for an array ``x0``."""

    chains: tuple[OptimizeResult, ...] = ()
    """Multi-start annealing (``anneal(..., starts=k)``): one result per chain, in chain order
    (chain 0 the one from ``x0``); empty for a single run."""

    spread: float = float("nan")
    """Multi-start: the largest minus the smallest ``fun`` of the chains (NaN for one run)."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "status", Status(self.status))

    def __repr__(self) -> str:  # compact, like scipy's
        x = (
            np.array2string(np.asarray(self.x), precision=6)
            if not isinstance(self.x, tuple)
            else self.x
        )
        return (
            f"OptimizeResult(method={self.method!r}, success={self.success}, status={self.status}, "
            f"message={self.message!r}, fun={self.fun:.6g}, x={x}, nit={self.nit}, "
            f"nfev={self.nfev})"
        )
