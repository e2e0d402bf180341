"""Inviscid linear-vorticity panel method (the inviscid formulation of XFOIL, Drela 1989).

The contour carries a vortex sheet whose strength varies linearly between nodes; the stream
function at every node equals one unknown constant. A Kutta condition ``gamma_1 + gamma_N = 0``
closes the system. A finite trailing-edge gap gets a panel of its own carrying a constant source
and vortex, both set by the trailing-edge vorticity and the angle between the gap and the
trailing-edge bisector. For a sharp trailing edge (gap below 1e-4 chord) the stream-function
equation of the last node (a repeat of the first) is replaced by a smoothness condition: the
second differences of the sheet strength at the two trailing-edge nodes add up to zero, which with
the Kutta condition extrapolates the surface speed of both surfaces to one trailing-edge value.

Two unit solutions (freestream along x and along y) are solved with one factorization; any angle
of attack is their combination. Many geometries with the same node count go through NumPy's
batched solver as one call.

Surface speed equals the sheet strength; ``Cp = 1 - gamma**2`` for unit freestream, corrected for
the Mach number with the Karman-Tsien rule. Lift and moment integrate Cp (linear on each panel,
the trailing-edge gap included) over the contour; the moment is nose-up positive about a reference
point (the quarter chord by default).

Range of the model: the solution is that of attached, inviscid flow, with lift growing as
``2 pi sin(alpha)`` without end. Real sections stall at about 10 to 20 degrees (Reynolds numbers
1e5 to 1e7); beyond `ALPHA_RANGE` (25 degrees from the chord line) no conventional section has
attached flow left, and the inviscid CL (6.9 for NACA 2412 at 90 degrees) has nothing to do with
the real one (about 1, the normal force of a flat plate). `analyze` reports such angles with
``success`` False (`Status.NOT_CONVERGED`) and a message saying that the panel method does not
apply there; so it does where the Karman-Tsien rule breaks down (its denominator
``beta + M^2 / (2 (1 + beta)) Cp`` reaches zero: the local flow far supersonic). The numbers are
kept for inspection.
"""

from __future__ import annotations

import os
import threading
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any

import numpy as np
from threadpoolctl import ThreadpoolController

from aerolab.airfoil.geometry import Airfoil, leading_edges
from aerolab.errors import EvaluationError, InputError
from aerolab.results import Result, Status
from aerolab.serialize import to_jsonable

TWO_PI = 2.0 * np.pi
SHARP_TE = 1e-4  # gap / chord below which the trailing edge is treated as sharp
#: Least area a contour given to `analyze` must enclose, in chord^2 (a section 1e-4 of the chord
#: thick encloses about 7e-5): below, it is a line, whose panel solution is no flow about a body
#: (a cambered line of zero thickness gave CL = -3.8e6).
MIN_AREA = 5e-5
#: Largest angle of attack from the chord line, in degrees, at which the inviscid solution is
#: reported as within the model's range (see the module notes).
ALPHA_RANGE = 25.0
_controller = None


class _OneBlasThread:
    """A context that limits BLAS to one thread (the batched solve of small systems is faster on
    one thread per process than with BLAS threads competing for the cores). The BLAS libraries
    are looked up once; entering and leaving only sets their thread counts."""

    def __init__(self) -> None:
        self._libs = ThreadpoolController().select(user_api="blas").lib_controllers
        self._saved: list[int] = []

    def __enter__(self):
        self._saved = [lib.num_threads for lib in self._libs]
        for lib in self._libs:
            lib.set_num_threads(1)
        return self

    def __exit__(self, *exc):
        for lib, k in zip(self._libs, self._saved, strict=True):
            lib.set_num_threads(k)
        return False


def _one_blas_thread() -> _OneBlasThread:
    """The process's `_OneBlasThread` context (NumPy's BLAS is loaded by then)."""
    global _controller
    if _controller is None:
        _controller = _OneBlasThread()
    return _controller


