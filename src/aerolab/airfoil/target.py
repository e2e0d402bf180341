"""Target pressure distributions of inverse design: `TargetCp`, from an airfoil (panel solver or
XFOIL, on the designs' paneling rule) or from a file of ``x Cp`` lines, and the common x stations
(`stations`) at which designs are compared with it."""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from aerolab.airfoil import xfoil
from aerolab.airfoil.files import MAX_POINTS, checked_contour, read_lines
from aerolab.airfoil.geometry import Airfoil
from aerolab.airfoil.panel import solve_arrays
from aerolab.errors import EvaluationError, InputError


def split_surfaces(
    x: np.ndarray, cp: np.ndarray
) -> tuple[tuple[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]:
    """Upper and lower (x, cp), each from the leading edge (smallest x) to the trailing edge."""
    x, cp = np.asarray(x, dtype=float), np.asarray(cp, dtype=float)
    i = int(np.argmin(x))
    xu, cu = x[i::-1], cp[i::-1]
    xl, cl = x[i:], cp[i:]
    return (xu, cu), (xl, cl)


def interp_sorted(xs: np.ndarray, x: np.ndarray, c: np.ndarray) -> np.ndarray:
    """``c(x)`` interpolated linearly at ``xs``, ``x`` in any order."""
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
    transition : (float, float) or None
        Free transition x/c on the upper and lower surface of a viscous target from an airfoil
        (XFOIL's), None otherwise. Not part of the problem's identity: the refinement of a
        viscous design uses it to know where the target's Cp jumps (`refine.transition_weights`).
    """

    x_upper: np.ndarray
    cp_upper: np.ndarray
    x_lower: np.ndarray
    cp_lower: np.ndarray
    alpha_deg: float
    mach: float = 0.0
    name: str = "target"
    shape: Airfoil | None = field(default=None, compare=False, repr=False)
    transition: tuple[float, float] | None = field(default=None, compare=False, repr=False)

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
        shape, transition = airfoil, None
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
                retry=True,  # as the designs (CpMismatch): a stalled viscous point again
            )
            if not res.converged[0] or res.cp is None or res.cp[0] is None:
                raise EvaluationError(
                    f"XFOIL gave no Cp for the target {airfoil.name}: {res.reasons[0]}"
                )
            x, cp = res.x, res.cp[0]
            if re is not None:
                transition = (float(res.xtr_top[0]), float(res.xtr_bottom[0]))
        elif solver == "panel":
            if re is not None:
                raise InputError("a viscous target (re) needs solver='xfoil'")
            _, _, cpa, _ = solve_arrays(airfoil.x, airfoil.y, alpha_deg, mach, chord=1.0)
            x, cp = airfoil.x, cpa[0, 0]
        else:
            raise InputError(f"unknown solver {solver!r}; choose 'panel' or 'xfoil'")
        (xu, cu), (xl, cl) = split_surfaces(x, cp)
        name = airfoil.name
        return cls(xu, cu, xl, cl, float(alpha_deg), float(mach), name, shape, transition)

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
        return interp_sorted(xs, self.x_upper, self.cp_upper), interp_sorted(
            xs, self.x_lower, self.cp_lower
        )

    def to_file(self, path: str | Path) -> Path:
        """Write ``x Cp`` in XFOIL's CPWR order."""
        path = Path(path)
        x = np.concatenate([self.x_upper[::-1], self.x_lower[1:]])
        cp = np.concatenate([self.cp_upper[::-1], self.cp_lower[1:]])
        body = "\n".join(f"{a: .7f} {b: .7f}" for a, b in zip(x, cp, strict=True))
        path.write_text(f"# x Cp  target {self.name}, alpha {self.alpha_deg:g} deg\n{body}\n")
        return path
