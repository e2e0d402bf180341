"""`Airfoil`: an immutable airfoil contour and the operations that return new contours.

Coordinates run in Selig order: from the trailing edge over the upper surface to the leading edge
and back along the lower surface (counter-clockwise). Lengths are in chord units when the shape is
normalized, otherwise in whatever unit the coordinates carry (SI metres by convention).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.linalg import lapack
from scipy.optimize import minimize_scalar

from aerolab.errors import InputError


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.flags.writeable = False
    return a


def signed_area(x: np.ndarray, y: np.ndarray) -> float:
    """Shoelace area of the closed polygon (x, y); positive for a counter-clockwise contour."""
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


#: Candidate segment pairs the intersection sweep tests at a time (memory: a few arrays of
#: this many numbers, some 50 MB).
_SWEEP_CHUNK = 1 << 20


def self_intersections(x: np.ndarray, y: np.ndarray) -> list[tuple[int, int]]:
    """Pairs (i, j) of non-adjacent segments of the open polyline (x, y) that cross each other.

    Segment k joins point k and point k + 1. The closing trailing-edge segment is not included.
    Two segments cross when the ends of each lie strictly on opposite sides of the other's line
    (segments that only touch do not count). The pairs come sorted, ``i < j``.

    Notes
    -----
    A sweep over x: the segments sorted by their smallest x, each is tested only against those
    whose x extent overlaps its own (two crossing segments share a point, so their x extents
    overlap), in chunks of `_SWEEP_CHUNK` pairs. Time ``O(n log n + k)`` and memory ``O(n)``
    for ``k`` overlapping pairs; for a contour whose surfaces each run one way in x, as the
    coordinate-file reader requires, ``k`` is ``O(n)``.
    """
    p = np.column_stack([np.asarray(x, dtype=float), np.asarray(y, dtype=float)])
    a, b = p[:-1], p[1:]
    m = len(a)
    if m < 3:
        return []
    d = b - a
    lo = np.minimum(a[:, 0], b[:, 0])
    hi = np.maximum(a[:, 0], b[:, 0])
    order = np.argsort(lo, kind="stable")
    # sorted position k is tested against positions k + 1 .. end[k] - 1 (x extents overlap)
    end = np.searchsorted(lo[order], hi[order], side="right")
    counts = np.maximum(end - np.arange(m) - 1, 0)

    def orient(i: np.ndarray, q: np.ndarray) -> np.ndarray:
        """Which side of segment i's line the points q lie on (the sign of a cross product)."""
        return d[i, 0] * (q[:, 1] - a[i, 1]) - d[i, 1] * (q[:, 0] - a[i, 0])

    found: list[np.ndarray] = []
    starts = np.concatenate([[0], np.cumsum(counts)])
    k0 = 0
    while k0 < m:
        # as many sorted positions as give at most _SWEEP_CHUNK pairs (at least one)
        k1 = int(np.searchsorted(starts, starts[k0] + _SWEEP_CHUNK, side="right")) - 1
        k1 = min(max(k1, k0 + 1), m)
        c = counts[k0:k1]
        total = int(c.sum())
        if total:
            rep = np.repeat(np.arange(k0, k1), c)
            offset = np.arange(total) - np.repeat(np.cumsum(c) - c, c)
            i, j = order[rep], order[rep + 1 + offset]
            hit = (orient(i, a[j]) * orient(i, b[j]) < 0) & (orient(j, a[i]) * orient(j, b[i]) < 0)
            if hit.any():
                found.append(np.sort(np.column_stack([i[hit], j[hit]]), axis=1))
        k0 = k1
    if not found:
        return []
    pairs = np.concatenate(found)
    pairs = pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]
    return [(int(i), int(j)) for i, j in pairs if j - i >= 2 and not (i == 0 and j == m - 1)]


