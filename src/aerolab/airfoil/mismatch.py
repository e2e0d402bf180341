"""The inverse-design objective: `CpMismatch` (design vectors to contours to Cp, the mean square
difference from one target per design point, thickness and CL/CM `Constraints` as quadratic
penalties), and the sensitivity scaling of the design variables (`Preconditioned`,
`sensitivity_scaling`)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from aerolab.airfoil import xfoil
from aerolab.airfoil.geometry import Airfoil
from aerolab.airfoil.panel import solve_arrays
from aerolab.airfoil.parameterization import Parameterization
from aerolab.airfoil.target import TargetCp, interp_sorted, split_surfaces, stations
from aerolab.errors import EvaluationError, InputError
from aerolab.optimize.evaluate import BatchFailures
from aerolab.parameters import Parameter, Parameters
from aerolab.serialize import to_jsonable

#: Weight of the constraint penalty (`Constraints.weight`): ``weight * sum(violation**2)`` is
#: added to the mismatch, violations in coefficient (CL, CM) or chord (thickness) units.
CONSTRAINT_WEIGHT = 1e4
#: A constraint counts as satisfied when violated by at most this (coefficient or chord units).
CONSTRAINT_TOLERANCE = 1e-3


def _bounds(values: Any) -> tuple[float, ...]:
    """A bound per design point as a tuple of floats (NaN: no bound at that point)."""
    if values is None:
        return ()
    arr = np.atleast_1d(np.asarray([np.nan if v is None else v for v in np.atleast_1d(values)]))
    return tuple(float(v) for v in arr.astype(float))


@dataclass(frozen=True)
class Constraints:
    """Bounds on the lift and moment coefficients of each design point and on the largest
    thickness, enforced by a quadratic penalty (see `penalty`).

    Parameters
    ----------
    cl_min, cl_max, cm_min, cm_max : float, sequence of float, or None
        One bound for every design point, or one per point (None or NaN: no bound there). CM is
        about the quarter chord, nose up; CL and CM are those of the design's solver.
    min_max_thickness, max_max_thickness : float, optional
        The largest thickness (chord units, at the mismatch stations and the trailing edge) at
        least, at most, this.
    weight : float
        Penalty weight (`CONSTRAINT_WEIGHT`).
    """

    cl_min: Any = None
    cl_max: Any = None
    cm_min: Any = None
    cm_max: Any = None
    min_max_thickness: float | None = None
    max_max_thickness: float | None = None
    weight: float = CONSTRAINT_WEIGHT

    def __post_init__(self) -> None:
        for name in ("cl_min", "cl_max", "cm_min", "cm_max"):
            b = _bounds(getattr(self, name))
            if not all(np.isnan(v) or np.isfinite(v) for v in b):
                raise InputError(f"{name} must be finite numbers, got {getattr(self, name)}")
            object.__setattr__(self, name, b)
        for name in ("min_max_thickness", "max_max_thickness"):
            v = getattr(self, name)
            if v is not None and not (np.isfinite(v) and 0.0 <= v < 1.0):
                raise InputError(f"{name} must be a thickness in [0, 1) chords, got {v}")
        if not (np.isfinite(self.weight) and self.weight > 0):
            raise InputError(f"the constraint weight must be positive, got {self.weight}")

    def _per_point(self, name: str, m: int) -> np.ndarray:
        b = getattr(self, name)
        if not b:
            return np.full(m, np.nan)
        if len(b) == 1:
            return np.full(m, b[0])
        if len(b) != m:
            raise InputError(
                f"{name.replace('_', '-')}: {len(b)} values for {m} design points (give one, "
                "or one per angle)"
            )
        return np.asarray(b, dtype=float)

    def check(self, m: int) -> None:
        """`InputError` unless every bound has one value or one per point (``m`` points), and
        no minimum lies above its maximum."""
        for lo, hi in (("cl_min", "cl_max"), ("cm_min", "cm_max")):
            a, b = self._per_point(lo, m), self._per_point(hi, m)
            if np.any(a > b):
                raise InputError(f"{lo.replace('_', '-')} lies above {hi.replace('_', '-')}")
        a, b = self.min_max_thickness, self.max_max_thickness
        if a is not None and b is not None and a > b:
            raise InputError("min-max-thickness lies above max-max-thickness")

    def violations(self, cl: np.ndarray, cm: np.ndarray, tmax: np.ndarray) -> np.ndarray:
        """Positive parts of every bound's violation, ``(k, 4 m + 2)`` for ``cl, cm`` of shape
        ``(k, m)`` and ``tmax`` ``(k,)`` (0 where a bound is absent or met)."""
        cl, cm = np.atleast_2d(cl), np.atleast_2d(cm)
        m = cl.shape[1]
        parts = []
        for name, value, sign in (
            ("cl_min", cl, -1.0),
            ("cl_max", cl, 1.0),
            ("cm_min", cm, -1.0),
            ("cm_max", cm, 1.0),
        ):
            bound = self._per_point(name, m)[None, :]
            with np.errstate(invalid="ignore"):
                parts.append(np.where(np.isnan(bound), 0.0, np.maximum(sign * (value - bound), 0)))
        t = np.asarray(tmax, dtype=float)[:, None]
        lo = self.min_max_thickness
        hi = self.max_max_thickness
        parts.append(np.zeros_like(t) if lo is None else np.maximum(lo - t, 0.0))
        parts.append(np.zeros_like(t) if hi is None else np.maximum(t - hi, 0.0))
        return np.hstack(parts)

    def penalty(self, cl: np.ndarray, cm: np.ndarray, tmax: np.ndarray) -> np.ndarray:
        """``weight * sum(violation**2)`` per design, ``(k,)``."""
        return self.weight * np.sum(self.violations(cl, cm, tmax) ** 2, axis=1)

    def report(
        self, alphas: np.ndarray, cl: np.ndarray, cm: np.ndarray, tmax: float
    ) -> list[dict[str, Any]]:
        """One row per bound of one design (``cl``, ``cm`` of shape ``(m,)``): ``quantity``
        ("cl", "cm", "max_thickness"), ``alpha_deg`` (None for the thickness), ``kind`` ("min" or
        "max"), ``bound``, ``value``, ``violation`` and ``satisfied`` (violation at most
        `CONSTRAINT_TOLERANCE`)."""
        alphas = np.atleast_1d(np.asarray(alphas, dtype=float))
        m = alphas.size
        rows: list[dict[str, Any]] = []
        for name, values in (("cl", np.atleast_1d(cl)), ("cm", np.atleast_1d(cm))):
            for kind, sign in (("min", -1.0), ("max", 1.0)):
                for a, b, v in zip(
                    alphas, self._per_point(f"{name}_{kind}", m), values, strict=True
                ):
                    if not np.isnan(b):
                        rows.append(_constraint_row(name, float(a), kind, b, float(v), sign))
        for kind, b, sign in (
            ("min", self.min_max_thickness, -1.0),
            ("max", self.max_max_thickness, 1.0),
        ):
            if b is not None:
                rows.append(_constraint_row("max_thickness", None, kind, b, float(tmax), sign))
        return rows


def _constraint_row(
    quantity: str, alpha: float | None, kind: str, bound: float, value: float, sign: float
) -> dict[str, Any]:
    violation = max(sign * (value - float(bound)), 0.0)
    return {
        "quantity": quantity,
        "alpha_deg": alpha,
        "kind": kind,
        "bound": float(bound),
        "value": value,
        "violation": violation,
        "satisfied": bool(violation <= CONSTRAINT_TOLERANCE),
    }


@dataclass(frozen=True)
class PointValues:
    """What one solve of a batch gives at every design point (`CpMismatch.solve`).

    Attributes
    ----------
    X, Y : ndarray (k, N)
        The contours.
    cp : ndarray (k, m, N)
        Nodal Cp at each of the ``m`` design points.
    cl, cm : ndarray (k, m)
        Lift and quarter-chord moment coefficients.
    cd : ndarray (k, m) or None
        Drag coefficients (viscous XFOIL runs only).
    xtr : ndarray (k, m, 2) or None
        Free transition x/c, upper then lower surface (viscous XFOIL runs only).
    """

    X: np.ndarray
    Y: np.ndarray
    cp: np.ndarray
    cl: np.ndarray
    cm: np.ndarray
    cd: np.ndarray | None = None
    xtr: np.ndarray | None = None


class DesignFailures(EvaluationError):
    """XFOIL failed on some designs of a batch: ``errors`` (per design, None where it solved)
    and the batch's `PointValues` ``values``, NaN for the failed designs."""

    def __init__(self, errors: list[str | None], values: PointValues) -> None:
        first = next(e for e in errors if e is not None)
        bad = sum(e is not None for e in errors)
        more = f" (and {bad - 1} more of {len(errors)} designs)" if bad > 1 else ""
        super().__init__(first + more)
        self.errors, self.values = errors, values