@dataclass(frozen=True, eq=False)
class PanelResult(Result):
    """Inviscid solution of one airfoil at one or more angles of attack.

    A panel solution is one linear solve; a contour the solver cannot solve raises
    `aerolab.errors.EvaluationError`. ``status`` is `Status.SUCCESS` when every angle lies
    within the model's range (`in_range`, see the module notes), `Status.NOT_CONVERGED` when
    one does not, `Status.FAILED` when a number of the solution is not finite; ``message``
    says which angles and why.

    Attributes
    ----------
    name : str
        The airfoil's name.
    x, y : ndarray, shape (N,)
        Node coordinates.
    alpha_deg : float or ndarray, shape (m,)
        Angles of attack in degrees (a float when one angle was asked for).
    mach : float
        Freestream Mach number of the Karman-Tsien correction.
    cl, cm : float or ndarray, shape (m,)
        Lift coefficient and quarter-chord (or ``xref``) pitching-moment coefficient, nose up.
    cp : ndarray, shape (N,) or (m, N)
        Pressure coefficient at the nodes.
    gamma : ndarray, shape (N,) or (m, N)
        Sheet strength at the nodes (surface speed over freestream speed, incompressible; positive
        on the upper surface).
    converged : bool
        Always True: the inviscid solution is one linear solve.
    chord_angle_deg : float
        Nose-up angle to the x axis of the chord line (`chord_angle`: from the node of smallest
        x to the trailing-edge midpoint); the angle of attack from the chord line, which the
        model's range is about, is ``alpha_deg + chord_angle_deg``.
    """

    name: str
    x: np.ndarray
    y: np.ndarray
    alpha_deg: float | np.ndarray
    mach: float
    cl: float | np.ndarray
    cm: float | np.ndarray
    cp: np.ndarray
    gamma: np.ndarray
    converged: bool = True
    chord_angle_deg: float = 0.0

    @property
    def cd(self) -> float | None:
        """None: an inviscid solution has no drag."""
        return None

    @property
    def finite(self) -> bool | np.ndarray:
        """True (per angle) where CL, CM and every Cp are finite numbers."""
        cp = np.asarray(self.cp, dtype=float)
        ok = np.isfinite(self.cl) & np.isfinite(self.cm) & np.all(np.isfinite(cp), axis=-1)
        return bool(ok) if np.ndim(self.alpha_deg) == 0 else np.asarray(ok)

    @property
    def in_range(self) -> bool | np.ndarray:
        """True (per angle) where the angle from the chord line is at most `ALPHA_RANGE`
        degrees and the Karman-Tsien rule holds (see the module notes)."""
        ok = _angle_in_range(np.asarray(self.alpha_deg, dtype=float) + self.chord_angle_deg)
        ok = ok & _karman_tsien_holds(np.asarray(self.gamma, dtype=float), self.mach)
        return bool(ok) if np.ndim(self.alpha_deg) == 0 else np.asarray(ok)

    @property
    def status(self) -> Status:
        """`Status.SUCCESS`, `Status.NOT_CONVERGED` (an angle outside the model's range) or
        `Status.FAILED` (a number of the solution not finite)."""
        if not np.all(self.finite):
            return Status.FAILED
        return Status.SUCCESS if np.all(self.in_range) else Status.NOT_CONVERGED

    @property
    def success(self) -> bool:
        """Whether every angle solved within the model's range."""
        return self.status == Status.SUCCESS

    @property
    def message(self) -> str:
        if self.status == Status.SUCCESS:
            return "solved (inviscid panel method)"
        alphas = np.atleast_1d(np.asarray(self.alpha_deg, dtype=float))
        if self.status == Status.FAILED:
            bad = alphas[~np.atleast_1d(self.finite)]
            return f"the panel solution is not finite at alpha {_angles(bad)} deg"
        return range_message(
            alphas, alphas[~np.atleast_1d(self.in_range)], self.chord_angle_deg, self.mach
        )

    def to_dict(self) -> dict[str, Any]:
        """Plain values for JSON (``cd`` null: inviscid), with the contract's ``success``,
        ``status`` and ``message``."""
        return to_jsonable(
            {
                "name": self.name,
                "solver": "panel",
                "alpha_deg": self.alpha_deg,
                "mach": self.mach,
                "cl": self.cl,
                "cm": self.cm,
                "cd": None,
                "converged": self.converged,
                "x": self.x,
                "y": self.y,
                "cp": self.cp,
                "success": self.success,
                "status": self.status,
                "message": self.message,
            }
        )