def _cubic(spline: CubicSpline, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Value, first and second derivative of a cubic spline at one point, from its piece's
    coefficients (a scalar call of the spline object costs several times as much)."""
    knots = spline.x
    k = min(max(int(np.searchsorted(knots, t)) - 1, 0), knots.size - 2)
    d = t - float(knots[k])
    c0, c1, c2, c3 = spline.c[:, k]
    return (
        ((c0 * d + c1) * d + c2) * d + c3,
        (3.0 * c0 * d + 2.0 * c1) * d + c2,
        6.0 * c0 * d + 2.0 * c1,
    )


#: Newton's iterations in the leading-edge search, and its step tolerance in perimeters.
_LE_ITERATIONS = 30
_LE_TOL = 1e-13


def _le_search(s: np.ndarray, contour: CubicSpline, x: np.ndarray, y: np.ndarray) -> float:
    """Arc length of the contour spline's point farthest from the trailing-edge midpoint.

    Newton on ``d/ds |P(s) - TE|^2 / 2 = (P - TE) . P' = 0`` from the farthest node, kept within
    two nodes of it; a bounded scalar search over that bracket where Newton meets a point that is
    no maximum of the distance or does not converge.
    """
    te = 0.5 * np.array([x[0] + x[-1], y[0] + y[-1]])
    i = int(np.argmax(np.hypot(x - te[0], y - te[1])))
    lo, hi = s[max(i - 2, 0)], s[min(i + 2, len(s) - 1)]
    t = float(s[i])
    for _ in range(_LE_ITERATIONS):
        p, p1, p2 = _cubic(contour, t)
        r = p - te
        g = float(r @ p1)
        h = float(p1 @ p1 + r @ p2)
        if not h < 0:  # not a maximum of the distance: use the bracketing search
            break
        step = -g / h
        t = min(max(t + step, lo), hi)
        if abs(step) <= _LE_TOL * s[-1]:
            return t
    res = minimize_scalar(
        lambda t: -float(np.hypot(*(contour(t) - te))),
        bounds=(lo, hi),
        method="bounded",
        options={"xatol": 1e-12 * max(s[-1], 1e-300)},
    )
    return float(res.x)


def spline_coefficients(S: np.ndarray, V: np.ndarray) -> np.ndarray:
    """Piece coefficients of many not-a-knot cubic splines through points ``V`` at knots ``S``.

    Parameters
    ----------
    S : ndarray, shape (g, n)
        Knots of each spline, strictly increasing along each row, ``n >= 4``.
    V : ndarray, shape (d, g, n)
        Values at the knots (``d`` coordinates of ``g`` splines).

    Returns
    -------
    ndarray, shape (4, d, g, n - 1)
        On piece ``k`` (knots ``k`` to ``k + 1``), ``v(s) = ((c0 t + c1) t + c2) t + c3`` with
        ``t = s - S[k]``: SciPy's `CubicSpline` (``bc_type="not-a-knot"``) on each row.

    Notes
    -----
    The knot slopes of every spline solve one tridiagonal system; the ``g`` systems go into one
    of ``g n`` rows without coupling between them, solved in one LAPACK ``gtsv`` call (the
    routine SciPy's own solve of one spline calls): each block's rows, elimination and pivots
    are those of the single spline, so the coefficients agree with `CubicSpline`'s to the last
    bits.
    """
    S = np.asarray(S, dtype=float)
    V = np.asarray(V, dtype=float)
    dim, g, n = V.shape
    dx = np.diff(S, axis=1)
    slope = np.diff(V, axis=2) / dx
    d0 = (S[:, 2] - S[:, 0])[:, None]
    d1 = (S[:, -1] - S[:, -3])[:, None]
    diag = np.empty((g, n))
    diag[:, 0] = dx[:, 1]
    diag[:, 1:-1] = 2 * (dx[:, :-1] + dx[:, 1:])
    diag[:, -1] = dx[:, -2]
    upper = np.zeros((g, n))  # the last of each row would couple to the next spline: none
    upper[:, :1] = d0
    upper[:, 1:-1] = dx[:, :-1]
    lower = np.zeros((g, n))
    lower[:, :-2] = dx[:, 1:]
    lower[:, -2:-1] = d1
    b = np.empty((dim, g, n))
    b[..., 1:-1] = 3 * (dx[:, 1:] * slope[..., :-1] + dx[:, :-1] * slope[..., 1:])
    b[..., :1] = (
        (dx[:, :1] + 2 * d0) * dx[:, 1:2] * slope[..., :1] + dx[:, :1] ** 2 * slope[..., 1:2]
    ) / d0
    b[..., -1:] = (
        dx[:, -1:] ** 2 * slope[..., -2:-1] + (2 * d1 + dx[:, -1:]) * dx[:, -2:-1] * slope[..., -1:]
    ) / d1
    # b.reshape(dim, -1).T: the right-hand sides as the columns of a Fortran-ordered array
    *_, sol, info = lapack.dgtsv(
        lower.ravel()[:-1], diag.ravel(), upper.ravel()[:-1], b.reshape(dim, -1).T, 1, 1, 1, 1
    )
    if info != 0:
        raise np.linalg.LinAlgError("spline slopes: singular system")
    m = sol.T.reshape(dim, g, n)
    t = (m[..., :-1] + m[..., 1:] - 2 * slope) / dx
    return np.stack([t / dx, (slope - m[..., :-1]) / dx - t, m[..., :-1], V[..., :-1]])


def leading_edge_arrays(X: np.ndarray, Y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Leading edges of ``g`` contours with the same node count, all at once.

    Parameters
    ----------
    X, Y : ndarray, shape (g, n)
        Contours in Selig order, ``n >= 4``, no two consecutive nodes at the same point.

    Returns
    -------
    arc : ndarray, shape (g,)
        Arc-length position of each leading edge on its contour spline (`Airfoil.le_arc`).
    point : ndarray, shape (g, 2)
        The leading-edge points (`Airfoil.le_point`).

    Raises
    ------
    InputError
        Two consecutive nodes of a contour at the same point.

    Notes
    -----
    The search of `Airfoil.le_arc` (Newton from the node farthest from the trailing-edge
    midpoint, within two nodes of it) on arrays: the splines' coefficients in one batched solve
    (`spline_coefficients`), then each Newton step on every contour not yet converged at once.
    A contour on which Newton would stop (a point that is no maximum of the distance, or no
    convergence) gets the per-contour search, bracketing fallback included. The answers equal
    `Airfoil.le_arc` and `Airfoil.le_point` to rounding (tests: 1e-12).
    """
    V = np.stack([np.atleast_2d(X), np.atleast_2d(Y)]).astype(float, copy=False)
    _, g, n = V.shape
    S = np.zeros((g, n))
    np.cumsum(np.hypot(*np.diff(V, axis=2)), axis=1, out=S[:, 1:])
    if np.any(S[:, 1:] <= S[:, :-1]):
        raise InputError("leading edge: two consecutive nodes of a contour coincide")
    C = spline_coefficients(S, V)
    te = 0.5 * (V[..., 0] + V[..., -1])  # (2, g)
    rows = np.arange(g)
    i = np.argmax(np.hypot(*(V - te[..., None])), axis=1)
    lo, hi = S[rows, np.maximum(i - 2, 0)], S[rows, np.minimum(i + 2, n - 1)]
    tol = _LE_TOL * S[:, -1]
    t = S[rows, i]
    arc = np.full(g, np.nan)
    active = rows

    def piece(idx: np.ndarray, at: np.ndarray):
        """Coefficients ``(4, 2, m)`` of the pieces holding ``at`` (as `_cubic`), and the
        offsets ``at`` minus their first knots."""
        k = np.minimum(np.maximum(np.count_nonzero(S[idx] < at[:, None], axis=1) - 1, 0), n - 2)
        return C[:, :, idx, k], at - S[idx, k]

    for _ in range(_LE_ITERATIONS):
        if active.size == 0:
            break
        ta = t[active]
        (c0, c1, c2, c3), d = piece(active, ta)
        r = ((c0 * d + c1) * d + c2) * d + c3 - te[:, active]
        p1 = (3.0 * c0 * d + 2.0 * c1) * d + c2
        p2 = 6.0 * c0 * d + 2.0 * c1
        grad = r[0] * p1[0] + r[1] * p1[1]
        h = p1[0] * p1[0] + p1[1] * p1[1] + (r[0] * p2[0] + r[1] * p2[1])
        newton = h < 0  # elsewhere: not a maximum of the distance, the per-contour search
        step = -grad / np.where(newton, h, -1.0)
        ta = np.minimum(np.maximum(ta + step, lo[active]), hi[active])
        t[active] = ta
        done = newton & (np.abs(step) <= tol[active])
        arc[active[done]] = ta[done]
        active = active[newton & ~done]
    point = np.full((g, 2), np.nan)
    found = np.flatnonzero(np.isfinite(arc))
    (c0, c1, c2, c3), d = piece(found, arc[found])
    point[found] = (((c0 * d + c1) * d + c2) * d + c3).T
    for row in np.flatnonzero(~np.isfinite(arc)):  # the per-contour search, as Airfoil.le_arc
        contour = CubicSpline(S[row], V[:, row].T)
        arc[row] = _le_search(S[row], contour, V[0, row], V[1, row])
        point[row] = contour(arc[row])
    return arc, point


#: Contour nodes `leading_edges` searches in one batch (the spline coefficients of a batch take
#: 64 bytes a node: 32 MiB; 3,200 contours of 160 panels).
LE_BATCH_NODES = 1 << 19


def leading_edges(airfoils: Sequence[Airfoil]) -> np.ndarray:
    """The leading-edge points of many airfoils, shape ``(g, 2)``, found in batches.

    Airfoils with the same node count whose leading edge is not known yet go through
    `leading_edge_arrays` together, in batches of at most `LE_BATCH_NODES` nodes; each keeps
    what was found (its `Airfoil.le_arc` and `Airfoil.le_point` then cost nothing). An airfoil
    whose leading edge is known keeps it. The points equal `Airfoil.le_point` to rounding.

    Raises
    ------
    InputError
        An airfoil with two consecutive nodes at the same point (no contour spline).
    """
    foils = list(airfoils)
    out = np.empty((len(foils), 2))
    groups: dict[int, list[int]] = {}
    for k, a in enumerate(foils):
        if "_le_point" in a.__dict__ or np.isfinite(a._le):  # known: never searched again
            out[k] = a.le_point
        else:
            groups.setdefault(a.n_points, []).append(k)
    chunks = [
        ks[i : i + max(1, LE_BATCH_NODES // n)]
        for n, ks in groups.items()
        for i in range(0, len(ks), max(1, LE_BATCH_NODES // n))
    ]
    for ks in chunks:
        X = np.stack([foils[k].x for k in ks])
        Y = np.stack([foils[k].y for k in ks])
        try:
            arc, point = leading_edge_arrays(X, Y)
        except InputError:
            bad = next(k for k in ks if np.any(np.diff(foils[k].arc_length) <= 0))
            raise InputError(
                f"airfoil {foils[bad].name!r}: two consecutive nodes coincide (no contour spline)"
            ) from None
        out[ks] = point
        for k, s_le, p in zip(ks, arc, point, strict=True):
            object.__setattr__(foils[k], "_le", float(s_le))
            object.__setattr__(foils[k], "_le_point", _readonly(p))
    return out


@dataclass(frozen=True, eq=False)
class Airfoil:
    """An airfoil contour in Selig order (TE, upper surface, LE, lower surface, TE).

    Parameters
    ----------
    x, y : array_like
        Coordinates, shape ``(n,)``, at least 10 points.
    name : str
        A label (written as the first line of a coordinate file).

    Notes
    -----
    The object never changes; every operation (`repanel`, `normalize`, `set_te_gap`, ...) returns a
    new `Airfoil`. The arrays are read-only.
    """

    x: np.ndarray
    y: np.ndarray
    name: str = "airfoil"
    _le: float = field(default=np.nan, repr=False)

    def __post_init__(self) -> None:
        x, y = _readonly(self.x).ravel(), _readonly(self.y).ravel()
        if x.shape != y.shape:
            raise InputError(f"airfoil {self.name!r}: x has {x.size} points, y has {y.size}")
        if x.size < 10:
            raise InputError(f"airfoil {self.name!r}: needs at least 10 points, got {x.size}")
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
            raise InputError(f"airfoil {self.name!r}: coordinates contain NaN or inf")
        x.flags.writeable = False
        y.flags.writeable = False
        object.__setattr__(self, "x", x)
        object.__setattr__(self, "y", y)

    # ----------------------------------------------------------------- construction
    @classmethod
    def from_file(cls, path: str | Path) -> Airfoil:
        """Read a Selig or Lednicer ``.dat`` file (see `aerolab.airfoil.files.read`)."""
        from aerolab.airfoil.files import read

        return read(path)

    def to_file(self, path: str | Path, fmt: str = "selig") -> Path:
        """Write the coordinates as a Selig (default) or Lednicer file; returns the path."""
        from aerolab.airfoil.files import write

        return write(self, path, fmt)

    @classmethod
    def naca(cls, code: str, n_panels: int = 160, closed_te: bool = False) -> Airfoil:
        """A NACA 4- or 5-digit section (see `aerolab.airfoil.naca.naca`)."""
        from aerolab.airfoil.naca import naca

        return naca(code, n_panels=n_panels, closed_te=closed_te)

    # ----------------------------------------------------------------- properties
    @property
    def n_points(self) -> int:
        """Number of contour points (nodes)."""
        return int(self.x.size)

    @property
    def n_panels(self) -> int:
        """Number of surface panels, ``n_points - 1`` (the trailing-edge gap not counted)."""
        return self.n_points - 1

    @property
    def points(self) -> np.ndarray:
        """Coordinates as an ``(n, 2)`` array."""
        return np.column_stack([self.x, self.y])

    @property
    def te_point(self) -> np.ndarray:
        """Midpoint of the trailing edge (first and last points)."""
        return 0.5 * np.array([self.x[0] + self.x[-1], self.y[0] + self.y[-1]])

    @property
    def te_gap(self) -> float:
        """Distance between the first and last points."""
        return float(np.hypot(self.x[0] - self.x[-1], self.y[0] - self.y[-1]))

    @property
    def arc_length(self) -> np.ndarray:
        """Cumulative arc length along the contour, starting at 0 at the first point."""
        return np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(self.x), np.diff(self.y)))])

    def _spline(self) -> tuple[np.ndarray, CubicSpline]:
        """Arc length and the contour spline ``s -> (x, y)`` (one spline of both coordinates)."""
        cached = self.__dict__.get("_splines")
        if cached is None:
            s = self.arc_length
            cached = (s, CubicSpline(s, np.column_stack([self.x, self.y])))
            object.__setattr__(self, "_splines", cached)  # the shape never changes
        return cached

    @property
    def le_arc(self) -> float:
        """Arc-length position of the leading edge on the contour spline.

        The leading edge is the spline point farthest from the trailing-edge midpoint (where the
        contour tangent is perpendicular to the chord line, as XFOIL's LEFIND). `leading_edges`
        finds it for many airfoils at once (the same point to rounding) and keeps it on each.
        """
        if np.isfinite(self._le):
            return self._le
        s, contour = self._spline()
        le = _le_search(s, contour, self.x, self.y)
        object.__setattr__(self, "_le", le)
        return le

    @property
    def le_point(self) -> np.ndarray:
        """Leading-edge point on the contour spline."""
        cached = self.__dict__.get("_le_point")
        if cached is None:
            _, contour = self._spline()
            cached = _readonly(contour(self.le_arc))
            object.__setattr__(self, "_le_point", cached)  # the shape never changes
        return cached

    @property
    def le_index(self) -> int:
        """Index of the contour point nearest the leading edge."""
        le = self.le_point
        return int(np.argmin(np.hypot(self.x - le[0], self.y - le[1])))

    @property
    def chord(self) -> float:
        """Distance from the leading edge to the trailing-edge midpoint."""
        return float(np.hypot(*(self.te_point - self.le_point)))

    def upper(self) -> tuple[np.ndarray, np.ndarray]:
        """Upper-surface points from the leading edge to the trailing edge."""
        i = self.le_index
        return self.x[i::-1].copy(), self.y[i::-1].copy()

    def lower(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower-surface points from the leading edge to the trailing edge."""
        i = self.le_index
        return self.x[i:].copy(), self.y[i:].copy()

    def thickness(self, x: np.ndarray | float) -> np.ndarray:
        """Upper minus lower surface ``y`` at stations ``x`` (linear interpolation)."""
        xu, yu = self.upper()
        xl, yl = self.lower()
        return np.interp(x, xu, yu) - np.interp(x, xl, yl)

    def camber(self, x: np.ndarray | float) -> np.ndarray:
        """Mean of upper and lower surface ``y`` at stations ``x`` (linear interpolation)."""
        xu, yu = self.upper()
        xl, yl = self.lower()
        return 0.5 * (np.interp(x, xu, yu) + np.interp(x, xl, yl))

    @property
    def max_thickness(self) -> float:
        """Largest thickness over 400 stations between leading and trailing edge."""
        xs = np.linspace(self.x.min(), self.x.max(), 401)
        return float(np.max(self.thickness(xs)))

    # ----------------------------------------------------------------- new shapes
    def with_name(self, name: str) -> Airfoil:
        """The same shape under another name."""
        return Airfoil(self.x, self.y, name)

    def repanel(self, n_panels: int = 160, spacing: str = "cosine") -> Airfoil:
        """New nodes on the contour spline: ``n_panels`` panels, half on each surface.

        Parameters
        ----------
        n_panels : int
            Number of panels (nodes minus one); rounded up to an even number, at least 10.
        spacing : {"cosine", "uniform"}
            "cosine": on each surface, cosine spacing (clustered at both edges) in a stretched arc
            length whose density grows with the contour curvature, ``ds* = (1 + (kappa S)^0.7) ds``
            with ``S`` the perimeter, so that the leading edge gets nodes in proportion to its
            curvature. "uniform": equal steps in arc length.

        Returns
        -------
        Airfoil
        """
        if spacing not in ("cosine", "uniform"):
            raise InputError(f"unknown spacing {spacing!r}; choose 'cosine' or 'uniform'")
        n = max(int(n_panels), 10)
        n += n % 2
        half = n // 2
        s, contour = self._spline()
        sle = self.le_arc
        t = np.linspace(0.0, 1.0, half + 1)
        if spacing == "uniform":
            snew = np.concatenate([sle * t, sle + (s[-1] - sle) * t[1:]])
            return Airfoil(*contour(snew).T, self.name)
        t = 0.5 * (1.0 - np.cos(np.pi * t))
        # stretched arc length from the curvature on a fine sampling that includes the LE point
        fine = np.unique(np.concatenate([np.linspace(0.0, s[-1], 4001), [sle]]))
        (d1x, d1y), (d2x, d2y) = contour(fine, 1).T, contour(fine, 2).T
        kappa = np.abs(d1x * d2y - d1y * d2x) / np.maximum(np.hypot(d1x, d1y) ** 3, 1e-300)
        kappa = np.convolve(np.pad(kappa, 2, mode="edge"), np.ones(5) / 5, mode="valid")
        # the spline's free ends can show spurious curvature: cap by the contour's interior
        inner = (fine > 0.05 * s[-1]) & (fine < 0.95 * s[-1])
        kappa = np.minimum(kappa, kappa[inner].max())
        ends = (fine < 0.02 * s[-1]) | (fine > 0.98 * s[-1])
        kappa[ends] = np.minimum(kappa[ends], np.median(kappa))
        w = 1.0 + (kappa * s[-1]) ** 0.7
        stretched = np.concatenate([[0.0], np.cumsum(0.5 * (w[1:] + w[:-1]) * np.diff(fine))])
        k_le = int(np.searchsorted(fine, sle))
        s_le, s_end = stretched[k_le], stretched[-1]
        target = np.concatenate([s_le * t, s_le + (s_end - s_le) * t[1:]])
        snew = np.interp(target, stretched, fine)
        snew[half] = sle
        return Airfoil(*contour(snew).T, self.name)

    def normalize(self) -> Airfoil:
        """Leading edge at the origin, trailing-edge midpoint at (1, 0)."""
        le = self.le_point
        te = self.te_point
        c = te - le
        chord = float(np.hypot(*c))
        ca, sa = c / chord
        dx, dy = self.x - le[0], self.y - le[1]
        xn = (dx * ca + dy * sa) / chord
        yn = (-dx * sa + dy * ca) / chord
        return Airfoil(xn, yn, self.name)

    def set_te_gap(self, gap: float, blend: float = 1.0) -> Airfoil:
        """Open or close the trailing edge to ``gap`` (chord units of the normalized shape).

        Each surface moves normal to the chord line by half the change, blended linearly from
        nothing at ``1 - blend`` chord to all of it at the trailing edge.
        """
        if gap < 0:
            raise InputError(f"trailing-edge gap must not be negative, got {gap}")
        if not 0 < blend <= 1:
            raise InputError(f"blend must be in (0, 1], got {blend}")
        a = self.normalize()
        old = a.y[0] - a.y[-1]
        change = gap - old
        w = np.clip((a.x - (1.0 - blend)) / blend, 0.0, 1.0)
        i = a.le_index
        sign = np.where(np.arange(a.n_points) <= i, 0.5, -0.5)
        sign[i] = 0.0
        return Airfoil(a.x, a.y + sign * change * w, self.name)

    def scale(self, factor: float) -> Airfoil:
        """All coordinates multiplied by ``factor``."""
        return Airfoil(self.x * factor, self.y * factor, self.name)

    def rotate(self, angle_deg: float, about: tuple[float, float] = (0.25, 0.0)) -> Airfoil:
        """Rotated nose-up by ``angle_deg`` about the point ``about``."""
        a = -np.radians(angle_deg)
        dx, dy = self.x - about[0], self.y - about[1]
        return Airfoil(
            about[0] + dx * np.cos(a) - dy * np.sin(a),
            about[1] + dx * np.sin(a) + dy * np.cos(a),
            self.name,
        )

    def reversed(self) -> Airfoil:
        """The same points in the opposite order."""
        return Airfoil(self.x[::-1], self.y[::-1], self.name)

    def __repr__(self) -> str:
        return f"Airfoil({self.name!r}, {self.n_points} points)"


def shape_error(airfoil: Airfoil, reference: Airfoil, samples: int = 2000) -> float:
    """Largest distance of ``airfoil``'s contour from ``reference``'s, in reference chords.

    Every node of ``airfoil`` is measured against ``reference`` resampled to ``samples`` points on
    its contour spline (the nearest of them, refined on the two segments beside it). This is the
    largest ``|Δy|/c`` of the two surfaces away from the leading edge, where the surfaces are
    nearly flat, and it stays meaningful at the leading edge, where a vertical ``Δy`` at fixed
    ``x`` would blow up for a tiny shift along the chord.
    """
    ref = reference.repanel(samples, spacing="uniform")
    P = np.column_stack([airfoil.x, airfoil.y])
    A = np.column_stack([ref.x, ref.y])
    seg = A[1:] - A[:-1]
    i = np.argmin(np.sum((P[:, None, :] - A[None, :, :]) ** 2, axis=2), axis=1)
    best = np.full(P.shape[0], np.inf)
    for j in (i - 1, i):  # the segments on either side of the nearest sample
        j = np.clip(j, 0, seg.shape[0] - 1)
        d = seg[j]
        t = np.clip(np.sum((P - A[j]) * d, axis=1) / np.sum(d * d, axis=1), 0.0, 1.0)
        best = np.minimum(best, np.hypot(*(P - A[j] - t[:, None] * d).T))
    return float(best.max() / reference.chord)
