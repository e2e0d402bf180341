"""Batch evaluation: a batch of points in, their values out in order.

Three ways to evaluate, one interface: in-process one point at a time, one vectorized call that
takes a ``(k, n)`` array, or through any `concurrent.futures.Executor`. The evaluator also

- records failures (an exception, a NaN or inf value, a timeout) with their error text; a failed
  point counts as +inf and the run goes on; a vectorized objective that fails on some points of a
  batch only may raise `BatchFailures` with the values of the others and a text per failed point
  (no point is evaluated again);
- replaces a process pool broken by a dead worker and resubmits the evaluations that were lost;
- appends every evaluated point to a journal and replays a journal of an earlier run instead of
  evaluating again;
- evaluates identical points once per run;
- counts what it did (`EvaluationStats`).
"""

from __future__ import annotations

import math
import os
import pickle
import signal
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import (
    FIRST_COMPLETED,
    BrokenExecutor,
    CancelledError,
    Executor,
    Future,
    ProcessPoolExecutor,
    wait,
)
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass
from numbers import Real
from typing import Any

import numpy as np

from aerolab.errors import InputError
from aerolab.optimize import executors
from aerolab.optimize.executors import ExecutorLike
from aerolab.optimize.journal import Journal, point_key
from aerolab.optimize.result import EvaluationStats

#: Most error texts of failed points kept in `EvaluationStats.errors` (the count goes on).
MAX_ERRORS = 1000
#: Longest per-evaluation time limit, in seconds (a week; the interval timer takes no more).
MAX_TIMEOUT = 7 * 24 * 3600.0


class EvaluationTimeout(Exception):
    """An evaluation ran past its time limit."""


class BatchFailures(Exception):
    """Raised by a vectorized objective that failed on some points of a batch only.

    Parameters
    ----------
    values : array_like (k,) or (k, m)
        The values of the batch (those of failed points are ignored).
    errors : sequence of str or None (k,)
        Why each point failed; None where it succeeded.

    The evaluator records the points with a text as failed with that text, the others with their
    values, and evaluates none of them again. Its message is the first failure's text.
    """

    def __init__(self, values: Any, errors: Sequence[str | None]) -> None:
        self.values = np.asarray(values, dtype=float)
        self.errors = [None if e is None else str(e) for e in errors]
        if self.values.ndim == 0 or self.values.shape[0] != len(self.errors):
            raise ValueError(
                f"BatchFailures: {len(self.errors)} errors for values of shape {self.values.shape}"
            )
        super().__init__(next((e for e in self.errors if e is not None), "no point failed"))


@dataclass(frozen=True)
class _Partial:
    """What a vectorized call that raised `BatchFailures` returns across the process boundary."""

    values: np.ndarray
    errors: tuple[str | None, ...]