def chord_angle(x: np.ndarray, y: np.ndarray) -> float:
    """Nose-up angle in degrees, to the x axis, of the line from the node of smallest x (the
    leading edge of the model's range) to the midpoint of the first and last nodes."""
    return float(chord_angles(x, y)[0])


def chord_angles(X: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """`chord_angle` of each contour of ``X, Y``, shape ``(g, N)`` (or ``(N,)``): ``(g,)``."""
    X, Y = np.atleast_2d(X), np.atleast_2d(Y)
    k = np.argmin(X, axis=1)
    rows = np.arange(X.shape[0])
    dx = 0.5 * (X[:, 0] + X[:, -1]) - X[rows, k]
    dy = 0.5 * (Y[:, 0] + Y[:, -1]) - Y[rows, k]
    return np.degrees(np.arctan2(-dy, dx))


def _angle_in_range(alpha_deg: np.ndarray) -> np.ndarray:
    """True where the angle, wrapped to [-180, 180), is at most `ALPHA_RANGE` from zero."""
    return np.abs((alpha_deg + 180.0) % 360.0 - 180.0) <= ALPHA_RANGE


def _karman_tsien_holds(gamma: np.ndarray, mach: float) -> np.ndarray:
    """True (per row of ``gamma``) where the Karman-Tsien denominator stays positive at every
    node: ``beta + M^2 / (2 (1 + beta)) (1 - gamma^2) > 0``."""
    if mach == 0:
        return np.ones(gamma.shape[:-1], dtype=bool)
    beta = np.sqrt(1.0 - mach * mach)
    bfac = 0.5 * mach * mach / (1.0 + beta)
    with np.errstate(invalid="ignore", over="ignore"):
        return np.all(beta + bfac * (1.0 - gamma * gamma) > 0, axis=-1)


def _angles(values: np.ndarray) -> str:
    return ", ".join(f"{v:g}" for v in values)


def range_message(
    alpha_deg: np.ndarray,
    outside: np.ndarray,
    chord_angle_deg: float = 0.0,
    mach: float = 0.0,
    model: str = "the inviscid panel method",
) -> str:
    """The message of a solution with angles ``outside`` the model's range (of ``alpha_deg``):
    which, and why ``model`` does not apply there."""
    outside = np.asarray(outside, dtype=float)
    wrapped = (outside + chord_angle_deg + 180.0) % 360.0 - 180.0
    beyond = outside[np.abs(wrapped) > ALPHA_RANGE]
    parts = []
    if beyond.size:
        tilt = (
            f" ({', '.join(f'{v:.3g}' for v in beyond + chord_angle_deg)} deg from the chord line)"
            if abs(chord_angle_deg) >= 0.5
            else ""
        )
        parts.append(
            f"alpha {_angles(beyond)} deg{tilt} is beyond +-{ALPHA_RANGE:g} deg from the "
            f"chord line, where {model} does not apply (no stall or separation in the "
            "model; real sections stall at 10 to 20 deg)"
        )
    compressible = np.setdiff1d(outside, beyond)
    if compressible.size:
        parts.append(
            f"at alpha {_angles(compressible)} deg the Karman-Tsien correction breaks down at "
            f"Mach {mach:g} (the local flow is far supersonic): {model} does not apply"
        )
    n, m = int(np.size(outside)), int(np.size(alpha_deg))
    head = "outside the model's range" if m == 1 else f"{n} of {m} angles outside the model's range"
    return f"{head}: " + "; ".join(parts)


_local = threading.local()


def _scratch(n: int) -> np.ndarray:
    """The assembly kernel's ``(10, n)`` scratch array, one per thread, reused between calls."""
    work = getattr(_local, "work", None)
    if work is None or work.shape[1] != n:
        work = _local.work = np.empty((10, n))
    return work


_kernels = None


def _compiled():
    """The compiled assembly kernels (`aerolab.airfoil.panel_kernels`), imported on first use."""
    global _kernels
    if _kernels is None:
        from aerolab.airfoil import panel_kernels

        _kernels = panel_kernels
    return _kernels


def _fill_system(at: np.ndarray, x: np.ndarray, y: np.ndarray, sharp: bool) -> None:
    """Write the transposed system matrix of one contour into ``at``, shape ``(N+1, N+1)``
    (`aerolab.airfoil.panel_kernels.system`): ``at[k, i]`` is the coefficient of unknown ``k``
    in equation ``i``, so that every panel's coefficients lie in one contiguous row."""
    coincident, shortest = _compiled().system(at, x, y, sharp, _scratch(x.size))
    if shortest <= 0.0:
        raise EvaluationError("panel solver: two consecutive nodes coincide")
    if coincident:
        raise EvaluationError("panel solver: two nodes of the contour coincide")


def _prepare(X, Y, chord) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    X = np.atleast_2d(np.asarray(X, dtype=float))
    Y = np.atleast_2d(np.asarray(Y, dtype=float))
    g, n = X.shape
    if n < 4:
        raise InputError(f"panel solver: at least 4 nodes needed, got {n}")
    if chord is None:
        chord = np.ptp(X, axis=1)
    chord = np.broadcast_to(np.asarray(chord, dtype=float), (g,))
    sharp = np.hypot(X[:, 0] - X[:, -1], Y[:, 0] - Y[:, -1]) < SHARP_TE * chord
    return X, Y, chord, sharp


def influence_matrix(X: np.ndarray, Y: np.ndarray, chord: np.ndarray | None = None) -> np.ndarray:
    """The ``(g, N+1, N+1)`` system matrices of ``g`` contours with ``N`` nodes each.

    Unknowns are the nodal sheet strengths and the stream-function constant times ``4 pi``.
    Rows 0..N-1 are the stream-function conditions at the nodes times ``4 pi`` (or, for a sharp
    trailing edge, row N-1 the smoothness condition), row N the Kutta condition. The matrices
    are returned as transposed views of C-ordered arrays (see `_fill_system`).
    """
    X, Y, _, sharp = _prepare(X, Y, chord)
    g, n = X.shape
    at = np.empty((g, n + 1, n + 1))
    for k in range(g):
        _fill_system(at[k], X[k], Y[k], bool(sharp[k]))
    return at.transpose(0, 2, 1)


def default_threads() -> int:
    """Threads a batched solve uses: ``$AEROLAB_NUM_THREADS``, else ``$OMP_NUM_THREADS`` (which
    the engine's worker processes set to 1), else the processors this process may run on."""
    for name in ("AEROLAB_NUM_THREADS", "OMP_NUM_THREADS"):
        value = os.environ.get(name, "").strip()
        if value.isdigit() and int(value) > 0:
            return int(value)
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


MIN_PER_THREAD = 4  # geometries per thread below which a batch is not split
#: Bytes of system matrices one batched solve assembles at a time; a larger batch is solved in
#: parts of this size (1,200 contours of 160 panels, 8 of 2,000), with the same answers.
MAX_BATCH_BYTES = 256 * 1024 * 1024
_pools: dict[tuple[int, int], ThreadPoolExecutor] = {}


def _thread_pool(k: int) -> ThreadPoolExecutor:
    """This process's pool of ``k`` solver threads, started on first use (keyed by process id:
    a child forked from a process with a pool does not inherit its threads)."""
    key = (os.getpid(), k)
    if key not in _pools:
        _pools[key] = ThreadPoolExecutor(k, thread_name_prefix="aerolab-panel")
    return _pools[key]


def _solve_part(X, Y, sharp, B, at, part: slice) -> np.ndarray:
    """Assemble and solve the contours ``part`` of a batch (one thread's share)."""
    for k in range(part.start, part.stop):
        _fill_system(at[k], X[k], Y[k], bool(sharp[k]))
    return np.linalg.solve(at[part].transpose(0, 2, 1), B[part])


def unit_solutions(
    X: np.ndarray,
    Y: np.ndarray,
    chord: np.ndarray | None = None,
    threads: int | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Sheet strengths of the unit freestreams along x and along y, each ``(g, N)``.

    A batch of at least ``2 * MIN_PER_THREAD`` contours is split over ``threads`` threads
    (default `default_threads`), each assembling and factorizing its share (the compiled
    assembly and LAPACK both run without the interpreter lock); the results do not depend on it.
    A batch whose matrices take more than `MAX_BATCH_BYTES` is solved in parts.
    """
    X, Y, chord, sharp = _prepare(X, Y, chord)
    g, n = X.shape
    step = max(1, MAX_BATCH_BYTES // (8 * (n + 1) ** 2))
    if g > step:
        parts = [
            unit_solutions(X[i : i + step], Y[i : i + step], chord[i : i + step], threads)
            for i in range(0, g, step)
        ]
        return np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])
    # right-hand side: minus 4 pi times the freestream's stream function (y cos a - x sin a)
    B = np.zeros((g, n + 1, 2))
    np.multiply(Y, -2.0 * TWO_PI, out=B[:, :n, 0])
    np.multiply(X, 2.0 * TWO_PI, out=B[:, :n, 1])
    B[sharp, n - 1, :] = 0.0
    at = np.empty((g, n + 1, n + 1))
    k = max(1, min(default_threads() if threads is None else int(threads), g // MIN_PER_THREAD))
    bounds = np.linspace(0, g, k + 1).round().astype(int)
    parts = [slice(int(a), int(b)) for a, b in zip(bounds[:-1], bounds[1:], strict=True)]
    try:
        with _one_blas_thread():  # LAPACK on small systems: BLAS threads only slow it down
            if k == 1:
                sol = _solve_part(X, Y, sharp, B, at, parts[0])
            else:
                pool = _thread_pool(k)
                futures = [pool.submit(_solve_part, X, Y, sharp, B, at, p) for p in parts]
                sol = np.concatenate([f.result() for f in futures])
    except np.linalg.LinAlgError:
        raise EvaluationError("panel solver: singular system (degenerate contour?)") from None
    return sol[:, :n, 0], sol[:, :n, 1]


def karman_tsien(cp: np.ndarray, mach: float) -> np.ndarray:
    """Karman-Tsien compressible pressure coefficient from the incompressible one."""
    if mach == 0:
        return cp
    if not 0 <= mach < 1:
        raise InputError(f"Mach number must be in [0, 1) for the panel solver, got {mach}")
    beta = np.sqrt(1.0 - mach * mach)
    bfac = 0.5 * mach * mach / (1.0 + beta)
    return cp / (beta + bfac * cp)


def _next(a: np.ndarray) -> np.ndarray:
    """``a`` shifted by one node along its last axis, cyclically (``np.roll(a, -1, -1)``)."""
    out = np.empty_like(a)
    out[..., :-1] = a[..., 1:]
    out[..., -1] = a[..., 0]
    return out


def loads(
    X: np.ndarray,
    Y: np.ndarray,
    cp: np.ndarray,
    alpha: np.ndarray,
    chord: np.ndarray | float = 1.0,
    xref: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Lift and pitching-moment coefficients from nodal Cp, linear on each panel.

    Parameters
    ----------
    X, Y : ndarray, shape (g, N)
    cp : ndarray, shape (g, m, N)
    alpha : ndarray, shape (m,), radians
    chord : float or ndarray (g,)
    xref : ndarray, shape (g, 2), optional
        Moment reference point; default (0.25, 0).

    Returns
    -------
    cl, cm : ndarray, shape (g, m)
    """
    g = X.shape[0]
    chord = np.broadcast_to(np.asarray(chord, dtype=float), (g,))[:, None]
    if xref is None:
        xref = np.tile([0.25, 0.0], (g, 1))
    xref = np.asarray(xref, dtype=float).reshape(g, 2)
    Xn, Yn = _next(X), _next(Y)  # node k+1, node 0 after node N-1 (the trailing-edge gap)
    dx, dy = (Xn - X)[:, None, :], (Yn - Y)[:, None, :]
    mx = (0.5 * (X + Xn) - xref[:, :1])[:, None, :]
    my = (0.5 * (Y + Yn) - xref[:, 1:])[:, None, :]
    ca, sa = np.cos(alpha)[None, :, None], np.sin(alpha)[None, :, None]
    cpn = _next(cp)
    avg = 0.5 * (cp + cpn)
    dcp = cpn - cp
    cl = np.sum(avg * (dx * ca + dy * sa), axis=2) / chord
    cm = -np.sum(avg * (mx * dx + my * dy) + dcp * (dx * dx + dy * dy) / 12.0, axis=2) / chord**2
    return cl, cm


def solve_arrays(
    X: np.ndarray,
    Y: np.ndarray,
    alpha_deg: float | Sequence[float] | np.ndarray,
    mach: float = 0.0,
    chord: np.ndarray | float | None = None,
    xref: np.ndarray | None = None,
    threads: int | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Batched solve on raw coordinate arrays.

    Parameters
    ----------
    X, Y : ndarray, shape (g, N) or (N,)
        Node coordinates of ``g`` contours with the same node count, Selig order.
    alpha_deg : float or array_like (m,)
    mach : float
    chord : float or ndarray (g,), optional
        Reference length of the coefficients; default the x extent of each contour.
    xref : ndarray (g, 2), optional
        Moment reference; default (0.25, 0).
    threads : int, optional
        Threads of a large batch (see `unit_solutions`); default `default_threads`.

    Returns
    -------
    cl, cm : ndarray (g, m)
    cp, gamma : ndarray (g, m, N)
    """
    X = np.atleast_2d(np.asarray(X, dtype=float))
    Y = np.atleast_2d(np.asarray(Y, dtype=float))
    if X.shape != Y.shape:
        raise InputError(f"X and Y shapes differ: {X.shape} and {Y.shape}")
    if chord is None:
        chord = np.ptp(X, axis=1)
    chord = np.broadcast_to(np.asarray(chord, dtype=float), (X.shape[0],))
    alpha = np.radians(np.atleast_1d(np.asarray(alpha_deg, dtype=float)))
    g0, g90 = unit_solutions(X, Y, chord, threads)
    ca, sa = np.cos(alpha)[None, :, None], np.sin(alpha)[None, :, None]
    gamma = ca * g0[:, None, :] + sa * g90[:, None, :]
    cp = karman_tsien(1.0 - gamma * gamma, float(mach))
    cl, cm = loads(X, Y, cp, alpha, chord, xref)
    return cl, cm, cp, gamma


def analyze(
    airfoils: Airfoil | Sequence[Airfoil],
    alpha_deg: float | Sequence[float] | np.ndarray,
    mach: float = 0.0,
) -> PanelResult | tuple[PanelResult, ...]:
    """Solve the inviscid flow about one or many airfoils at one or many angles.

    Parameters
    ----------
    airfoils : Airfoil or sequence of Airfoil
        Solved on their own nodes (call `Airfoil.repanel` first for a fresh paneling). Airfoils
        with the same number of nodes are solved as one batched linear-algebra call, their
        leading edges (for the chord and the quarter-chord point) found in one batched search
        (`aerolab.airfoil.geometry.leading_edges`, kept on each airfoil).
    alpha_deg : float or array_like
        Angle(s) of attack in degrees, relative to the x axis of the coordinates.
    mach : float
        Freestream Mach number for the Karman-Tsien correction (0 <= M < 1).

    Returns
    -------
    PanelResult or tuple of PanelResult
        One result for one airfoil, a tuple in input order for a sequence. Coefficients are per
        unit chord (leading edge to trailing-edge midpoint), the moment about the quarter chord.
        An angle outside the model's range is flagged in the result (see the module notes).

    Raises
    ------
    InputError
        No airfoils, a Mach number outside [0, 1), an angle that is not finite, or a contour
        that encloses less than `MIN_AREA` chord^2 (no thickness).
    EvaluationError
        A contour the solver cannot solve (two consecutive nodes at the same point, a singular
        system).
    """
    single = isinstance(airfoils, Airfoil)
    foils: list[Airfoil] = [airfoils] if single else list(airfoils)
    if not foils:
        raise InputError("analyze: no airfoils given")
    for a in foils:
        if not isinstance(a, Airfoil):
            raise InputError(f"analyze: expected Airfoil objects, got {type(a).__name__}")
    karman_tsien(np.zeros(1), float(mach))  # validates the Mach number
    scalar = np.ndim(alpha_deg) == 0
    alphas = np.atleast_1d(np.asarray(alpha_deg, dtype=float))
    if not np.all(np.isfinite(alphas)):
        raise InputError("analyze: angles of attack must be finite")
    out: list[PanelResult | None] = [None] * len(foils)
    groups: dict[int, list[int]] = {}
    for k, a in enumerate(foils):
        groups.setdefault(a.n_points, []).append(k)
    for ks in groups.values():
        X = np.stack([foils[k].x for k in ks])
        Y = np.stack([foils[k].y for k in ks])
        step = np.hypot(np.diff(X, axis=1), np.diff(Y, axis=1))
        if not np.all(step > 0):
            raise EvaluationError("panel solver: two consecutive nodes coincide")
        # the leading edges of the whole group in one batched search (kept on each airfoil)
        le = leading_edges([foils[k] for k in ks])
        te = 0.5 * np.column_stack([X[:, 0] + X[:, -1], Y[:, 0] + Y[:, -1]])
        chord = np.hypot(*(te - le).T)
        area = 0.5 * np.abs(np.sum(X * _next(Y) - _next(X) * Y, axis=1))  # shoelace
        thin = np.flatnonzero(~(area >= MIN_AREA * chord * chord))
        if thin.size:
            row = int(thin[0])
            a, c = foils[ks[row]], chord[row]
            raise InputError(
                f"analyze: airfoil {a.name!r} encloses an area of {area[row] / c**2:.2g} "
                f"chord^2 (at least {MIN_AREA:g} needed): it has no thickness, and the sheets "
                "of its two surfaces would fall on each other"
            )
        xref = le + 0.25 * (te - le)
        incidence = chord_angles(X, Y)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            cl, cm, cp, gam = solve_arrays(X, Y, alphas, mach, chord, xref)
        for row, k in enumerate(ks):
            a = foils[k]
            pick = (lambda v: float(v[0])) if scalar else (lambda v: v.copy())
            out[k] = PanelResult(
                name=a.name,
                x=np.array(a.x),
                y=np.array(a.y),
                alpha_deg=float(alphas[0]) if scalar else alphas.copy(),
                mach=float(mach),
                cl=pick(cl[row]),
                cm=pick(cm[row]),
                cp=cp[row, 0].copy() if scalar else cp[row].copy(),
                gamma=gam[row, 0].copy() if scalar else gam[row].copy(),
                chord_angle_deg=float(incidence[row]),
            )
    results = tuple(r for r in out if r is not None)
    return results[0] if single else results
