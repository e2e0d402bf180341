"""Shape parameterizations for design: a design vector maps to an `Airfoil`.

- `CST`: Kulfan's class-shape transformation (2008), ``y = C(x) S(x) + x dz_te`` with the class
  function ``C = x^N1 (1 - x)^N2`` (0.5 and 1 for a round nose and a sharp aft end) and a Bernstein
  polynomial shape function per surface, of settable order. Fitting a given shape is a linear
  least-squares problem.
- `HicksHenne`: a baseline airfoil plus Hicks & Henne (1978) sine bumps
  ``b_i(x) = sin(pi x^(ln 0.5 / ln h_i))^w`` peaking at ``h_i`` on each surface; zero at both edges,
  so the leading and trailing edge stay put.

Both produce contours in Selig order on fixed x stations, and both evaluate a whole batch of
design vectors with matrix products (`coordinates`), which is what the batched panel solver eats.
Both name their design variables (`CST.parameters`, `HicksHenne.parameters`: ``cst_upper_0``,
``hh_lower_2`` ...) as `aerolab.parameters.Parameters`, for reports. The spec strings ``"cst:8"``
and ``"hh:6"`` (`parse_spec`) are the user-facing way to choose one.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from math import comb
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike

from aerolab.airfoil.geometry import Airfoil
from aerolab.errors import InputError
from aerolab.parameters import Parameter, Parameters


class Parameterization(Protocol):
    """What inverse design needs of a shape parameterization (`CST`, `HicksHenne`)."""

    @property
    def n_vars(self) -> int:
        """Length of the design vector."""
        ...

    @property
    def name(self) -> str: ...

    def coordinates(self, V: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Contours ``X, Y`` of shape ``(k, N)`` for a batch ``V`` of shape ``(k, n_vars)``."""
        ...

    def airfoil(self, v: np.ndarray, name: str | None = None) -> Airfoil:
        """The airfoil of one design vector."""
        ...

    def parameters(self, values: ArrayLike | None = None) -> Parameters:
        """The design variables, named, with their bounds, scale and units."""
        ...


def _surface_parameters(
    prefix: str, n_upper: int, n_lower: int, values: ArrayLike | None, scale: float, units: str
) -> Parameters:
    """Free, unbounded parameters ``{prefix}_upper_0 ...`` then ``{prefix}_lower_0 ...``."""
    n = n_upper + n_lower
    v = np.zeros(n) if values is None else np.asarray(values, dtype=float).ravel()
    if v.shape != (n,):
        raise InputError(f"{prefix} parameters need {n} values, got {v.size}")
    names = [f"{prefix}_upper_{i}" for i in range(n_upper)]
    names += [f"{prefix}_lower_{i}" for i in range(n_lower)]
    return Parameters(
        Parameter(name, float(value), scale=scale, units=units)
        for name, value in zip(names, v, strict=True)
    )


def unit_frame(airfoil: Airfoil) -> Airfoil:
    """The airfoil itself when it already spans x = 0..1 (within 1 % chord), else normalized.

    NACA sections and most coordinate files are given on their chord line from (0, 0) to (1, 0);
    keeping that frame (rather than the geometric leading edge of `Airfoil.normalize`) keeps the
    angle of attack of a design and of its target the same.
    """
    if abs(float(airfoil.x.min())) < 0.01 and abs(float(airfoil.x.max()) - 1.0) < 0.01:
        return airfoil
    return airfoil.normalize()


def cosine_stations(n_panels: int) -> np.ndarray:
    """``n_panels / 2 + 1`` x stations from 0 to 1 with cosine spacing."""
    half = max(int(n_panels), 10) // 2
    return 0.5 * (1.0 - np.cos(np.linspace(0.0, np.pi, half + 1)))


def bernstein(x: np.ndarray, order: int) -> np.ndarray:
    """Bernstein basis of degree ``order`` at ``x``: shape ``(len(x), order + 1)``."""
    k = np.arange(order + 1)
    binom = np.array([comb(order, i) for i in k], dtype=float)
    return binom * x[:, None] ** k * (1.0 - x[:, None]) ** (order - k)