@contextmanager
def _time_limit(seconds: float | None):
    """Raise `EvaluationTimeout` in the running code after ``seconds`` (main thread only)."""
    usable = (
        seconds is not None
        and seconds > 0
        and hasattr(signal, "setitimer")
        and threading.current_thread() is threading.main_thread()
    )
    if not usable:
        yield
        return

    def on_alarm(signum, frame):
        raise EvaluationTimeout(f"evaluation ran past {seconds:g} s")

    previous = signal.signal(signal.SIGALRM, on_alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def _describe(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def call_point(fun: Callable, x: np.ndarray, args: tuple, timeout: float | None):
    """Evaluate ``fun(x, *args)``; returns ``(True, value)`` or ``(False, error text)``.

    Runs wherever the executor puts it; exceptions never cross the process boundary.
    """
    try:
        with _time_limit(timeout):
            return True, fun(x, *args)
    except Exception as exc:  # noqa: BLE001 - any failure of user code is recorded
        return False, _describe(exc)


def call_batch(fun: Callable, X: np.ndarray, args: tuple, timeout: float | None):
    """Evaluate a vectorized ``fun(X, *args)`` on a ``(k, n)`` array; as `call_point`."""
    try:
        with _time_limit(timeout):
            return True, fun(X, *args)
    except BatchFailures as exc:
        return True, _Partial(exc.values, tuple(exc.errors))
    except Exception as exc:  # noqa: BLE001
        return False, _describe(exc)


class _Inline(Executor):
    """Runs each submitted call at once, in the calling thread."""

    def submit(self, fn, /, *args, **kwargs) -> Future:  # type: ignore[override]
        future: Future = Future()
        future.set_running_or_notify_cancel()
        try:
            future.set_result(fn(*args, **kwargs))
        except Exception as exc:  # noqa: BLE001
            future.set_exception(exc)
        return future


_INLINE = _Inline()


@dataclass
class _Task:
    rows: list[int]  # positions in the batch of points to compute
    vectorized: bool
    attempts: int = 0
    position: int = 0  # submission order, for the timeout backstop


class Evaluator:
    """Evaluate batches of points of one objective.

    Parameters
    ----------
    fun : callable
        ``fun(x, *args)`` returning a float or a 1-D array for one point ``x`` of shape ``(n,)``;
        with ``vectorized=True``, ``fun(X, *args)`` for ``X`` of shape ``(k, n)`` returning shape
        ``(k,)`` or ``(k, m)``. Must be picklable to run in other processes (a module-level function
        or a dataclass with ``__call__``).
    n : int
        Number of variables.
    args : tuple
        Extra positional arguments for ``fun``.
    executor : Executor, int, str or None
        None evaluates in-process; see `aerolab.optimize.executors.resolve` for the rest.
    vectorized : bool
        Whether ``fun`` takes a whole batch; with an executor, the batch is split into chunks,
        one call each (see ``chunks_per_worker``).
    chunks_per_worker : int
        With an executor of more than one worker, a vectorized batch is split into up to this
        many chunks per worker, of near equal size; a worker that finishes its chunk early takes
        the next one, so chunks of uneven run time balance out. 1 (default): one chunk per
        worker, the fewest calls. In-process or with one worker a batch is always one call.
    min_chunk : int
        Fewest points in a chunk when that makes fewer chunks than ``chunks_per_worker`` asks
        for (a call may have a fixed cost, such as starting a program); default 1.
    journal : path, optional
        JSON-lines file to append every evaluated point to, and to replay from; bound to its
        problem (see `aerolab.optimize.journal`).
    problem : mapping, optional
        What defines the run besides ``fun``, ``args`` and ``vectorized`` (the method, options,
        bounds ...), for the journal's fingerprint; a key ``"objective"`` stands for ``fun``
        (a wrapper's inner objective, say).
    journal_repair : bool
        Keep the valid records of a journal with a bad line, and bind an old journal without a
        fingerprint to this problem (see `aerolab.optimize.journal.Journal`).
    timeout : float, optional
        Per-evaluation time limit in seconds (per call when vectorized).
    max_attempts : int
        How often an evaluation lost with a dead worker is submitted before it counts as failed.
    """

    def __init__(
        self,
        fun: Callable,
        n: int,
        *,
        args: Sequence[Any] = (),
        executor: ExecutorLike = None,
        vectorized: bool = False,
        journal: str | os.PathLike[str] | None = None,
        timeout: float | None = None,
        max_attempts: int = 3,
        chunks_per_worker: int = 1,
        min_chunk: int = 1,
        problem: Mapping[str, Any] | None = None,
        journal_repair: bool = False,
    ) -> None:
        if not callable(fun):
            raise InputError(f"objective must be callable, got {type(fun).__name__}")
        for name, value in (("chunks_per_worker", chunks_per_worker), ("min_chunk", min_chunk)):
            if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1:
                raise InputError(f"{name} must be a whole number of at least 1, got {value!r}")
        if timeout is not None and (
            isinstance(timeout, bool)
            or not isinstance(timeout, Real)
            or not 0 < timeout <= MAX_TIMEOUT
        ):
            raise InputError(
                f"evaluation timeout must be a number of seconds in (0, {MAX_TIMEOUT:g}], "
                f"got {timeout!r}"
            )
        self.fun = fun
        self.n = int(n)
        self.args = tuple(args)
        self.vectorized = bool(vectorized)
        self.timeout = timeout
        self.max_attempts = int(max_attempts)
        self.chunks_per_worker = int(chunks_per_worker)
        self.min_chunk = int(min_chunk)
        self._resources = ExitStack()  # what resolving the executor opened
        self._executor = self._resources.enter_context(executors.resolved(executor))
        self._replacements: list[Executor] = []
        self._journal: Journal | None = None
        try:
            if self._executor is not None and _needs_pickle(self._executor):
                try:
                    pickle.dumps((fun, self.args))
                except Exception as exc:  # noqa: BLE001
                    raise InputError(
                        f"objective cannot be sent to worker processes ({_describe(exc)}); "
                        "use a module-level function or a dataclass with __call__"
                    ) from None
            if journal is not None:
                described = {
                    "objective": fun,
                    "args": self.args,
                    "vectorized": self.vectorized,
                    **(problem or {}),
                }
                self._journal = Journal(journal, self.n, described, repair=journal_repair)
        except BaseException:
            self.close()
            raise
        self.workers = executors.worker_count(self._executor)
        self._known: dict[bytes, tuple[Any, str | None]] = {}
        self._value_shape: tuple[int, ...] | None = None
        self._counts = dict(requested=0, computed=0, replayed=0, cached=0, failed=0, resubmitted=0)
        self._batch_times: list[float] = []
        self._batch_computed: list[int] = []
        self._errors: list[str] = []
        self.last_errors: list[str | None] = []

    # -- public -----------------------------------------------------------------------------
    @property
    def stats(self) -> EvaluationStats:
        return EvaluationStats(
            **self._counts,
            batch_wall_times=tuple(self._batch_times),
            batch_computed=tuple(self._batch_computed),
            errors=tuple(self._errors),
        )

    @property
    def nfev(self) -> int:
        """Distinct points evaluated in this run, computed or replayed."""
        return self._counts["computed"] + self._counts["replayed"]

    def __call__(self, X: np.ndarray) -> np.ndarray:
        """Values of the points in ``X`` (shape ``(k, n)``), +inf where an evaluation failed."""
        return self.evaluate(X)[0]

    def evaluate(self, X: np.ndarray) -> tuple[np.ndarray, list[str | None]]:
        """Values and error texts (None where the evaluation succeeded) of the points in ``X``."""
        start = time.perf_counter()
        X = np.atleast_2d(np.asarray(X, dtype=float))
        if X.shape[1] != self.n:
            raise InputError(f"points have {X.shape[1]} variables, expected {self.n}")
        keys = [point_key(x) for x in X]
        todo: dict[bytes, int] = {}
        for row, key in enumerate(keys):
            if key in self._known or key in todo:
                self._counts["cached"] += 1
            elif self._journal is not None and key in self._journal.entries:
                value, error = self._journal.entries[key]
                if error is None:
                    value, error = self._check(value)
                self._known[key] = (value if error is None else None, error)
                self._counts["replayed"] += 1
                self._counts["failed"] += error is not None
                self._keep_error(error)
            else:
                todo[key] = row
        self._counts["requested"] += len(keys)
        if todo:
            self._compute(X, list(todo.values()), keys)
        results = [self._known[key] for key in keys]
        self.last_errors = [error for _, error in results]
        self._batch_times.append(time.perf_counter() - start)
        self._batch_computed.append(len(todo))
        return self._assemble([value for value, _ in results]), self.last_errors

    def close(self) -> None:
        """Close the journal and whatever executors this evaluator created."""
        if self._journal is not None:
            self._journal.close()
        for ex in self._replacements:
            ex.shutdown(wait=False, cancel_futures=True)
        self._resources.close()

    def __enter__(self) -> Evaluator:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()

    # -- internals --------------------------------------------------------------------------
    def _check(self, value: Any) -> tuple[Any, str | None]:
        """Validate one value: finite, and of the shape the first value had."""
        try:
            v = np.asarray(value, dtype=float)
        except (TypeError, ValueError) as exc:
            return None, f"objective returned a non-numeric value ({_describe(exc)})"
        if v.ndim > 1:
            return None, f"objective returned an array of shape {v.shape}, expected a scalar or 1-D"
        if self._value_shape is None:
            self._value_shape = v.shape
        elif v.shape != self._value_shape:
            return (
                None,
                f"objective returned shape {v.shape}, earlier values had {self._value_shape}",
            )
        if not np.all(np.isfinite(v)):
            return None, "objective returned a non-finite value"
        return (float(v) if v.ndim == 0 else v), None

    def _record(self, x: np.ndarray, key: bytes, value: Any, error: str | None) -> None:
        if error is None:
            value, error = self._check(value)
        self._known[key] = (value if error is None else None, error)
        self._counts["computed"] += 1
        self._counts["failed"] += error is not None
        self._keep_error(error)
        if self._journal is not None:
            self._journal.append(x, value, error)

    def _keep_error(self, error: str | None) -> None:
        if error is not None and len(self._errors) < MAX_ERRORS:
            self._errors.append(error)

    def _assemble(self, values: list[Any]) -> np.ndarray:
        shape = self._value_shape or ()
        out = np.full((len(values), *shape), np.inf)
        for i, v in enumerate(values):
            if v is not None:
                out[i] = v
        return out

    def _tasks(self, rows: list[int]) -> list[_Task]:
        if not self.vectorized:
            return [_Task([r], False) for r in rows]
        chunks = np.array_split(np.asarray(rows), self._chunk_count(len(rows)))
        return [_Task(c.tolist(), True) for c in chunks if len(c)]

    def _chunk_count(self, k: int) -> int:
        """Chunks to split a vectorized batch of ``k`` points into."""
        if self._executor is None or self.workers <= 1:
            return 1
        wanted = self.workers * self.chunks_per_worker
        floor = max(self.workers, k // self.min_chunk)  # never fewer than one per worker
        return max(1, min(k, wanted, floor))

    def _submit(self, task: _Task, X: np.ndarray) -> Future:
        ex = self._executor if self._executor is not None else _INLINE
        if task.vectorized:
            return ex.submit(call_batch, self.fun, X[task.rows], self.args, self.timeout)
        return ex.submit(call_point, self.fun, X[task.rows[0]], self.args, self.timeout)

    def _compute(self, X: np.ndarray, rows: list[int], keys: list[bytes]) -> None:
        queue = self._tasks(rows)
        while queue:
            queue = self._run(queue, X, keys)

    def _run(self, tasks: list[_Task], X: np.ndarray, keys: list[bytes]) -> list[_Task]:
        """Submit ``tasks``, record their results; returns the tasks to submit again."""
        again: list[_Task] = []
        lost: list[_Task] = []
        pending: dict[Future, _Task] = {}
        for position, task in enumerate(tasks):
            task.position = position
            try:
                pending[self._submit(task, X)] = task
            except BrokenExecutor:
                lost.append(task)
        start = time.monotonic()
        while pending:
            done, _ = wait(list(pending), timeout=0.25, return_when=FIRST_COMPLETED)
            for future in done:
                task = pending.pop(future)
                try:
                    ok, payload = future.result()
                except BrokenExecutor:
                    lost.append(task)
                    continue
                except CancelledError:
                    ok, payload = False, "evaluation cancelled"
                except Exception as exc:  # noqa: BLE001 - e.g. Dask's KilledWorker
                    ok, payload = False, _describe(exc)
                again += self._finish(task, ok, payload, X, keys)
            if self.timeout is not None and self._expire(pending, start, X, keys):
                lost += pending.values()  # a worker is stuck: restart the pool, resubmit the rest
                for future in pending:
                    future.cancel()
                pending.clear()
        if lost:
            self._replace_executor()
        for task in lost:
            task.attempts += 1
            if task.attempts < self.max_attempts:
                again.append(task)
                self._counts["resubmitted"] += len(task.rows)
            else:
                for r in task.rows:
                    self._record(X[r], keys[r], None, "worker died while evaluating")
        return again

    def _finish(
        self, task: _Task, ok: bool, payload: Any, X: np.ndarray, keys: list[bytes]
    ) -> list[_Task]:
        """Record a finished task; a failed vectorized chunk comes back as one task per point."""
        if not task.vectorized:
            r = task.rows[0]
            self._record(X[r], keys[r], payload if ok else None, None if ok else payload)
            return []
        if ok and isinstance(payload, _Partial):
            if len(payload.errors) == len(task.rows):
                for i, r in enumerate(task.rows):
                    error = payload.errors[i]
                    self._record(X[r], keys[r], None if error else payload.values[i], error)
                return []
            ok = False
            payload = f"BatchFailures for {len(payload.errors)} of {len(task.rows)} points"
        if ok:
            values = np.asarray(payload, dtype=float)
            if values.ndim == 0 or values.shape[0] != len(task.rows):
                ok = False
                payload = (
                    f"vectorized objective returned shape {values.shape} "
                    f"for {len(task.rows)} points"
                )
        if ok:
            for i, r in enumerate(task.rows):
                self._record(X[r], keys[r], values[i], None)
            return []
        if len(task.rows) == 1:
            self._record(X[task.rows[0]], keys[task.rows[0]], None, payload)
            return []
        return [_Task([r], True) for r in task.rows]  # isolate the failing points

    def _expire(self, pending: dict[Future, _Task], start: float, X, keys) -> bool:
        """Fail evaluations that outlived any schedule the time limit allows.

        The limit is enforced inside the evaluation where it runs on a main thread (process pools,
        in-process); this backstop covers worker threads (Dask) and code stuck outside Python.
        Returns True when a process-pool worker is stuck and the pool must be restarted.
        """
        now = time.monotonic()
        grace = max(2.0, 0.5 * self.timeout)  # start-up and scheduling of a loaded machine
        slots = max(1, self.workers)
        stuck = False
        for future, task in list(pending.items()):
            if now - start > self.timeout * math.ceil((task.position + 1) / slots) + grace:
                del pending[future]
                stuck |= not future.cancel()
                for r in task.rows:
                    self._record(X[r], keys[r], None, f"evaluation ran past {self.timeout:g} s")
        return stuck and isinstance(self._executor, ProcessPoolExecutor | executors.ProcessPool)

    def _replace_executor(self) -> None:
        if self._executor is None:
            return
        new = executors.replacement(self._executor)
        if new is not None:
            self._executor = new
            self._replacements.append(new)


def _needs_pickle(executor: Executor) -> bool:
    """Whether ``executor`` sends calls with plain pickle (Dask uses cloudpickle)."""
    return isinstance(executor, ProcessPoolExecutor | executors.ProcessPool) or (
        type(executor).__name__ == "MPIPoolExecutor"
    )
