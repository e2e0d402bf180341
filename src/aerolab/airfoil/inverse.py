"""Inverse design: find the shape whose pressure distribution matches a target.

The objective (`CpMismatch`) is a picklable frozen dataclass: a design vector goes through a
parameterization (CST or Hicks-Henne) to a contour, a solver (the panel method, or XFOIL) gives its
Cp, and the mismatch is the mean square difference from the target Cp over common x stations on
both surfaces, plus a quadratic penalty where the thickness (trailing edge included) falls below
``min_thickness``. With the panel solver the objective is vectorized: a whole batch of design
vectors (a PARQNM gradient stencil or line search) is one batched solve.

`design` runs it through `aerolab.optimize.minimize` (PARQNM by default) on any executor. By
default it first rescales the design variables (`Preconditioned`, `sensitivity_scaling`): one
batch of 2n central differences of the Cp residuals at the start shape (panel solver, as one
vectorized solve) gives their Jacobian ``J = U S V^T``, and the optimizer works on
``z = S V^T (v - v0)``. In ``z`` the Gauss-Newton Hessian of the mismatch at the start is the
identity; without it the CST coefficients (strongly correlated Bernstein modes to which Cp is very
unequally sensitive) make the problem so ill-conditioned that a quasi-Newton method needs
thousands of evaluations. The extra batch is counted in the evaluations reported.

The design variables are reported by name (`DesignResult.parameters`: ``cst_upper_0`` ...,
with bounds and units) in the parameterization's own variables, whatever the optimizer worked on.

``params="auto"`` (the default) is staged (`aerolab.airfoil.refine.design_auto`): such a CST-8
run, then normal-mode stages (`NormalModes`) solved by batched Levenberg-Marquardt, with the
designs' nodes placed by the rule of the target's (`TargetCp.from_airfoil` panels an airfoil
with ``repanel(n_panels)``), so that any realizable target is matched.
"""

from __future__ import annotations

import re
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from aerolab.airfoil import xfoil
from aerolab.airfoil.files import MAX_POINTS, checked_contour, read_lines
from aerolab.airfoil.geometry import Airfoil, shape_error
from aerolab.airfoil.panel import solve_arrays
from aerolab.airfoil.parameterization import Parameterization, parse_spec
from aerolab.errors import EvaluationError, InputError
from aerolab.optimize import minimize
from aerolab.optimize.evaluate import BatchFailures
from aerolab.optimize.executors import ExecutorLike
from aerolab.optimize.result import OptimizeResult
from aerolab.parameters import Parameter, Parameters
from aerolab.results import Delegated
from aerolab.serialize import to_jsonable