@dataclass(frozen=True, eq=False)
class CST:
    """Kulfan CST airfoil: ``n_upper`` + ``n_lower`` coefficients (upper first).

    Parameters
    ----------
    n_upper, n_lower : int
        Coefficients per surface (Bernstein order + 1), at least 2.
    te_thickness : float
        Trailing-edge gap in chord units, split equally between the surfaces (not a variable).
    n1, n2 : float
        Class-function exponents.
    n_panels : int
        Panels of the generated contour (cosine x stations, half per surface).
    name : str
    """

    n_upper: int = 8
    n_lower: int = 8
    te_thickness: float = 0.0
    n1: float = 0.5
    n2: float = 1.0
    n_panels: int = 160
    name: str = "CST"
    _basis: tuple = field(default=(), repr=False)

    def __post_init__(self) -> None:
        if self.n_upper < 2 or self.n_lower < 2:
            raise InputError("CST needs at least 2 coefficients per surface")
        if self.te_thickness < 0:
            raise InputError(
                f"CST trailing-edge thickness must not be negative: {self.te_thickness}"
            )
        xs = cosine_stations(self.n_panels)
        cls = xs**self.n1 * (1.0 - xs) ** self.n2
        bu = cls[:, None] * bernstein(xs, self.n_upper - 1)
        bl = cls[:, None] * bernstein(xs, self.n_lower - 1)
        object.__setattr__(self, "_basis", (xs, bu, bl))

    @property
    def n_vars(self) -> int:
        """Length of the design vector."""
        return self.n_upper + self.n_lower

    @property
    def stations(self) -> np.ndarray:
        """The x stations of each surface, 0 to 1."""
        return self._basis[0]

    SCALE = 0.1
    """Typical magnitude of a CST coefficient (those of 12 % thick sections are 0.1 to 0.2)."""

    def parameters(self, values: ArrayLike | None = None) -> Parameters:
        """The coefficients as free, unbounded parameters ``cst_upper_0 ... cst_lower_{n-1}``.

        Parameters
        ----------
        values : array_like (n_vars,), optional
            A design vector (upper coefficients first); default zeros.

        Returns
        -------
        Parameters
            Units ``chord`` (the shape function multiplies a dimensionless class function into
            y/c), scale `SCALE`.
        """
        return _surface_parameters("cst", self.n_upper, self.n_lower, values, self.SCALE, "chord")

    def surfaces(self, V: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Upper and lower ``y`` at `stations` for design vectors ``V`` of shape ``(k, n_vars)``."""
        V = np.atleast_2d(np.asarray(V, dtype=float))
        if V.shape[1] != self.n_vars:
            raise InputError(f"CST design vector needs {self.n_vars} values, got {V.shape[1]}")
        xs, bu, bl = self._basis
        half = 0.5 * self.te_thickness * xs
        yu = V[:, : self.n_upper] @ bu.T + half
        yl = V[:, self.n_upper :] @ bl.T - half
        return yu, yl

    def coordinates(self, V: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Contours in Selig order for a batch of design vectors: ``X, Y`` of shape ``(k, N)``."""
        yu, yl = self.surfaces(V)
        xs = self.stations
        X = np.concatenate([xs[::-1], xs[1:]])
        Y = np.concatenate([yu[:, ::-1], yl[:, 1:]], axis=1)
        return np.broadcast_to(X, Y.shape).copy(), Y

    def airfoil(self, v: np.ndarray, name: str | None = None) -> Airfoil:
        """The airfoil of one design vector."""
        X, Y = self.coordinates(v)
        return Airfoil(X[0], Y[0], name or self.name)

    def fit(self, airfoil: Airfoil) -> np.ndarray:
        """Least-squares CST coefficients of ``airfoil`` (in its chord frame, see `unit_frame`).

        The trailing-edge gap of this parameterization is kept; only the coefficients are fitted.
        """
        a = unit_frame(airfoil)
        xu, yu = a.upper()
        xl, yl = a.lower()
        out = []
        for xsurf, ysurf, n, sign in ((xu, yu, self.n_upper, 1), (xl, yl, self.n_lower, -1)):
            x = np.clip(xsurf, 0.0, 1.0)
            cls = x**self.n1 * (1.0 - x) ** self.n2
            B = cls[:, None] * bernstein(x, n - 1)
            rhs = ysurf - sign * 0.5 * self.te_thickness * x
            coef, *_ = np.linalg.lstsq(B, rhs, rcond=None)
            out.append(coef)
        return np.concatenate(out)

    @classmethod
    def from_airfoil(
        cls, airfoil: Airfoil, n_upper: int = 8, n_lower: int | None = None, n_panels: int = 160
    ) -> tuple[CST, np.ndarray]:
        """A CST with the airfoil's trailing-edge gap and the fitted coefficients."""
        a = unit_frame(airfoil)
        gap = max(float(a.y[0] - a.y[-1]), 0.0)
        p = cls(n_upper, n_lower or n_upper, gap, n_panels=n_panels, name=airfoil.name)
        return p, p.fit(a)


@dataclass(frozen=True, eq=False)
class HicksHenne:
    """A baseline airfoil plus Hicks-Henne bumps, ``n_upper`` then ``n_lower`` amplitudes.

    Parameters
    ----------
    base : Airfoil
        The baseline (put on its chord frame, see `unit_frame`; its nodes are kept).
    n_upper, n_lower : int
        Bumps per surface, peaks at ``h_k = (1 - cos(pi k / (n + 1))) / 2``.
    width : float
        Exponent ``w`` of the sine bump (larger is narrower).
    """

    base: Airfoil
    n_upper: int = 6
    n_lower: int = 6
    width: float = 3.0
    _basis: tuple = field(default=(), repr=False)

    def __post_init__(self) -> None:
        if self.n_upper < 1 or self.n_lower < 1:
            raise InputError("Hicks-Henne needs at least one bump per surface")
        if self.width <= 0:
            raise InputError(f"Hicks-Henne bump width must be positive, got {self.width}")
        a = unit_frame(self.base)
        object.__setattr__(self, "base", a)
        i = a.le_index
        x = np.clip(a.x, 0.0, 1.0)
        upper = np.arange(a.n_points) < i
        lower = np.arange(a.n_points) > i

        def bumps(n: int, mask: np.ndarray) -> np.ndarray:
            h = 0.5 * (1.0 - np.cos(np.pi * np.arange(1, n + 1) / (n + 1)))
            m = np.log(0.5) / np.log(h)
            with np.errstate(invalid="ignore", divide="ignore"):
                b = np.sin(np.pi * x[:, None] ** m[None, :]) ** self.width
            return np.where(mask[:, None], np.nan_to_num(b), 0.0)

        basis = np.hstack([bumps(self.n_upper, upper), bumps(self.n_lower, lower)])
        object.__setattr__(self, "_basis", (basis,))

    @property
    def n_vars(self) -> int:
        """Length of the design vector."""
        return self.n_upper + self.n_lower

    @property
    def name(self) -> str:
        return self.base.name

    SCALE = 0.01
    """Typical magnitude of a bump amplitude (chord units)."""

    def parameters(self, values: ArrayLike | None = None) -> Parameters:
        """The bump amplitudes as free, unbounded parameters ``hh_upper_0 ... hh_lower_{n-1}``.

        Parameters
        ----------
        values : array_like (n_vars,), optional
            A design vector (upper bumps first); default zeros (the baseline).

        Returns
        -------
        Parameters
            Units ``chord``, scale `SCALE`.
        """
        return _surface_parameters("hh", self.n_upper, self.n_lower, values, self.SCALE, "chord")

    def coordinates(self, V: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Contours for a batch of design vectors: ``X, Y`` of shape ``(k, N)``."""
        V = np.atleast_2d(np.asarray(V, dtype=float))
        if V.shape[1] != self.n_vars:
            raise InputError(
                f"Hicks-Henne design vector needs {self.n_vars} values, got {V.shape[1]}"
            )
        (basis,) = self._basis
        Y = self.base.y[None, :] + V @ basis.T
        return np.broadcast_to(self.base.x, Y.shape).copy(), Y

    def airfoil(self, v: np.ndarray, name: str | None = None) -> Airfoil:
        """The airfoil of one design vector."""
        X, Y = self.coordinates(v)
        return Airfoil(X[0], Y[0], name or self.base.name)

    def fit(self, airfoil: Airfoil) -> np.ndarray:
        """Least-squares bump amplitudes that bring the baseline closest to ``airfoil``."""
        a = unit_frame(airfoil)
        (basis,) = self._basis
        i = self.base.le_index
        target = np.concatenate(
            [
                np.interp(self.base.x[: i + 1], *a.upper()),
                np.interp(self.base.x[i + 1 :], *a.lower()),
            ]
        )
        coef, *_ = np.linalg.lstsq(basis, target - self.base.y, rcond=None)
        return coef


def parse_spec(
    spec: str, start: Airfoil, n_panels: int = 160
) -> tuple[CST | HicksHenne | NormalModes, np.ndarray]:
    """A parameterization and its start vector from a spec such as "cst:8", "hh:6", "nm:24".

    "cst:N" fits N coefficients per surface to ``start``; "hh:N" puts N Hicks-Henne bumps per
    surface on ``start`` (start vector zero); "nm:N" moves ``start`` along its normals by N
    smooth modes (`NormalModes`, start vector zero; N from 2 to 200). The named start values
    are ``param.parameters(x0)``. ("auto" is no parameterization but a staged method of
    `aerolab.airfoil.inverse.design`.)
    """
    kind, _, num = str(spec).partition(":")
    kind = kind.strip().lower()
    if kind == "nm":
        try:
            modes = int(num) if num else 24
        except ValueError:
            raise InputError(f"--params {spec!r}: the count after ':' must be an integer") from None
        if not 2 <= modes <= 200:
            raise InputError(f"--params {spec!r}: nm:N needs N from 2 to 200")
        p = NormalModes(start, modes, n_panels)
        return p, np.zeros(p.n_vars)
    try:
        count = int(num) if num else (8 if kind == "cst" else 6)
    except ValueError:
        raise InputError(f"--params {spec!r}: the count after ':' must be an integer") from None
    if count < 1 or count > 30:
        raise InputError(f"--params {spec!r}: count must be between 1 and 30")
    if kind == "cst":
        if count < 2:
            raise InputError("--params cst:N needs N >= 2")
        return CST.from_airfoil(start, count, count, n_panels=n_panels)
    if kind in ("hh", "hicks-henne", "hickshenne"):
        p = HicksHenne(start.repanel(n_panels), count, count)
        return p, np.zeros(p.n_vars)
    raise InputError(f"unknown parameterization {spec!r}; use auto, cst:N, hh:N or nm:N")


def bspline_basis(u: np.ndarray, n_basis: int) -> np.ndarray:
    """Clamped uniform cubic B-spline basis on ``[0, 1]``: shape ``(len(u), n_basis)``.

    ``n_basis`` at least 4; the knots are uniform, each end repeated four times, so the first
    function is 1 and all others 0 at ``u = 0`` (and the last at ``u = 1``).
    """
    k = 3
    inner = np.linspace(0.0, 1.0, n_basis - k + 1)
    t = np.concatenate([np.zeros(k), inner, np.ones(k)])
    u = np.clip(np.asarray(u, dtype=float), 0.0, 1.0)
    # de Boor-Cox recursion, degree 0 to 3, the last interval closed on the right
    B = np.zeros((u.size, t.size - 1))
    for i in range(t.size - 1):
        if t[i] < t[i + 1]:
            last = t[i + 1] == 1.0
            B[:, i] = (u >= t[i]) & ((u < t[i + 1]) | (last & (u == 1.0)))
    for d in range(1, k + 1):
        nxt = np.zeros((u.size, t.size - 1 - d))
        for i in range(t.size - 1 - d):
            left = t[i + d] - t[i]
            right = t[i + d + 1] - t[i + 1]
            if left > 0:
                nxt[:, i] += (u - t[i]) / left * B[:, i]
            if right > 0:
                nxt[:, i] += (t[i + d + 1] - u) / right * B[:, i + 1]
        B = nxt
    return B


@dataclass(frozen=True, eq=False)
class NormalModes:
    """A base contour moved along its normals by smooth modes, paneled by one rule.

    The base is sampled finely (`aerolab.airfoil.refine.FINE_POINTS` points of
    ``base.repanel``, clustered at the leading edge by its curvature). Point ``j`` of that
    polyline moves along the base's outward unit normal by ``sum_i v_i b_i(u_j)``, with ``b_i``
    cubic B-splines uniform in the fine point index ``u_j = j / (M - 1)``, so that their knots
    follow the curvature-weighted spacing (close at the leading edge). The two functions that
    are nonzero at the ends are left out: the trailing-edge points stay put and the
    trailing-edge gap is kept. The design's nodes are then placed on the moved polyline by
    `aerolab.airfoil.refine.panel_nodes`, the rule of the target's nodes
    (`TargetCp.from_airfoil`), so that the Cp depends on the shape, not on where its nodes
    were: no shape error can make up for a node placement.

    Parameters
    ----------
    base : Airfoil
        The contour at ``v = 0``.
    n_modes : int
        Design variables, at least 2 (the B-spline basis has ``n_modes + 2`` functions).
    n_panels : int
        Panels of the designs.
    resample : bool
        Sample the base's spline afresh (default); False takes the base's own points as the
        fine polyline (a polyline of `polylines`, when a design is refined further).
    """

    base: Airfoil
    n_modes: int = 24
    n_panels: int = 160
    resample: bool = True
    _basis: tuple = field(default=(), repr=False)

    def __post_init__(self) -> None:
        from aerolab.airfoil.refine import FINE_POINTS

        if not 2 <= self.n_modes <= 200:
            raise InputError(f"normal modes need 2 to 200 modes, got {self.n_modes}")
        fine = self.base.repanel(FINE_POINTS) if self.resample else self.base
        # unit tangent of the fine polyline by central differences (one-sided at the ends)
        tx, ty = np.gradient(fine.x), np.gradient(fine.y)
        norm = np.hypot(tx, ty)
        normal = np.column_stack([ty / norm, -tx / norm])  # outward on a Selig contour
        u = np.linspace(0.0, 1.0, fine.n_points)
        B = bspline_basis(u, self.n_modes + 2)[:, 1:-1]
        object.__setattr__(self, "_basis", (fine, normal, B))

    @property
    def n_vars(self) -> int:
        """Length of the design vector."""
        return self.n_modes

    @property
    def name(self) -> str:
        return self.base.name

    SCALE = 1e-3
    """Typical magnitude of a mode amplitude in refinement (chord units)."""

    def parameters(self, values: ArrayLike | None = None) -> Parameters:
        """The mode amplitudes as free, unbounded parameters ``nm_0 ... nm_{n-1}``.

        Parameters
        ----------
        values : array_like (n_vars,), optional
            A design vector (modes from the trailing edge over the upper surface to the
            leading edge and back); default zeros (the base).

        Returns
        -------
        Parameters
            Units ``chord`` (a mode's largest normal displacement is about 2/3 of its
            amplitude), scale `SCALE`.
        """
        v = np.zeros(self.n_vars) if values is None else np.asarray(values, dtype=float).ravel()
        if v.shape != (self.n_vars,):
            raise InputError(f"normal-mode parameters need {self.n_vars} values, got {v.size}")
        return Parameters(
            Parameter(f"nm_{i}", float(a), scale=self.SCALE, units="chord") for i, a in enumerate(v)
        )

    def displacement(self, V: np.ndarray) -> np.ndarray:
        """Normal displacement of the fine points, ``(k, M)``, for design vectors ``V``."""
        V = np.atleast_2d(np.asarray(V, dtype=float))
        if V.shape[1] != self.n_vars:
            raise InputError(
                f"normal-mode design vector needs {self.n_vars} values, got {V.shape[1]}"
            )
        return V @ self._basis[2].T

    def bending(self) -> np.ndarray:
        """The linear map from a design vector to the bending of its displacement, ``(M - 2, n)``.

        Row ``j`` is the second derivative of the normal displacement along the arc length at
        interior fine point ``j`` (three-point differences on the uneven spacing), times the
        square root of its share of the arc length: ``|bending() @ v|^2`` is the integral of
        the displacement's squared second derivative over the contour, the energy of a thin
        elastic strip laid along it. A smooth correction of the nose (5e-4 chord over 1e-2 of
        arc length) has an integral of about 0.1; a kink of 1e-4 chord over 2e-4 of arc length
        about 1e4.
        """
        fine, _, B = self._basis
        h = np.hypot(np.diff(fine.x), np.diff(fine.y))
        h = np.maximum(h, 1e-12 * float(np.sum(h)))
        lo, hi = h[:-1], h[1:]
        mid = 0.5 * (lo + hi)
        # D''_j = [(D_{j+1} - D_j) / h_j - (D_j - D_{j-1}) / h_{j-1}] / mid_j
        rows = B[2:] / hi[:, None] - B[1:-1] * (1.0 / hi + 1.0 / lo)[:, None] + B[:-2] / lo[:, None]
        return rows / mid[:, None] * np.sqrt(mid)[:, None]

    def polylines(self, V: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The moved fine polylines, ``(k, M)`` each."""
        fine, normal, _ = self._basis
        D = self.displacement(V)
        return fine.x + D * normal[:, 0], fine.y + D * normal[:, 1]

    def coordinates(self, V: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Contours for a batch of design vectors: ``X, Y`` of shape ``(k, n_panels + 1)``."""
        from aerolab.airfoil.refine import panel_nodes

        return panel_nodes(*self.polylines(V), self.n_panels)

    def airfoil(self, v: np.ndarray, name: str | None = None) -> Airfoil:
        """The airfoil of one design vector."""
        X, Y = self.coordinates(v)
        return Airfoil(X[0], Y[0], name or self.base.name)

    def fit(self, airfoil: Airfoil) -> np.ndarray:
        """Least-squares amplitudes whose moved polyline comes closest to ``airfoil``, along
        the normals (the signed distance of each fine point from ``airfoil``'s contour)."""
        fine, normal, B = self._basis
        d = normal_offsets(fine, normal, airfoil)
        coef, *_ = np.linalg.lstsq(B, d, rcond=None)
        return coef


def normal_offsets(points: Airfoil, normal: np.ndarray, airfoil: Airfoil) -> np.ndarray:
    """Signed distance from each point of ``points`` to ``airfoil``'s contour (positive along
    ``normal``), against a 4000-point sampling of the contour spline."""
    ref = airfoil.repanel(4000, spacing="uniform")
    P = np.column_stack([points.x, points.y])
    A = np.column_stack([ref.x, ref.y])
    seg = A[1:] - A[:-1]
    i = np.empty(P.shape[0], dtype=np.intp)
    for a in range(0, P.shape[0], 200):  # nearest samples, a block of points at a time
        blk = P[a : a + 200]
        i[a : a + 200] = np.argmin(np.sum((blk[:, None, :] - A[None, :, :]) ** 2, axis=2), axis=1)
    best = np.full(P.shape[0], np.inf)
    out = np.zeros(P.shape[0])
    for j in (i - 1, i):
        j = np.clip(j, 0, seg.shape[0] - 1)
        d = seg[j]
        t = np.clip(np.sum((P - A[j]) * d, axis=1) / np.sum(d * d, axis=1), 0.0, 1.0)
        q = A[j] + t[:, None] * d
        dist = np.hypot(*(q - P).T)
        sign = np.sign(np.sum((q - P) * normal, axis=1))
        upd = dist < best
        best[upd] = dist[upd]
        out[upd] = (sign * dist)[upd]
    return out