@dataclass(frozen=True, eq=False)
class CpMismatch:
    """The inverse-design objective: mean square Cp difference plus a thickness penalty.

    Parameters
    ----------
    target : TargetCp or sequence of TargetCp
        One target, or one per design point (each at its own angle of attack, all at one Mach
        number).
    parameterization : CST, HicksHenne or Preconditioned
    solver : {"panel", "xfoil"}
        The inviscid panel method (default; a batch is one vectorized solve, every design
        point included: each angle is a combination of the same two unit solutions) or the
        real XFOIL (a batch is one XFOIL process, at every angle): inviscid on the design's own
        nodes, or viscous with ``re``.
    xs : ndarray
        Common x stations (`stations`).
    min_thickness : float or ndarray
        Thickness (chord units) below which the penalty acts, at the stations and at the trailing
        edge: one value, or ``len(xs) + 1`` values (the stations, then the trailing edge). 0
        (default) keeps the thickness positive.
    penalty : float
        Weight of the sum of squared thickness shortfalls.
    xfoil_timeout : float
        Seconds one design may take in XFOIL at one angle (its per-point timeout: a design past
        it is killed, flagged, and the rest of the batch runs on in a fresh XFOIL process).
    weights : sequence of float, optional
        Weight of each design point in the mismatch (default equal).
    constraints : Constraints, optional
        CL, CM and thickness bounds, as a quadratic penalty.

    The mismatch is the weighted mean over the design points of each point's mean square Cp
    difference at the stations of both surfaces (for one point: its mean square difference).

    re : float, optional
        Reynolds number: XFOIL's viscous Cp (``solver="xfoil"`` only); None: inviscid.
    ncrit : float
        XFOIL's e^N factor of free transition (viscous only).
    xfoil_panels : int
        Nodes XFOIL repanels each design with (PANE; 0: 160). Viscous runs always repanel, so
        that the designs and the target (`TargetCp.from_airfoil` with the same count) share
        XFOIL's node rule; inviscid XFOIL runs repanel only when this is set.

    Calling it with one design vector returns a float; with a ``(k, n)`` batch, a ``(k,)`` array
    (one batched panel solve, or one XFOIL process). When XFOIL fails on some designs, `solve`
    raises `DesignFailures` and `evaluate` raises `aerolab.optimize.evaluate.BatchFailures`
    with the values of the others and, for each failed design, XFOIL's reason (its own words,
    or the timeout): the optimizer's evaluator records those as failed points with that text,
    evaluates nothing again, and the run goes on.
    """

    target: TargetCp | tuple[TargetCp, ...]
    parameterization: Parameterization
    solver: str = "panel"
    xs: np.ndarray = field(default_factory=stations)
    min_thickness: float | np.ndarray = 0.0
    penalty: float = 100.0
    xfoil_timeout: float = 30.0
    weights: tuple[float, ...] | None = None
    constraints: Constraints | None = None
    re: float | None = None
    ncrit: float = 9.0
    xfoil_panels: int = 0

    def __post_init__(self) -> None:
        if self.solver not in ("panel", "xfoil"):
            raise InputError(f"unknown solver {self.solver!r}; choose 'panel' or 'xfoil'")
        if self.re is not None and self.solver != "xfoil":
            raise InputError("a viscous design (re) needs the xfoil solver")
        floor = np.asarray(self.min_thickness, dtype=float)
        if floor.ndim and floor.shape != (self.xs.size + 1,):
            raise InputError(
                f"min_thickness needs one value or {self.xs.size + 1} (stations and trailing "
                f"edge), got shape {floor.shape}"
            )
        if isinstance(self.target, list | tuple):
            points = tuple(self.target)
            # one point is kept as itself: the same problem (and journal) as a single target
            object.__setattr__(self, "target", points[0] if len(points) == 1 else points)
        points = self.targets
        if not points or not all(isinstance(p, TargetCp) for p in points):
            raise InputError("inverse design needs at least one TargetCp")
        if len({float(p.mach) for p in points}) > 1:
            raise InputError("every design point needs the same Mach number")
        if self.weights is not None:
            w = np.atleast_1d(np.asarray(self.weights, dtype=float))
            if w.shape != (len(points),) or not np.all(np.isfinite(w)) or np.any(w < 0):
                raise InputError(
                    f"weights: {len(points)} non-negative numbers needed (one per design "
                    f"point), got {self.weights}"
                )
            if not w.sum() > 0:
                raise InputError("weights: at least one design point needs a positive weight")
            object.__setattr__(self, "weights", tuple(float(v) for v in w))
        if self.constraints is not None:
            self.constraints.check(len(points))

    @property
    def targets(self) -> tuple[TargetCp, ...]:
        """The design points' targets."""
        return self.target if isinstance(self.target, tuple) else (self.target,)

    @property
    def alphas(self) -> np.ndarray:
        """Angles of attack of the design points, degrees, ``(m,)``."""
        return np.array([p.alpha_deg for p in self.targets], dtype=float)

    @property
    def point_weights(self) -> np.ndarray:
        """Weights of the design points, adding up to 1, ``(m,)``."""
        m = len(self.targets)
        w = np.ones(m) if self.weights is None else np.asarray(self.weights, dtype=float)
        return w / w.sum()

    def _target(self) -> tuple[np.ndarray, np.ndarray]:
        """Target Cp at the stations, upper and lower, each ``(m, len(xs))``."""
        pairs = [p.at(self.xs) for p in self.targets]
        return np.array([u for u, _ in pairs]), np.array([lo for _, lo in pairs])

    def solve(self, V: np.ndarray) -> PointValues:
        """Contours, nodal Cp and loads of a batch at every design point: one batched panel
        solve (both unit solutions factorized once per contour, every angle their combination)
        or one XFOIL process."""
        X, Y = self.parameterization.coordinates(np.atleast_2d(V))
        alphas = self.alphas
        mach = float(self.targets[0].mach)
        if self.solver == "panel":
            cl, cm, cp, _ = solve_arrays(X, Y, alphas, mach, chord=1.0)
            return PointValues(X, Y, cp, cl, cm, None)
        designs = [Airfoil(x, y, "design") for x, y in zip(X, Y, strict=True)]
        results = xfoil.run_many(  # the whole batch in one XFOIL process
            designs,
            alphas,
            re=self.re,
            mach=mach,
            ncrit=self.ncrit,
            cp=True,
            repanel=self.re is not None or self.xfoil_panels > 0,
            n_panels=int(self.xfoil_panels) or 160,
            point_timeout=self.xfoil_timeout,
            retry=True,  # a viscous point XFOIL stalled on, again from a neighbouring angle
        )
        return self._xfoil_values(X, Y, alphas, results)

    def _xfoil_values(
        self, X: np.ndarray, Y: np.ndarray, alphas: np.ndarray, results: list
    ) -> PointValues:
        """`PointValues` of an XFOIL batch on XFOIL's nodes; `DesignFailures` (NaN rows for the
        failed designs) when some did not converge at every angle."""
        k, m = len(results), alphas.size
        n = next((r.x.size for r in results if r.success and r.x is not None), X.shape[1])
        Xn, Yn = np.full((k, n), np.nan), np.full((k, n), np.nan)
        cp = np.full((k, m, n), np.nan)
        cl, cm, cd = (np.full((k, m), np.nan) for _ in range(3))
        xtr = np.full((k, m, 2), np.nan)
        errors: list[str | None] = []
        for i, (x, y, res) in enumerate(zip(X, Y, results, strict=True)):
            xn = x if res.x is None else res.x
            yn = y if res.y is None else res.y
            if xn.size == n and yn.size == n:
                Xn[i], Yn[i] = xn, yn
            cps = res.cp or ()
            bad = next((j for j in range(m) if not res.converged[j] or cps[j] is None), None)
            if bad is None and all(c.size == n for c in cps) and xn.size == n:
                cp[i] = np.array(cps)
                cl[i], cm[i], cd[i] = res.cl, res.cm, res.cd
                xtr[i, :, 0], xtr[i, :, 1] = res.xtr_top, res.xtr_bottom
                errors.append(None)
            elif bad is None:
                errors.append(f"XFOIL returned {cps[0].size} Cp values for {xn.size} nodes")
            else:
                reason = res.reasons[bad] if res.reasons else res.message
                errors.append(f"XFOIL, alpha {alphas[bad]:g} deg: {reason}")
        viscous = self.re is not None
        values = PointValues(Xn, Yn, cp, cl, cm, *((cd, xtr) if viscous else (None, None)))
        if any(e is not None for e in errors):
            raise DesignFailures(errors, values)
        return values

    def cp(self, V: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Contours and nodal Cp of a batch at the first design point: ``X, Y, Cp`` each
        ``(k, N)`` (`solve` gives every point)."""
        values = self.solve(V)
        return values.X, values.Y, values.cp[:, 0, :]

    def station_cp(self, values: PointValues) -> tuple[np.ndarray, np.ndarray]:
        """Cp at the stations of a solved batch: upper and lower, each ``(k, m, len(xs))``."""
        k, m, _ = values.cp.shape
        up = np.empty((k, m, self.xs.size))
        lo = np.empty_like(up)
        for i, x in enumerate(values.X):
            for j in range(m):
                if not (np.all(np.isfinite(x)) and np.all(np.isfinite(values.cp[i, j]))):
                    up[i, j] = lo[i, j] = np.nan  # a design XFOIL failed on
                    continue
                (xu, cu), (xl, cl) = split_surfaces(x, values.cp[i, j])
                up[i, j] = interp_sorted(self.xs, xu, cu)
                lo[i, j] = interp_sorted(self.xs, xl, cl)
        return up, lo

    def surface_cp(self, V: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Cp of each design at the stations: upper and lower, each ``(k, len(xs))`` for one
        design point, ``(k, m, len(xs))`` for ``m`` points."""
        up, lo = self.station_cp(self.solve(np.atleast_2d(np.asarray(V, dtype=float))))
        return (up[:, 0], lo[:, 0]) if up.shape[1] == 1 else (up, lo)

    def residuals(self, V: np.ndarray) -> np.ndarray:
        """Cp differences at the stations, upper then lower of each design point in turn,
        scaled so that their sum of squares is the mismatch: ``(k, 2 m len(xs))``."""
        V = np.atleast_2d(np.asarray(V, dtype=float))
        return self.residuals_of(*self.station_cp(self.solve(V)))

    def residuals_of(self, cp_upper: np.ndarray, cp_lower: np.ndarray) -> np.ndarray:
        """`residuals` from station Cps already computed (`surface_cp` or `station_cp`), without
        a solve."""
        cu, cl = np.asarray(cp_upper, dtype=float), np.asarray(cp_lower, dtype=float)
        if cu.ndim == 2:
            cu, cl = cu[:, None, :], cl[:, None, :]
        tu, tl = self._target()
        w = np.sqrt(self.point_weights)[None, :, None]
        r = np.concatenate([(cu - tu) * w, (cl - tl) * w], axis=2)
        return r.reshape(r.shape[0], -1) / np.sqrt(2.0 * self.xs.size)

    def thickness(self, X: np.ndarray, Y: np.ndarray) -> np.ndarray:
        """Thickness of contours at the stations and the trailing edge, ``(k, len(xs) + 1)``."""
        xt = np.r_[self.xs, 1.0]
        out = np.empty((X.shape[0], xt.size))
        for k, (x, y) in enumerate(zip(X, Y, strict=True)):
            i = int(np.argmin(x))
            out[k] = interp_sorted(xt, x[i::-1], y[i::-1]) - interp_sorted(xt, x[i:], y[i:])
        return out

    def _shortfall(self, t: np.ndarray) -> np.ndarray:
        floor = np.asarray(self.min_thickness, dtype=float)
        return np.sum(np.maximum(floor - t, 0.0) ** 2, axis=1)

    def thickness_violation(self, V: np.ndarray) -> np.ndarray:
        """Sum of squared thickness shortfalls below ``min_thickness`` (TE included), ``(k,)``."""
        X, Y = self.parameterization.coordinates(V)
        return self._shortfall(self.thickness(X, Y))

    def mismatch(self, V: np.ndarray) -> np.ndarray:
        """Mean square Cp difference over both surfaces (the weighted mean over the design
        points), ``(k,)`` (no penalty)."""
        return np.sum(self.residuals(V) ** 2, axis=1)

    def penalties(self, values: PointValues) -> np.ndarray:
        """The thickness-floor and constraint penalties of a solved batch, ``(k,)``."""
        t = self.thickness(values.X, values.Y)
        out = self.penalty * self._shortfall(t)
        if self.constraints is not None:
            out = out + self.constraints.penalty(values.cl, values.cm, t.max(axis=1))
        return out

    def penalty_residuals(self, values: PointValues) -> np.ndarray:
        """Residuals whose sum of squares is `penalties`: ``sqrt(penalty)`` times each thickness
        shortfall (stations, then trailing edge), then ``sqrt(weight)`` times each constraint
        violation (`Constraints.violations`), ``(k, len(xs) + 1 [+ 4 m + 2])``: for a
        least-squares method on the whole objective."""
        t = self.thickness(values.X, values.Y)
        floor = np.asarray(self.min_thickness, dtype=float)
        parts = [np.sqrt(self.penalty) * np.maximum(floor - t, 0.0)]
        if self.constraints is not None:
            v = self.constraints.violations(values.cl, values.cm, t.max(axis=1))
            parts.append(np.sqrt(self.constraints.weight) * v)
        return np.hstack(parts)

    def objective_residuals(self, V: np.ndarray) -> np.ndarray:
        """The Cp `residuals` followed by the `penalty_residuals`: their sum of squares is the
        objective (`evaluate`), ``(k, ...)``, from one solve."""
        values = self.solve(np.atleast_2d(np.asarray(V, dtype=float)))
        R = self.residuals_of(*self.station_cp(values))
        return np.hstack([R, self.penalty_residuals(values)])

    def points_of(
        self, values: PointValues, cp_upper: np.ndarray, cp_lower: np.ndarray, row: int = 0
    ) -> tuple[DesignPoint, ...]:
        """The `DesignPoint` of every design point for design ``row`` of a solved batch
        (``cp_upper``, ``cp_lower`` from `station_cp`)."""
        tu, tl = self._target()
        w = self.point_weights
        out = []
        for j, p in enumerate(self.targets):
            du, dl = cp_upper[row, j] - tu[j], cp_lower[row, j] - tl[j]
            out.append(
                DesignPoint(
                    target=p,
                    weight=float(w[j]),
                    xs=self.xs,
                    cp_upper=cp_upper[row, j],
                    cp_lower=cp_lower[row, j],
                    rms_dcp=float(np.sqrt(0.5 * (np.mean(du**2) + np.mean(dl**2)))),
                    cl=float(values.cl[row, j]),
                    cm=float(values.cm[row, j]),
                    cd=None if values.cd is None else float(values.cd[row, j]),
                )
            )
        return tuple(out)

    def constraint_rows(self, values: PointValues, row: int = 0) -> tuple[dict[str, Any], ...]:
        """`Constraints.report` for design ``row`` of a solved batch (empty without
        constraints)."""
        if self.constraints is None:
            return ()
        r = slice(row, row + 1)
        tmax = float(self.thickness(values.X[r], values.Y[r]).max())
        return tuple(self.constraints.report(self.alphas, values.cl[row], values.cm[row], tmax))

    def evaluate(self, V: np.ndarray) -> np.ndarray:
        """Objective values of a batch, ``(k,)``; `BatchFailures` when XFOIL failed on some
        designs (the values of the others, and the reasons)."""
        V = np.atleast_2d(np.asarray(V, dtype=float))
        try:
            values, errors = self.solve(V), None
        except DesignFailures as exc:
            values, errors = exc.values, exc.errors
        mis = np.sum(self.residuals_of(*self.station_cp(values)) ** 2, axis=1)
        out = mis + self.penalties(values)
        if errors is not None:
            raise BatchFailures(out, errors)
        return out

    def __call__(self, v: np.ndarray) -> float | np.ndarray:
        v = np.asarray(v, dtype=float)
        out = self.evaluate(v)
        return float(out[0]) if v.ndim == 1 else out


@dataclass(frozen=True, eq=False)
class Preconditioned:
    """A parameterization in rescaled variables: ``v = v0 + T z``.

    Parameters
    ----------
    base : CST or HicksHenne
    v0 : ndarray (n,)
        The base design vector at ``z = 0`` (the start shape).
    T : ndarray (n, n)
        Columns: the base-variable change of a unit step in each ``z``.
    """

    base: Parameterization
    v0: np.ndarray
    T: np.ndarray

    @property
    def n_vars(self) -> int:
        return int(self.T.shape[1])

    @property
    def name(self) -> str:
        return str(getattr(self.base, "name", "design"))

    def to_base(self, Z: np.ndarray) -> np.ndarray:
        """Base design vectors of ``Z`` (one ``(n,)`` or a batch ``(k, n)``)."""
        Z = np.asarray(Z, dtype=float)
        return self.v0 + Z @ self.T.T

    def from_base(self, V: np.ndarray) -> np.ndarray:
        """The ``z`` of base design vectors (least squares when ``T`` is not square)."""
        V = np.atleast_2d(np.asarray(V, dtype=float))
        Z, *_ = np.linalg.lstsq(self.T, (V - self.v0).T, rcond=None)
        return Z.T

    def coordinates(self, Z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return self.base.coordinates(self.to_base(np.atleast_2d(Z)))

    def airfoil(self, z: np.ndarray, name: str | None = None) -> Airfoil:
        return self.base.airfoil(self.to_base(np.asarray(z, dtype=float)), name)

    def parameters(self, values: np.ndarray | None = None) -> Parameters:
        """The rescaled variables as free, unbounded, dimensionless parameters ``z_0 ...``
        (the base variables of ``z`` are ``self.base.parameters(self.to_base(z))``)."""
        v = np.zeros(self.n_vars) if values is None else np.asarray(values, dtype=float).ravel()
        if v.shape != (self.n_vars,):
            raise InputError(f"preconditioned parameters need {self.n_vars} values, got {v.size}")
        return Parameters(Parameter(f"z_{i}", float(z)) for i, z in enumerate(v))


def sensitivity_scaling(
    target: TargetCp | Sequence[TargetCp],
    parameterization: Parameterization,
    x0: np.ndarray,
    xs: np.ndarray | None = None,
    step: float = 1e-5,
    floor: float = 1e-6,
    weights: Sequence[float] | None = None,
) -> np.ndarray:
    """The ``T`` of `Preconditioned` from the Cp-residual Jacobian at ``x0`` (panel solver).

    One batch of ``2n`` central differences (absolute step ``step``) gives ``J = U S V^T``;
    ``T = V S^-1``, singular values below ``floor`` times the largest raised to it.
    """
    fun = CpMismatch(
        tuple(target) if isinstance(target, list | tuple) else target,
        parameterization,
        "panel",
        stations() if xs is None else xs,
        weights=None if weights is None else tuple(weights),
    )
    x0 = np.asarray(x0, dtype=float)
    n = x0.size
    E = step * np.eye(n)
    R = fun.residuals(np.vstack([x0 + E, x0 - E]))
    J = (R[:n] - R[n:]).T / (2.0 * step)
    _, S, Vt = np.linalg.svd(J, full_matrices=False)
    if not S[0] > 0:
        raise EvaluationError("the Cp at the stations does not depend on the design variables")
    S = np.maximum(S, floor * S[0])
    return Vt.T / S


#: |ΔCp| above which `surface_mismatch` reports the x-ranges of a surface's remaining
#: difference (a tenth of a typical suction peak's Cp, ten times the 1e-3 of a matched design).
DCP_LEVEL = 0.01


def surface_mismatch(xs: np.ndarray, dcp: np.ndarray, level: float = DCP_LEVEL) -> dict[str, Any]:
    """Where the remaining Cp difference ``dcp`` (achieved minus target, at stations ``xs``) of
    one surface lies.

    Returns
    -------
    dict
        ``rms_dcp``, ``max_abs_dcp``, ``x_max`` (the station of the largest |ΔCp|),
        ``dcp_at_max`` (its signed value), ``level`` and ``x_ranges``: ``[x_from, x_to]`` for each
        run of consecutive stations where |ΔCp| exceeds ``level``.
    """
    xs, dcp = np.asarray(xs, dtype=float), np.asarray(dcp, dtype=float)
    a = np.abs(dcp)
    k = int(np.argmax(a))
    above = np.concatenate([[False], a > level, [False]])
    edges = np.flatnonzero(np.diff(above.astype(int)))
    ranges = [
        [float(xs[i]), float(xs[j - 1])] for i, j in zip(edges[::2], edges[1::2], strict=True)
    ]
    return {
        "rms_dcp": float(np.sqrt(np.mean(dcp**2))),
        "max_abs_dcp": float(a[k]),
        "x_max": float(xs[k]),
        "dcp_at_max": float(dcp[k]),
        "level": float(level),
        "x_ranges": ranges,
    }


@dataclass(frozen=True, eq=False)
class DesignPoint:
    """The designed shape at one design point.

    Attributes
    ----------
    target : TargetCp
    weight : float
        The point's share of the mismatch (the weights add up to 1).
    xs, cp_upper, cp_lower : ndarray
        Stations and the achieved Cp there.
    rms_dcp : float
        rms Cp difference at this point's stations, both surfaces.
    cl, cm : float
        Lift and quarter-chord moment coefficients of the design's solver.
    cd : float or None
        Drag coefficient (viscous XFOIL only; None inviscid).
    """

    target: TargetCp
    weight: float
    xs: np.ndarray
    cp_upper: np.ndarray
    cp_lower: np.ndarray
    rms_dcp: float
    cl: float
    cm: float
    cd: float | None = None

    @property
    def alpha_deg(self) -> float:
        return float(self.target.alpha_deg)

    def surfaces(self, level: float = DCP_LEVEL) -> dict[str, dict[str, Any]]:
        """`surface_mismatch` of the upper and the lower surface."""
        tu, tl = self.target.at(self.xs)
        return {
            "upper": surface_mismatch(self.xs, self.cp_upper - tu, level),
            "lower": surface_mismatch(self.xs, self.cp_lower - tl, level),
        }

    def summary(self) -> dict[str, Any]:
        """``alpha_deg``, ``rms_dcp``, ``cl``, ``cm``, ``cd`` (None inviscid), ``weight``,
        ``target`` (its name) and ``surfaces`` (`surfaces`)."""
        return to_jsonable(
            {
                "alpha_deg": self.alpha_deg,
                "rms_dcp": self.rms_dcp,
                "cl": self.cl,
                "cm": self.cm,
                "cd": self.cd,
                "weight": self.weight,
                "target": self.target.name,
                "surfaces": self.surfaces(),
            }
        )

    def to_dict(self) -> dict[str, Any]:
        """`summary` with the achieved and target Cp at the stations."""
        tu, tl = self.target.at(self.xs)
        return {
            **self.summary(),
            **to_jsonable(
                {
                    "cp_upper": self.cp_upper,
                    "cp_lower": self.cp_lower,
                    "target_cp_upper": tu,
                    "target_cp_lower": tl,
                }
            ),
        }