def split_surfaces(
    x: np.ndarray, cp: np.ndarray
) -> tuple[tuple[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]:
    """Upper and lower (x, cp), each from the leading edge (smallest x) to the trailing edge."""
    x, cp = np.asarray(x, dtype=float), np.asarray(cp, dtype=float)
    i = int(np.argmin(x))
    xu, cu = x[i::-1], cp[i::-1]
    xl, cl = x[i:], cp[i:]
    return (xu, cu), (xl, cl)


def _interp(xs: np.ndarray, x: np.ndarray, c: np.ndarray) -> np.ndarray:
    order = np.argsort(x, kind="stable")
    return np.interp(xs, x[order], c[order])


def stations(n: int = 60) -> np.ndarray:
    """Common x stations: cosine spacing between 0 and 1, both ends left out."""
    return 0.5 * (1.0 - np.cos(np.linspace(0.0, np.pi, n + 2)[1:-1]))


#: Largest Cp of a target: the stagnation value is 1 in incompressible flow and below 2 under
#: the Karman-Tsien rule at any subsonic Mach number (1.28 in isentropic flow at Mach 1). A
#: larger value is no pressure coefficient (a file of -Cp, or of other numbers).
CP_MAX = 2.0


def _lednicer_header(vals: list[float]) -> bool:
    """Whether a first line of numbers is a Lednicer header: two whole numbers of at least 2."""
    return len(vals) == 2 and all(v >= 2 and float(v).is_integer() for v in vals)


def _check_cp_numbers(path: Path, rows: np.ndarray, sizes: list[int]) -> None:
    """Refuse numbers that are not a pressure distribution over the chord, or that look like
    airfoil coordinates (see `TargetCp.from_file`); ``rows`` are (line, x, Cp), ``sizes`` the
    points of each block."""
    line_no, x, cp = rows[:, 0].astype(int), rows[:, 1], rows[:, 2]
    lo, hi = float(x.min()), float(x.max())
    if lo < -0.1 or hi > 1.1 or lo > 0.1 or hi < 0.9:
        raise InputError(
            f"{path}: x runs from {lo:g} to {hi:g}; a target Cp needs x in chord fractions "
            "covering the chord (from at most 0.1 to at least 0.9, within [-0.1, 1.1])"
        )
    k = int(np.argmax(cp))
    if cp[k] > CP_MAX:
        raise InputError(
            f"{path}, line {line_no[k]}: Cp {cp[k]:g} is above {CP_MAX:g}, more than any "
            "stagnation point reaches in subsonic flow; is this a file of -Cp, or no Cp at all?"
        )
    if float(np.ptp(cp)) > 0.5 * (hi - lo):
        return
    # a second column this narrow: airfoil coordinates if the points trace an airfoil contour
    xy = np.column_stack([x, cp])
    if len(sizes) == 2:  # Lednicer's layout without its header: both surfaces from the LE
        n = sizes[0]
        m = n + 1 if np.array_equal(xy[0], xy[n]) else n  # one leading-edge point
        xy = np.vstack([xy[:n][::-1], xy[m:]])
        line_no = np.concatenate([line_no[:n][::-1], line_no[m:]])
    try:
        checked_contour(xy, line_no, path.stem, path)
    except InputError:
        return
    raise InputError(
        f"{path}: this looks like an airfoil coordinate file, not 'x Cp': its second column "
        f"spans only {float(np.ptp(cp)):.3g} over x from {lo:g} to {hi:g} and the points trace "
        "a closed airfoil contour (a pressure distribution spans about 1 or more, from its "
        f"stagnation point to its suction peak); for the Cp of an airfoil file use "
        f"--target-airfoil {path}"
    )


_ALPHA_RE = re.compile(
    r"\b(?:alpha|alfa)\b\s*(?:\(deg\)|\[deg\])?\s*[=:]?\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)",
    re.IGNORECASE,
)


def header_alpha(text: str) -> float | None:
    """The angle of attack a comment or title line names, or None.

    Accepted: the word ``alpha`` or ``alfa`` (any case; XFOIL spells it ``Alfa``), optionally
    ``(deg)`` or ``[deg]``, optionally ``=`` or ``:``, then a number, in degrees: ``# alpha = 4``,
    ``# Alfa = 4.000``, ``# alpha: -2.5``, ``# x Cp  target NACA 2412, alpha 4 deg``.
    """
    m = _ALPHA_RE.search(text)
    return float(m.group(1)) if m else None


def _file_alpha(path: Path, lines: list[str], alpha_deg: float | None) -> float:
    """The angle of a Cp file: ``alpha_deg`` and the one its comment or title lines name (lines
    starting with ``#``, and the non-numeric lines before the first number), checked to agree."""
    found: list[tuple[int, float]] = []
    data = False
    for number, raw in enumerate(lines, start=1):
        line = raw.strip()
        is_text = line.startswith("#")
        if not is_text and line and not data:
            try:
                [float(v) for v in line.replace(",", " ").split()]
                data = True
            except ValueError:
                is_text = True
        if is_text:
            a = header_alpha(line)
            if a is not None:
                found.append((number, a))
    values = sorted({a for _, a in found})
    if len(values) > 1:
        where = ", ".join(f"line {n}: {a:g}" for n, a in found)
        raise InputError(f"{path}: the file names more than one angle of attack ({where})")
    if alpha_deg is None:
        if not found:
            raise InputError(
                f"{path}: no angle of attack: give it (--alpha) or write it in the file as a "
                "comment line '# alpha = 4'"
            )
        return float(values[0])
    alpha_deg = float(alpha_deg)
    if found and abs(values[0] - alpha_deg) > 1e-6:
        raise InputError(
            f"{path}, line {found[0][0]}: the file's angle of attack {values[0]:g} deg "
            f"disagrees with the {alpha_deg:g} deg given"
        )
    return alpha_deg


@dataclass(frozen=True, eq=False)
class TargetCp:
    """A target pressure distribution at an angle of attack.

    Attributes
    ----------
    x_upper, cp_upper, x_lower, cp_lower : ndarray
        Each surface from the leading edge to the trailing edge.
    alpha_deg : float
    mach : float
    name : str
    shape : Airfoil or None
        The airfoil whose Cp this is (`from_airfoil`), None for a Cp file. It is not part of the
        problem's identity (a journal's fingerprint), only of the report: the design takes its
        trailing-edge gap, and its shape error is reported.
    """

    x_upper: np.ndarray
    cp_upper: np.ndarray
    x_lower: np.ndarray
    cp_lower: np.ndarray
    alpha_deg: float
    mach: float = 0.0
    name: str = "target"
    shape: Airfoil | None = field(default=None, compare=False, repr=False)

    @classmethod
    def from_airfoil(
        cls,
        airfoil: Airfoil,
        alpha_deg: float,
        mach: float = 0.0,
        solver: str = "panel",
        re: float | None = None,
        ncrit: float = 9.0,
        xfoil_panels: int = 0,
        timeout: float = 30.0,
        n_panels: int | None = 160,
    ) -> TargetCp:
        """The Cp of ``airfoil`` at ``alpha_deg`` from the panel solver or XFOIL.

        With ``solver="xfoil"``: inviscid on the airfoil's own nodes, or viscous with ``re`` (and
        ``ncrit``), XFOIL repaneling it (PANE) with ``xfoil_panels`` nodes (0: 160), the node rule
        `CpMismatch` gives the designs; ``timeout`` is XFOIL's per-point limit in seconds.

        With the panel solver the Cp is computed on ``airfoil.repanel(n_panels)``, the paneling
        rule of the designs of `design` (``params="auto"`` and ``"nm:N"``): the same shape on two
        node sets differs by rms 3e-3 to 5e-3 in Cp at the stations (panel discretization error
        at the leading edge), on one rule by 4e-5 to 3e-4. ``n_panels=None`` keeps the
        airfoil's own nodes (a CST shape against CST designs, which have the CST's nodes).
        """
        shape = airfoil
        if solver == "panel" and n_panels is not None:
            airfoil = airfoil.repanel(n_panels)
        if solver == "xfoil":
            res = xfoil.run(
                airfoil,
                [alpha_deg],
                re=re,
                mach=mach,
                ncrit=ncrit,
                cp=True,
                repanel=re is not None or xfoil_panels > 0,
                n_panels=int(xfoil_panels) or 160,
                point_timeout=timeout,
            )
            if not res.converged[0] or res.cp is None or res.cp[0] is None:
                raise EvaluationError(
                    f"XFOIL gave no Cp for the target {airfoil.name}: {res.reasons[0]}"
                )
            x, cp = res.x, res.cp[0]
        elif solver == "panel":
            if re is not None:
                raise InputError("a viscous target (re) needs solver='xfoil'")
            _, _, cpa, _ = solve_arrays(airfoil.x, airfoil.y, alpha_deg, mach, chord=1.0)
            x, cp = airfoil.x, cpa[0, 0]
        else:
            raise InputError(f"unknown solver {solver!r}; choose 'panel' or 'xfoil'")
        (xu, cu), (xl, cl) = split_surfaces(x, cp)
        return cls(xu, cu, xl, cl, float(alpha_deg), float(mach), airfoil.name, shape=shape)

    @classmethod
    def from_file(
        cls, path: str | Path, alpha_deg: float | None = None, mach: float = 0.0
    ) -> TargetCp:
        """Read a target Cp file: ``x Cp`` per line (further columns allowed: Cp is the last).

        The angle of attack is ``alpha_deg``, or the one the file names in a comment or title
        line (see `header_alpha`: ``# alpha = 4``, ``# alfa: 4``, ``# ... alpha 4 deg`` as
        `to_file` writes it); given both ways, the two must agree within 1e-6 degrees.

        Two layouts are understood:

        - one block around the contour, as XFOIL's CPWR writes it (TE, upper surface, LE, lower
          surface, TE): the surfaces are split at the smallest x;
        - two blocks separated by a blank line or a comment line, one per surface, each in any x
          order: the first is the upper surface unless a comment line naming "lower" precedes it.

        Lines starting with ``#`` and non-numeric lines before the first number are skipped.

        The numbers must be a pressure distribution over the chord: x in chord fractions
        (within [-0.1, 1.1], from at most 0.1 to at least 0.9) and Cp at most `CP_MAX`. A file
        that looks like airfoil coordinates is refused, with a pointer to ``--target-airfoil``:
        a Lednicer header (a first line of two whole numbers, the points per surface), or a
        second column that spans at most half the x extent while the points trace a closed
        contour that `aerolab.airfoil.files.read` accepts (a pressure distribution spans about
        1 or more, from the stagnation point, Cp near 1, to the suction peak, and its curve
        around the contour is no airfoil shape).

        Raises
        ------
        InputError
            A file that cannot be read as text (see `aerolab.airfoil.files.read_lines`), a
            line that is not numbers (file and line named), fewer than 10 or more than
            `aerolab.airfoil.files.MAX_POINTS` points, NaN or inf, more than two blocks, a
            surface with fewer than 3 points, numbers out of the ranges above, a coordinate
            file, no angle of attack (neither given nor in the file), or an angle given both
            ways that disagree.
        """
        path = Path(path)
        lines = read_lines(path, "a target Cp file")
        alpha_deg = _file_alpha(path, lines, alpha_deg)
        blocks: list[list[tuple[float, float]]] = [[]]
        labels: list[str] = [""]
        rows: list[tuple[int, float, float]] = []  # (line, x, Cp) of every point
        first: list[float] | None = None
        for number, raw in enumerate(lines, start=1):
            line = raw.strip()
            if not line or line.startswith("#"):
                if blocks[-1]:
                    blocks.append([])
                    labels.append("")
                if line.startswith("#"):
                    labels[-1] += line.lower()
                continue
            parts = line.replace(",", " ").split()
            try:
                vals = [float(v) for v in parts]
            except ValueError:
                if not any(blocks):
                    labels[-1] += line.lower()
                    continue
                raise InputError(f"{path}, line {number}: expected 'x Cp', got {line!r}") from None
            if len(vals) < 2:
                raise InputError(f"{path}, line {number}: expected 'x Cp', got {line!r}")
            if not all(np.isfinite(vals)):
                raise InputError(f"{path}, line {number}: x and Cp must be finite")
            if first is None:
                first = vals
                if _lednicer_header(vals):
                    raise InputError(
                        f"{path}, line {number}: {line!r} looks like the header of a Lednicer "
                        "airfoil coordinate file (the points of each surface), not 'x Cp'; for "
                        f"the Cp of an airfoil file use --target-airfoil {path}"
                    )
            if len(rows) == MAX_POINTS:
                raise InputError(
                    f"{path}, line {number}: more than {MAX_POINTS} points; a target Cp file "
                    f"may have at most {MAX_POINTS}"
                )
            blocks[-1].append((vals[0], vals[-1]))
            rows.append((number, vals[0], vals[-1]))
        kept = [(b, lab) for b, lab in zip(blocks, labels, strict=True) if b]
        count = sum(len(b) for b, _ in kept)
        if count < 10:
            raise InputError(f"{path}: a target Cp needs at least 10 points, found {count}")
        if len(kept) > 2:
            raise InputError(
                f"{path}: {len(kept)} blocks of numbers; give one block around the contour or "
                "two blocks (upper and lower surface)"
            )
        _check_cp_numbers(path, np.array(rows), [len(b) for b, _ in kept])
        if len(kept) == 1:
            arr = np.array(kept[0][0])
            (xu, cu), (xl, cl) = split_surfaces(arr[:, 0], arr[:, 1])
        else:
            (first_block, lab1), (second, _) = kept
            if "lower" in lab1:
                first_block, second = second, first_block
            surf = []
            for b in (first_block, second):
                if len(b) < 3:
                    raise InputError(f"{path}: each surface needs at least 3 points")
                arr = np.array(sorted(b))
                surf.append((arr[:, 0], arr[:, 1]))
            (xu, cu), (xl, cl) = surf
        return cls(xu, cu, xl, cl, float(alpha_deg), float(mach), path.stem)

    def at(self, xs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Target Cp on the upper and lower surface at stations ``xs``."""
        return _interp(xs, self.x_upper, self.cp_upper), _interp(xs, self.x_lower, self.cp_lower)

    def to_file(self, path: str | Path) -> Path:
        """Write ``x Cp`` in XFOIL's CPWR order."""
        path = Path(path)
        x = np.concatenate([self.x_upper[::-1], self.x_lower[1:]])
        cp = np.concatenate([self.cp_upper[::-1], self.cp_lower[1:]])
        body = "\n".join(f"{a: .7f} {b: .7f}" for a, b in zip(x, cp, strict=True))
        path.write_text(f"# x Cp  target {self.name}, alpha {self.alpha_deg:g} deg\n{body}\n")
        return path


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
    """

    X: np.ndarray
    Y: np.ndarray
    cp: np.ndarray
    cl: np.ndarray
    cm: np.ndarray
    cd: np.ndarray | None = None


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
                errors.append(None)
            elif bad is None:
                errors.append(f"XFOIL returned {cps[0].size} Cp values for {xn.size} nodes")
            else:
                reason = res.reasons[bad] if res.reasons else res.message
                errors.append(f"XFOIL, alpha {alphas[bad]:g} deg: {reason}")
        values = PointValues(Xn, Yn, cp, cl, cm, cd if self.re is not None else None)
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
                up[i, j] = _interp(self.xs, xu, cu)
                lo[i, j] = _interp(self.xs, xl, cl)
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
            out[k] = _interp(xt, x[i::-1], y[i::-1]) - _interp(xt, x[i:], y[i:])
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


def rms_against(target: TargetCp, airfoil: Airfoil, xs: np.ndarray) -> float:
    """rms Cp difference of ``airfoil`` (panel solver, its own nodes) from ``target`` at ``xs``."""
    _, _, cp, _ = solve_arrays(airfoil.x, airfoil.y, target.alpha_deg, target.mach, chord=1.0)
    (xu, cu), (xl, cl) = split_surfaces(airfoil.x, cp[0, 0])
    tu, tl = target.at(xs)
    du, dl = _interp(xs, xu, cu) - tu, _interp(xs, xl, cl) - tl
    return float(np.sqrt(0.5 * (np.mean(du**2) + np.mean(dl**2))))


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


@dataclass(frozen=True, eq=False)
class DesignResult(Delegated):
    """The outcome of `design` (``success``, ``status`` and ``message`` are the optimizer's).

    Attributes
    ----------
    airfoil : Airfoil
        The designed shape.
    start : Airfoil
        The start shape (with its trailing edge closed when ``closed_te``).
    target : TargetCp
    rms_dcp : float
        Root mean square Cp difference at the stations (the square root of the mismatch).
    rms_dcp_start : float
    result : OptimizeResult
        The optimizer's result (x in the optimizer's variables, fun, nit, nfev, history ...).
    xs, cp_upper, cp_lower : ndarray
        Stations and the achieved Cp there.
    params : str
        The parameterization: its spec ("cst:8") or its class name.
    parameters, parameters_start : Parameters
        The design variables of the parameterization (``cst_upper_0`` ..., with bounds, scale and
        units) at the designed and at the start shape.
    solver : str
    method : str
    evaluations : int
        Objective evaluations with the design's solver, the preconditioning batch included when
        it used the same solver (the panel method).
    preconditioning_evaluations : int
        Panel solves of the preconditioning batch (0 without preconditioning).
    history_evaluations, history_rms : ndarray
        Convergence: evaluations so far and rms Cp difference (penalty included) at the start and
        after every iteration.
    wall_time : float
        Seconds, set-up included.
    points : tuple of DesignPoint
        Every design point (one for a single-point design; ``target``, ``cp_upper`` and
        ``cp_lower`` above are those of the first).
    constraints : tuple of dict
        The bounds of `Constraints` at the designed shape (`Constraints.report`), empty without.
    max_shape_error : float or None
        Largest distance of the designed contour from the target airfoil's
        (`aerolab.airfoil.geometry.shape_error`, chords), when the target is an airfoil's Cp.
    re : float or None
        Reynolds number of a viscous XFOIL design (None: inviscid).
    ncrit : float
        XFOIL's e^N factor of a viscous design.

    ``to_dict`` also gives ``failed_evaluations`` (how many evaluations failed) and
    ``failures`` (`failures`: their error texts, XFOIL's own words, with counts).
    """

    airfoil: Airfoil
    start: Airfoil
    target: TargetCp
    rms_dcp: float
    rms_dcp_start: float
    result: OptimizeResult
    xs: np.ndarray
    cp_upper: np.ndarray
    cp_lower: np.ndarray
    params: str
    parameters: Parameters
    parameters_start: Parameters
    solver: str
    method: str
    evaluations: int
    preconditioning_evaluations: int
    history_evaluations: np.ndarray
    history_rms: np.ndarray
    wall_time: float
    points: tuple[DesignPoint, ...] = ()
    constraints: tuple[dict[str, Any], ...] = ()
    max_shape_error: float | None = None
    re: float | None = None
    ncrit: float = 9.0

    @property
    def targets(self) -> tuple[TargetCp, ...]:
        """The targets of every design point."""
        return tuple(p.target for p in self.points) or (self.target,)

    @property
    def target_shape(self) -> Airfoil | None:
        """The target airfoil, when the target is an airfoil's Cp."""
        return self.target.shape

    @property
    def run(self) -> OptimizeResult:
        """The optimizer's run, whose ``success``, ``status`` and ``message`` the design reports."""
        return self.result

    @property
    def nfev(self) -> int:
        """Same as `evaluations`."""
        return self.evaluations

    def parameter_rows(self) -> list[dict[str, Any]]:
        """One dict per design variable: ``name``, ``start``, ``final``, ``lower``, ``upper``,
        ``units``."""
        return [
            {
                "name": name,
                "start": self.parameters_start[name].value,
                "final": p.value,
                "lower": p.lower,
                "upper": p.upper,
                "units": p.units,
            }
            for name, p in self.parameters.items()
        ]

    def failures(self) -> list[dict[str, Any]]:
        """The failed evaluations of the run, grouped by their error text (XFOIL's own words
        on a design it did not converge, or its timeout): ``[{"error", "count"}]``, the most
        frequent first."""
        counts: dict[str, int] = {}
        for text in self.result.evaluations.errors:
            counts[text] = counts.get(text, 0) + 1
        rows = sorted(counts.items(), key=lambda kv: -kv[1])
        return [{"error": text, "count": n} for text, n in rows]

    def evaluations_to(self, rms: float) -> int | None:
        """Evaluations needed to reach an rms Cp difference of ``rms`` (None: not reached)."""
        hit = np.flatnonzero(self.history_rms <= rms)
        return int(self.history_evaluations[hit[0]]) if hit.size else None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary: the contract's ``success``, ``status`` and ``message``, the design
        variables under ``parameters`` and the optimizer's full result under ``optimize``."""
        tu, tl = self.target.at(self.xs)
        return to_jsonable(
            {
                "rms_dcp": self.rms_dcp,
                "rms_dcp_start": self.rms_dcp_start,
                "evaluations": self.evaluations,
                "preconditioning_evaluations": self.preconditioning_evaluations,
                "iterations": int(self.result.nit),
                "wall_time": self.wall_time,
                "method": self.method,
                "success": self.success,
                "status": self.status,
                "message": self.message,
                "params": self.params,
                "parameters": self.parameter_rows(),
                "solver": self.solver,
                "re": self.re,
                "ncrit": self.ncrit if self.re is not None else None,
                "failed_evaluations": int(self.result.evaluations.failed),
                "failures": self.failures(),
                "alpha_deg": self.target.alpha_deg,
                "mach": self.target.mach,
                "target": self.target.name,
                "start": self.start.name,
                "te_gap": self.airfoil.te_gap,
                "max_thickness": self.airfoil.max_thickness,
                "history": {
                    "evaluations": self.history_evaluations,
                    "rms_dcp": self.history_rms,
                },
                "stations": self.xs,
                "cp_upper": self.cp_upper,
                "cp_lower": self.cp_lower,
                "target_cp_upper": tu,
                "target_cp_lower": tl,
                "airfoil_x": self.airfoil.x,
                "airfoil_y": self.airfoil.y,
                "alphas_deg": [t.alpha_deg for t in self.targets],
                "points": [p.to_dict() for p in self.points],
                "constraints": list(self.constraints),
                "max_shape_error": self.max_shape_error,
                "optimize": self.result.to_dict(),
            }
        )


@dataclass(frozen=True)
class _StopAt:
    """Callback: stop once the objective is at or below ``fun``."""

    fun: float

    def __call__(self, state: OptimizeResult) -> bool:
        return bool(state.fun <= self.fun)


def design(
    target: TargetCp | Sequence[TargetCp],
    start: Airfoil,
    params: str | tuple[Parameterization, np.ndarray] = "auto",
    method: str = "parqnm",
    executor: ExecutorLike = None,
    solver: str = "panel",
    journal: str | None = None,
    options: dict[str, Any] | None = None,
    n_panels: int = 160,
    min_thickness: float | np.ndarray = 0.0,
    closed_te: bool = False,
    precondition: bool = True,
    rms_goal: float | None = None,
    xs: np.ndarray | None = None,
    quiet: bool = True,
    journal_repair: bool = False,
    te_gap: float | None = None,
    weights: Sequence[float] | None = None,
    constraints: Constraints | None = None,
    re: float | None = None,
    ncrit: float = 9.0,
    xfoil_timeout: float = 30.0,
    xfoil_panels: int = 0,
) -> DesignResult:
    """Inverse design: the shape from ``start`` whose Cp best matches ``target``.

    Parameters
    ----------
    target : TargetCp or sequence of TargetCp
        The target Cp, or one per design point (see `CpMismatch`).
    start : Airfoil
    params : str or (parameterization, x0)
        "auto" (default): a CST-8 stage, then stages of smooth normal modes on its result
        solved by Levenberg-Marquardt (`aerolab.airfoil.refine.design_auto`; any realizable
        target to rms 2e-3 within 3000 evaluations); "cst:N" (N CST coefficients per surface
        fitted to ``start``), "hh:N" (N Hicks-Henne bumps per surface on ``start``), "nm:N"
        (N normal modes on ``start``, `NormalModes`), or a parameterization object with its
        start vector.
    method : str
        Any `aerolab.optimize.minimize` method: "parqnm" (default), "qnmdif".
    executor : None, int, str or Executor
        Where evaluations run (see `aerolab.optimize.minimize`): None in-process (each batch is
        one vectorized panel solve or one XFOIL process; with an executor, one per worker), an
        int for that many worker processes, a Dask scheduler address, or any
        `concurrent.futures.Executor`.
    solver : {"panel", "xfoil"}
    journal : path, optional
        Evaluation journal for resuming; bound to the problem (target, start, parameterization,
        solver, panels, stations, options...): a journal of another design is refused.
    options : dict, optional
        Optimizer options (``maxfev`` 800 and ``gtol`` 1e-9 unless given, ``line_points`` ...;
        with XFOIL ``fd_step`` 1e-3 and ``fd_floor`` 1e-4, as its Cp has 5 decimals).
        ``chunks_per_worker`` stays 1 with either solver: with XFOIL every further chunk is one
        more XFOIL start, which cost more than the load balance gained (measured on 2 workers:
        2 or 4 chunks per worker 5-15 % slower than 1).
    n_panels : int
        Panels of the design contours. A target from `TargetCp.from_airfoil` should be paneled
        with the same count (its ``n_panels``, 160 by default; the command line passes
        ``--panels`` to both): NACA 2412 on 120 or 320 panels differs from its Cp on 160 by
        rms 1.6e-3 and 5.8e-4, a floor of the design.
    min_thickness : float or ndarray
        Thickness floor of the penalty (see `CpMismatch`; 0: thickness kept positive).
    closed_te : bool
        Close the trailing edge of the design (the start shape is closed first, so every design
        has a sharp trailing edge): the same as ``te_gap=0``.
    precondition : bool
        Work in the sensitivity-scaled variables of `sensitivity_scaling` (one extra batch of
        ``2 n`` panel solves).
    rms_goal : float, optional
        Stop as soon as the rms Cp difference is at or below this.
    xs : ndarray, optional
        Stations of the mismatch (default `stations`).
    quiet : bool
        No progress bar.
    journal_repair : bool
        Keep the valid records of a journal with a bad line (see `aerolab.optimize.minimize`).
    te_gap : float, optional
        Trailing-edge gap of the designs (chord units): the start shape is given it
        (`Airfoil.set_te_gap`) before it is parameterized. Default: 0 with ``closed_te``, else
        the target airfoil's gap when the (first) target is an airfoil's Cp (`TargetCp.shape`),
        else the start's own.
    weights : sequence of float, optional
        Weight of each design point in the mismatch (default equal).
    constraints : Constraints, optional
        CL and CM bounds per design point and bounds on the largest thickness (quadratic
        penalty; `DesignResult.constraints` reports them at the designed shape).
    re : float, optional
        Reynolds number: design with XFOIL's viscous Cp (``solver="xfoil"``); the targets should
        come from `TargetCp.from_airfoil` with the same ``re``, ``ncrit`` and ``xfoil_panels``.
    ncrit : float
        XFOIL's e^N factor (viscous).
    xfoil_timeout : float
        Seconds one design may take in XFOIL at one angle (its per-point timeout; see
        `CpMismatch`).
    xfoil_panels : int
        XFOIL's node count for its own paneling of each design (see `CpMismatch`; 0: 160).

    Returns
    -------
    DesignResult
    """
    if isinstance(params, str) and params.strip().lower() == "auto":
        from aerolab.airfoil.refine import design_auto

        return design_auto(
            target,
            start,
            method=method,
            executor=executor,
            solver=solver,
            journal=journal,
            options=options,
            n_panels=n_panels,
            min_thickness=min_thickness,
            closed_te=closed_te,
            precondition=precondition,
            rms_goal=rms_goal,
            xs=xs,
            quiet=quiet,
            journal_repair=journal_repair,
            te_gap=te_gap,
            weights=weights,
            constraints=constraints,
            re=re,
            ncrit=ncrit,
            xfoil_timeout=xfoil_timeout,
            xfoil_panels=xfoil_panels,
        )
    t0 = time.perf_counter()
    points = tuple(target) if isinstance(target, list | tuple) else (target,)
    if not points:
        raise InputError("inverse design needs at least one target")
    target = points[0]
    gap = _design_te_gap(start, target, te_gap, closed_te)
    if gap is not None:
        start = start.set_te_gap(gap)
    if isinstance(params, str):
        param, x0 = parse_spec(params, start, n_panels=n_panels)
        label = params
    else:
        param, x0 = params
        label = type(param).__name__
        if (closed_te or te_gap == 0) and getattr(param, "te_thickness", 0.0) > 0:
            raise InputError("closed_te: the given CST has an open trailing edge")
    x0 = np.asarray(x0, dtype=float)
    base, v0 = param, x0
    xs = stations() if xs is None else np.asarray(xs, dtype=float)
    n_pre = 0
    if precondition:
        T = sensitivity_scaling(points, param, x0, xs, weights=weights)
        n_pre = 2 * x0.size
        param = Preconditioned(param, x0, T)
        x0 = np.zeros(x0.size)
    fun = CpMismatch(
        points,
        param,
        solver=solver,
        xs=xs,
        min_thickness=min_thickness,
        weights=None if weights is None else tuple(weights),
        constraints=constraints,
        xfoil_timeout=xfoil_timeout,
        re=re,
        ncrit=ncrit,
        xfoil_panels=xfoil_panels,
    )
    opts: dict[str, Any] = {"gtol": 1e-9, "maxfev": 800}
    if solver == "xfoil":
        # XFOIL writes Cp with 5 decimals: finite-difference steps well above that noise
        opts.update(fd_step=1e-3, fd_floor=1e-4)
    opts.update(options or {})
    res = minimize(
        fun,
        x0,
        method=method,
        executor=executor,
        vectorized=True,  # an executor gets one chunk of each batch per worker
        journal=journal,
        options=opts,
        callback=None if rms_goal is None else _StopAt(float(rms_goal) ** 2),
        quiet=quiet,
        journal_repair=journal_repair,
    )
    # the best and the start point in one solve (with XFOIL: one process, not four)
    try:
        solved = fun.solve(np.vstack([res.x, x0]))
    except DesignFailures as exc:  # XFOIL failed on the start (its point was flagged in the run)
        solved = exc.values
    cu, cl = fun.station_cp(solved)
    mis = np.sum(fun.residuals_of(cu, cl) ** 2, axis=1)
    rms, rms0 = (float(v) for v in np.sqrt(mis))
    f0 = float(mis[1] + fun.penalties(solved)[1])
    offset = n_pre if solver == "panel" else 0
    # evaluations so far: the start point, then the evaluator's count after each iteration
    counts = np.concatenate([[1], np.cumsum([int(rec.nfev) for rec in res.history])]) + offset
    values = np.sqrt(np.maximum([f0] + [float(rec.fun) for rec in res.history], 0.0))
    alphas = ", ".join(f"{p.alpha_deg:g}" for p in points)
    name = f"design ({start.name} to {target.name}, alpha {alphas})"
    v = param.to_base(res.x) if isinstance(param, Preconditioned) else np.asarray(res.x)
    designed = param.airfoil(res.x, name)
    designed_points = fun.points_of(solved, cu, cl)
    rows = fun.constraint_rows(solved)
    shape = target.shape
    return DesignResult(
        airfoil=designed,
        start=start,
        target=target,
        rms_dcp=rms,
        rms_dcp_start=rms0,
        result=res,
        xs=xs,
        cp_upper=cu[0, 0],
        cp_lower=cl[0, 0],
        params=label,
        parameters=base.parameters(v),
        parameters_start=base.parameters(v0),
        solver=solver,
        method=str(method).lower(),
        evaluations=int(res.nfev) + offset,
        preconditioning_evaluations=n_pre,
        history_evaluations=counts,
        history_rms=values,
        wall_time=time.perf_counter() - t0,
        points=designed_points,
        constraints=rows,
        max_shape_error=None if shape is None else shape_error(designed, shape),
        re=None if re is None else float(re),
        ncrit=float(ncrit),
    )


def _design_te_gap(
    start: Airfoil, target: TargetCp, te_gap: float | None, closed_te: bool
) -> float | None:
    """The trailing-edge gap to give the start (chord units), or None to keep its own."""
    if te_gap is not None:
        if not (np.isfinite(te_gap) and 0.0 <= te_gap < 0.1):
            raise InputError(f"te_gap must be in [0, 0.1) chords, got {te_gap}")
        gap = float(te_gap)
    elif closed_te:
        gap = 0.0
    elif target.shape is not None:
        # the distance between the trailing-edge points in chords (`Airfoil.te_gap`); a CST
        # design puts both at x = 1, so its gap is this distance
        gap = float(target.shape.te_gap / target.shape.chord)
    else:
        return None
    # a gap within 1e-6 chord of the start's is the same gap: the start is kept as it is
    return None if abs(start.te_gap / start.chord - gap) < 1e-6 else gap
