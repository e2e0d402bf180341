"""The airfoil study of the source paper: design an airfoil to the pressure distribution of a known
shape, with the parallel PARQNM against the sequential QNMDIF baseline.

Start NACA 0012, target the Cp of the exact NACA 2412 at 4 degrees, `design`'s default
parameterization, the inviscid panel solver. The rms Cp difference and the largest distance of
the designed contour from the exact NACA 2412 are reported for each run.

PARQNM evaluates each gradient (2n points) and each line search (k points) as one batch, on the
machine's cores by default; QNMDIF asks for one point at a time (forward differences, central
ones when a direction fails, a line minimization by parabolic interpolation). A warm-up, timed
on its own, compiles the kernels and starts the pool before either timed run. The report gives
the *measured* wall time on this machine and the *modelled* time of the paper's setting: 2n
processors and a solver of T seconds a run, rounds x T, where the *rounds* are the solver runs
one after the other on the critical path (for the sequential QNMDIF every evaluation is a
round; for PARQNM every batch of up to 2n points).

`run_design` is one design run from command-line style inputs (``aerolab airfoil design``); the
figures and run directories are drawn by `aerolab.report.airfoil`.
"""

from __future__ import annotations

import contextlib
import dataclasses
import logging
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from aerolab.airfoil import Airfoil, naca, xfoil
from aerolab.airfoil.geometry import shape_error
from aerolab.airfoil.inverse import Constraints, DesignResult, TargetCp, design, rms_against
from aerolab.airfoil.naca import parse
from aerolab.airfoil.panel import ALPHA_RANGE
from aerolab.errors import InputError
from aerolab.optimize.executors import max_workers, process_pool
from aerolab.report.airfoil import (
    constraints_table,
    convergence_figure,
    cp_figure,
    cp_grid_figure,
    parameters_table,
    point_file_name,
    points_table,
    shapes_figure,
    study_times_figure,
    surfaces_table,
)
from aerolab.report.rundir import Figure, prepare_run_directory, write_run_directory
from aerolab.results import Result, Status
from aerolab.serialize import to_jsonable
from aerolab.studies.airfoil_analysis import (
    check_alpha,
    check_mach,
    check_panels,
    check_range,
    load_airfoil,
    require_xfoil,
)

logger = logging.getLogger(__name__)

GOAL = 1e-3
#: Largest evaluation budget (``--maxfev``): the study needs 345; 100,000 are hours with XFOIL
#: and a journal of some 100 MB.
MAX_MAXFEV = 100_000
#: Largest thickness floor (``--min-thickness``), in chord units: half a chord, no airfoil.
MAX_MIN_THICKNESS = 0.5
#: Most design points (``--alpha`` angles) of one design: each adds a Cp interpolation per
#: design and a row of residuals; 20 angles cover any polar a designer matches at once.
MAX_DESIGN_POINTS = 20
#: Largest trailing-edge gap (``--te-gap``), chord units: 10 % of the chord is a cut-off section.
MAX_TE_GAP = 0.1


# ----------------------------------------------------------------------------- one design
def write_design(run: DesignResult, out: str | Path, summary: dict[str, Any]) -> Path:
    """Run directory of one design: ``designed.dat``, ``cp.png`` (target and achieved Cp with
    the difference below; of every design point side by side for several),
    ``cp_alpha4.png`` ... (one per design point, several points only), ``shapes.png`` (start,
    target airfoil when known, designed), ``convergence.png``, ``result.json`` (``summary``
    plus the run's arrays and its design parameters), ``report.html`` (the summary, the design
    points, the remaining dCp per surface, the constraints, the figures and the design
    parameters)."""
    out = prepare_run_directory(out)
    run.airfoil.to_file(out / "designed.dat")
    label = run.method.upper()
    runs = {label: run}
    headers = ["quantity", "value"]
    rows = [[k, v] for k, v in summary.items() if not isinstance(v, list | dict)]
    several = len(run.points) > 1
    shapes = (
        "Start, target and designed shapes" if run.target_shape else "Start and designed shapes"
    )
    figures = [
        Figure(
            "cp.png",
            "Target and achieved Cp at every design point, dCp = achieved - target below"
            if several
            else "Target and achieved Cp, dCp = achieved - target below",
            cp_grid_figure(run) if several else cp_figure(runs),
        ),
    ]
    if several:
        figures += [
            Figure(
                point_file_name(p.alpha_deg), f"Cp at alpha {p.alpha_deg:g} deg", cp_figure(runs, k)
            )
            for k, p in enumerate(run.points)
        ]
    figures += [
        Figure("shapes.png", shapes, shapes_figure(runs, run.target_shape)),
        Figure("convergence.png", "rms Cp difference", convergence_figure(runs, GOAL)),
    ]
    sections = [points_table(run), surfaces_table(run)]
    if run.constraints:
        sections.append(constraints_table(run))
    alphas = ", ".join(f"{p.alpha_deg:g}" for p in run.points) or f"{run.target.alpha_deg:g}"
    shape = (
        ""
        if run.max_shape_error is None
        else f" Largest distance from the target airfoil: {run.max_shape_error:.3g} chord."
    )
    return write_run_directory(
        out,
        f"aerolab airfoil design: {run.start.name} to the Cp of {run.target.name}",
        {**summary, "run": run.to_dict()},
        headers,
        rows,
        notes=f"Designed coordinates: designed.dat. {run.params} parameterization, "
        f"{run.solver} solver, alpha {alphas} deg, Mach {run.target.mach:g}"
        + ("" if run.re is None else f", Re {run.re:g}, Ncrit {run.ncrit:g} (viscous)")
        + f".{shape}{_failed_note(run)}",
        sections=[*sections, *figures, parameters_table(runs)],  # the tables before the figures
    )


def _failed_note(run: DesignResult) -> str:
    """A sentence on the failed evaluations of a run ("" when none failed)."""
    failed = int(run.result.evaluations.failed)
    if not failed:
        return ""
    rows = run.failures()
    if not rows:
        return f" {failed} evaluations failed."
    return (
        f" {failed} evaluations failed (most often, {rows[0]['count']} times: {rows[0]['error']})."
    )


def _is_file(name: str | Path | None) -> bool:
    if name is None:
        return False
    try:
        return Path(name).exists()
    except (OSError, ValueError):  # a name too long, a NUL byte: no file of that name
        return False


def _need_alpha(alpha: float | None) -> float:
    if alpha is None:
        raise InputError("--alpha is needed: the target is an airfoil, whose Cp needs an angle")
    return alpha


def _targets(
    target: str | Path | list | tuple | None,
    target_airfoil: str | None,
    alphas: list[float],
    mach: float,
    panels: int,
    viscous: dict[str, Any] | None = None,
) -> list[TargetCp]:
    """One target per design point: the Cp of the target airfoil at every angle, or one Cp file
    per angle (each file's angle from ``alphas`` or from its header, checked to agree).

    With ``viscous`` (``re``, ``ncrit``, ``timeout``) an airfoil's Cp is its XFOIL viscous Cp on
    XFOIL's own paneling with ``panels`` nodes, the node rule of the designs."""
    specs = [target] if target is None or isinstance(target, str | Path) else list(target)
    if target_airfoil or (len(specs) == 1 and not _is_file(specs[0])):
        if not alphas:
            _need_alpha(None)
        if target_airfoil:  # read the file once, at every angle
            shape = Airfoil.from_file(target_airfoil)
        else:
            try:
                parse(str(specs[0]))
            except InputError:
                raise InputError(
                    f"--target {specs[0]!r} is neither a Cp file (there is no such file) nor a "
                    "NACA designation"
                ) from None
            shape = load_airfoil(str(specs[0]), panels)
        if viscous is None:
            goals = [TargetCp.from_airfoil(shape, a, mach, n_panels=panels) for a in alphas]
        else:
            goals = [
                TargetCp.from_airfoil(
                    shape, a, mach, solver="xfoil", xfoil_panels=panels, **viscous
                )
                for a in alphas
            ]
    else:
        for spec in specs:
            if not _is_file(spec):
                raise InputError(
                    f"--target {spec!r}: no such Cp file (several targets are Cp files, one "
                    "per angle of attack)"
                )
        if alphas and len(alphas) != len(specs):
            raise InputError(
                f"--target: {len(specs)} Cp file{'s' if len(specs) > 1 else ''} for "
                f"{len(alphas)} angle{'s' if len(alphas) > 1 else ''} (--alpha); give one Cp "
                "file per angle"
            )
        goals = [
            TargetCp.from_file(spec, alphas[k] if alphas else None, mach)
            for k, spec in enumerate(specs)
        ]
    seen: dict[float, int] = {}
    for k, g in enumerate(goals):
        if g.alpha_deg in seen:
            raise InputError(
                f"--alpha: design points {seen[g.alpha_deg] + 1} and {k + 1} are both at "
                f"{g.alpha_deg:g} deg; each design point needs its own angle"
            )
        seen[g.alpha_deg] = k
        check_alpha(g.alpha_deg)
    return goals


def constraints_from_options(
    cl_min: Any = None,
    cl_max: Any = None,
    cm_min: Any = None,
    cm_max: Any = None,
    min_max_thickness: float | None = None,
    max_max_thickness: float | None = None,
    n_points: int = 1,
) -> Constraints | None:
    """The `Constraints` of the command-line bounds (None when none is given), each checked:
    CL within [-10, 10], CM within [-2, 2], thickness within [0, 0.5) chords, one value or one
    per design point."""
    given = False
    for name, values, lim in (
        ("--cl-min", cl_min, 10.0),
        ("--cl-max", cl_max, 10.0),
        ("--cm-min", cm_min, 2.0),
        ("--cm-max", cm_max, 2.0),
    ):
        if values is None:
            continue
        given = True
        vals = list(values) if isinstance(values, list | tuple) else [values]
        if len(vals) not in (1, n_points):
            raise InputError(
                f"{name}: {len(vals)} values for {n_points} design points (give one, or one "
                "per angle)"
            )
        for v in vals:
            check_range(name, v, -lim, lim, why="a coefficient")
    for name, value in (
        ("--min-max-thickness", min_max_thickness),
        ("--max-max-thickness", max_max_thickness),
    ):
        if value is not None:
            given = True
            check_range(name, value, 0.0, MAX_MIN_THICKNESS, high_open=True, why="chord units")
    if not given:
        return None
    try:
        out = Constraints(cl_min, cl_max, cm_min, cm_max, min_max_thickness, max_max_thickness)
        out.check(n_points)
    except InputError as exc:
        raise InputError(f"--{exc}") from None
    return out


def check_maxfev(maxfev: int) -> None:
    """`InputError` unless ``--maxfev`` is a whole number from 1 to `MAX_MAXFEV`."""
    if isinstance(maxfev, bool) or not isinstance(maxfev, int) or not 1 <= maxfev <= MAX_MAXFEV:
        raise InputError(f"--maxfev must be a whole number from 1 to {MAX_MAXFEV}, got {maxfev}")


def check_out(out: str | Path) -> None:
    """`InputError` when the run directory ``--out`` is empty (it would be the current one)."""
    if not str(out).strip():
        raise InputError("--out: the run directory name is empty")


def check_options(
    out: str | Path,
    alpha_deg: float | list[float] | None,
    mach: float,
    panels: int,
    solver: str,
    maxfev: int | None,
    **options: Any,
) -> None:
    """The checks of `run_design`'s options, before anything is computed (`InputError` naming
    the option and its range)."""
    check_out(out)
    alphas = [] if alpha_deg is None else list(np.atleast_1d(np.asarray(alpha_deg, dtype=float)))
    if len(alphas) > MAX_DESIGN_POINTS:
        raise InputError(
            f"--alpha: {len(alphas)} angles; a design matches at most {MAX_DESIGN_POINTS} "
            "design points"
        )
    for a in alphas:
        check_alpha(float(a))
    check_mach(mach)
    if solver not in ("panel", "xfoil"):
        raise InputError(f"--solver must be 'panel' or 'xfoil', got {solver!r}")
    check_panels(panels, solver)
    if maxfev is not None:
        check_maxfev(maxfev)
    if options.get("rms_goal") is not None:
        check_range("--rms-goal", options["rms_goal"], 0.0, 10.0, why="an rms Cp difference")
    if "min_thickness" in options:
        check_range(
            "--min-thickness",
            options["min_thickness"],
            0.0,
            MAX_MIN_THICKNESS,
            high_open=True,
            why="chord units",
        )
    if options.get("te_gap") is not None:
        check_range(
            "--te-gap", options["te_gap"], 0.0, MAX_TE_GAP, high_open=True, why="chord units"
        )
        if options.get("closed_te") and options["te_gap"] != 0:
            raise InputError(
                "--closed-te is --te-gap 0; it contradicts --te-gap " + f"{options['te_gap']:g}"
            )
    if options.get("weights") is not None:
        weights = list(options["weights"])
        for w in weights:
            check_range("--weights", w, 0.0, 1e6, why="a design point's share")
        if not sum(weights) > 0:
            raise InputError("--weights: at least one design point needs a positive weight")


#: Longest XFOIL per-point timeout (``--timeout``), in seconds: an hour; a viscous point takes
#: some 30-100 ms.
MAX_TIMEOUT = 3600.0


def check_viscous(solver: str, re: float | None, ncrit: float, timeout: float) -> None:
    """The checks of ``--re``, ``--ncrit`` and ``--timeout`` (`InputError` naming the option)."""
    if re is not None:
        if solver != "xfoil":
            raise InputError("--re needs --solver xfoil (the panel method is inviscid)")
        low, high = xfoil.RE_RANGE
        check_range("--re", re, low, high, why="XFOIL's boundary-layer model")
    check_range(
        "--ncrit", ncrit, 0.0, xfoil.NCRIT_MAX, low_open=True, why="the e^N transition factor"
    )
    check_range(
        "--timeout", timeout, 0.0, MAX_TIMEOUT, low_open=True, why="seconds per XFOIL point"
    )


def run_design(
    start: str,
    target: str | list[str] | None,
    alpha_deg: float | list[float] | None,
    out: str | Path,
    *,
    target_airfoil: str | None = None,
    mach: float = 0.0,
    panels: int = 160,
    solver: str = "panel",
    maxfev: int | None = None,
    quiet: bool = False,
    re: float | None = None,
    ncrit: float = 9.0,
    timeout: float = 30.0,
    **options: Any,
) -> tuple[DesignResult, dict[str, Any], Path]:
    """One inverse design (``aerolab airfoil design``) and its run directory ``out``.

    ``start`` is a NACA designation or an airfoil file; the target is the Cp of ``target`` (a
    NACA designation, a Cp file, or a list of Cp files, one per angle) or of the airfoil file
    ``target_airfoil`` at ``alpha_deg`` (one angle or a list: one design point each; a Cp file
    may name its angle instead, see `aerolab.airfoil.inverse.TargetCp.from_file`).
    ``options`` go to `aerolab.airfoil.inverse.design` (``params``, ``method``, ``executor``,
    ``journal``, ``journal_repair``, ``min_thickness``, ``closed_te``, ``te_gap``,
    ``precondition``, ``rms_goal``, ``weights``), except the bounds ``cl_min``, ``cl_max``,
    ``cm_min``, ``cm_max``, ``min_max_thickness`` and ``max_max_thickness``, which become its
    `Constraints`. With ``re`` (and ``ncrit``) the design uses XFOIL's viscous Cp, and a target
    airfoil's Cp is its XFOIL viscous Cp on the same paneling (XFOIL's PANE with ``panels``
    nodes); ``timeout`` is XFOIL's per-point limit in seconds. Returns the result, the summary
    (the ``--json`` keys) and the report path.
    """
    bounds = {
        k: options.pop(k, None)
        for k in (
            "cl_min",
            "cl_max",
            "cm_min",
            "cm_max",
            "min_max_thickness",
            "max_max_thickness",
        )
    }
    check_options(out, alpha_deg, mach, panels, solver, maxfev, **options)
    check_viscous(solver, re, ncrit, timeout)
    alphas = [] if alpha_deg is None else [float(a) for a in np.atleast_1d(alpha_deg)]
    executor = options.get("executor")
    if isinstance(executor, int) and executor < 1:
        raise InputError(f"--workers must be at least 1, got {executor}")
    if isinstance(executor, str) and not executor.startswith(("tcp://", "tls://")):
        raise InputError(
            f"--executor must be a Dask address tcp://HOST:PORT or tls://HOST:PORT, got {executor}"
        )
    first = load_airfoil(start, panels)
    if solver == "xfoil":
        require_xfoil()
    viscous = None if re is None else {"re": re, "ncrit": ncrit, "timeout": timeout}
    goals = _targets(target, target_airfoil, alphas, mach, panels, viscous)
    goal = goals[0]
    n_points = len(goals)
    if options.get("weights") is not None and len(options["weights"]) != n_points:
        raise InputError(
            f"--weights: {len(options['weights'])} values for {n_points} design points (one per "
            "angle)"
        )
    constraints = constraints_from_options(**bounds, n_points=n_points)
    alphas = [g.alpha_deg for g in goals]
    if solver == "xfoil":
        require_xfoil()
    prepare_run_directory(out)  # a name that cannot be a folder fails now, not after the run
    for a in alphas:
        if abs(a) > ALPHA_RANGE:
            logger.warning(
                "--alpha %g: beyond +-%g deg the inviscid %s solution that the target and the "
                "designs share does not apply to a real section (no stall in the model); the "
                "design matches it all the same",
                a,
                ALPHA_RANGE,
                solver,
            )
    run = design(
        goals,
        first,
        solver=solver,
        options=None if maxfev is None else {"maxfev": maxfev},
        n_panels=panels,
        quiet=quiet,
        constraints=constraints,
        re=re,
        ncrit=ncrit,
        xfoil_timeout=timeout,
        xfoil_panels=panels if re is not None else 0,
        **options,
    )
    summary = {
        "rms_dcp": run.rms_dcp,
        "rms_dcp_start": run.rms_dcp_start,
        "evaluations": run.evaluations,
        "iterations": int(run.result.nit),
        "wall_time": run.wall_time,
        "method": run.method,
        "params": run.params,
        "solver": run.solver,
        "re": re,
        "ncrit": ncrit if re is not None else None,
        "failed_evaluations": int(run.result.evaluations.failed),
        "failures": run.failures(),
        "alpha_deg": alphas[0] if n_points == 1 else alphas,
        "mach": mach,
        "start": first.name,
        "target": goal.name if n_points == 1 else [g.name for g in goals],
        "message": run.message,
        "success": run.success,
        "status": int(run.status),
        "te_gap": run.airfoil.te_gap,
        "max_thickness": run.airfoil.max_thickness,
        "designed": str(Path(out) / "designed.dat"),
        "points": [p.summary() for p in run.points],
        "max_shape_error": run.max_shape_error,
        "constraints": list(run.constraints),
    }
    return run, summary, write_design(run, out, summary)


# ----------------------------------------------------------------------------- the study
#: The study's rms Cp goal: a realizable target matched (issue 10's goal on exact sections).
STUDY_GOAL = 2e-3
#: Default of ``--solver-seconds``: the modelled cost of one solver run in the paper's setting.
SOLVER_SECONDS = 60.0
#: Largest ``--solver-seconds``: a day per solver run.
MAX_SOLVER_SECONDS = 86_400.0
#: Evaluation budgets of the warm-up designs (PARQNM: its first batch and a line search).
_WARMUP_MAXFEV = {"parqnm": 60, "qnmdif": 20}


def default_workers() -> int:
    """PARQNM's processes in the study: the machine's cores when there is more than one, else 0
    (its batches vectorized in this process)."""
    cores = os.cpu_count() or 1
    return cores if cores > 1 else 0


def check_workers(workers: int) -> None:
    """`InputError` unless the study's ``--workers`` is a whole number from 0 to the pool's
    largest size (0 or 1: PARQNM's batches vectorized in this process)."""
    top = max_workers()
    if isinstance(workers, bool) or not isinstance(workers, int) or not 0 <= workers <= top:
        raise InputError(
            f"--workers must be a whole number from 0 to {top} (0 or 1: in this process), "
            f"got {workers}"
        )


def check_solver_seconds(seconds: float) -> None:
    """`InputError` unless ``--solver-seconds`` is positive and at most a day."""
    check_range(
        "--solver-seconds",
        seconds,
        0.0,
        MAX_SOLVER_SECONDS,
        low_open=True,
        why="seconds of one solver run in the modelled setting",
    )


@dataclass(frozen=True)
class StudyRow:
    """One row of the study's comparison table (see `StudyResult.table`).

    ``wall_time`` is measured on this machine; ``modelled_time`` is ``rounds`` times the
    modelled seconds of a solver run, with 2n processors (the paper's setting).
    """

    label: str
    iterations: int
    evaluations: int
    rounds: int
    evaluations_to_goal: int | None
    wall_time: float
    rms_dcp: float
    rms_dcp_exact: float
    modelled_time: float = float("nan")
    max_shape_error: float = float("nan")


@dataclass(frozen=True, eq=False)
class StudyResult(Result):
    """Both runs of the study, with the comparison table.

    ``success`` when both runs met a convergence criterion; ``status`` is the first run's that
    did not (else `Status.SUCCESS`); ``message`` gives each run's. ``warmup_seconds`` is the
    time of the warm-up before the timed runs (kernels compiled or loaded, the pool started),
    ``solver_seconds`` the modelled time of one solver run, ``processors`` the modelled
    processor count (2n).
    """

    rows: tuple[StudyRow, ...]
    runs: dict[str, DesignResult]
    target_shape: Airfoil
    workers: int | None
    wall_time: float
    warmup_seconds: float = 0.0
    solver_seconds: float = SOLVER_SECONDS
    processors: int = 0

    @property
    def success(self) -> bool:
        return all(r.success for r in self.runs.values())

    @property
    def status(self) -> Status:
        return next((r.status for r in self.runs.values() if not r.success), Status.SUCCESS)

    @property
    def message(self) -> str:
        return "; ".join(f"{label}: {r.message}" for label, r in self.runs.items())

    def table(self) -> tuple[list[str], list[list[Any]]]:
        headers = [
            "method",
            "iterations",
            "evaluations",
            f"evals to rms {STUDY_GOAL:g}",
            f"rounds ({self.processors} procs)",
            "measured wall time [s]",
            f"modelled time [s] ({self.processors} procs, {self.solver_seconds:g} s a run)",
            "rms dCp",
            "max shape error [c]",
        ]
        rows = [
            [
                r.label,
                r.iterations,
                r.evaluations,
                "-" if r.evaluations_to_goal is None else r.evaluations_to_goal,
                r.rounds,
                r.wall_time,
                r.modelled_time,
                r.rms_dcp,
                r.max_shape_error,
            ]
            for r in self.rows
        ]
        return headers, rows

    def summary(self) -> list[str]:
        """The lines printed under the table: what is measured, what is modelled."""
        par, seq = self.rows
        where = (
            f"on {self.workers} worker processes"
            if self.workers and self.workers > 1
            else "with its batches vectorized in this process"
        )
        hours = [r.modelled_time / 3600.0 for r in self.rows]
        what = (
            f"Numba kernels compiled or loaded here and in the {self.workers} workers, the pool "
            "started"
            if self.workers and self.workers > 1
            else "Numba kernels compiled or loaded"
        )
        return [
            f"Warm-up ({what}): {self.warmup_seconds:.2f} s, outside both timed runs.",
            f"Measured on this machine ({os.cpu_count()} cores): the wall time of each run; "
            f"PARQNM ran {where}, QNMDIF one point at a time in this process"
            f"{_refinement_note(self.runs)}. PARQNM took "
            f"{par.wall_time / seq.wall_time:.2f} of QNMDIF's wall time.",
            f"Modelled, the paper's setting: {self.processors} processors (2n) and a solver of "
            f"{self.solver_seconds:g} s a run; modelled time = rounds x {self.solver_seconds:g} s "
            f"(a round: one solver run on the critical path; QNMDIF: every evaluation; PARQNM: "
            f"every batch of up to {self.processors} points). PARQNM {hours[0]:.2f} h against "
            f"QNMDIF {hours[1]:.2f} h ({par.rounds / seq.rounds:.3f} of the time).",
        ]

    def to_dict(self) -> dict[str, Any]:
        par, seq = self.rows
        return to_jsonable(
            {
                "study": "NACA 0012 to the Cp of the exact NACA 2412, alpha 4 deg, inviscid "
                f"panel solver, parameterization {par_params(self)}",
                "goal_rms_dcp": STUDY_GOAL,
                "workers": self.workers,
                "cores": os.cpu_count(),
                "warmup_seconds": self.warmup_seconds,
                "solver_seconds": self.solver_seconds,
                "processors": self.processors,
                "rounds_ratio": par.rounds / seq.rounds,
                "measured_ratio": par.wall_time / seq.wall_time,
                "modelled_time": {r.label: r.modelled_time for r in self.rows},
                "measured_columns": ["wall_time"],
                "modelled_columns": ["modelled_time"],
                "wall_time": self.wall_time,
                "rows": [dataclasses.asdict(r) for r in self.rows],
                "runs": {k: v.to_dict() for k, v in self.runs.items()},
                "success": self.success,
                "status": self.status,
                "message": self.message,
            }
        )


def par_params(study: StudyResult) -> str:
    """The parameterization label of the study's runs (``design``'s default)."""
    return next(iter(study.runs.values())).params


def rounds(run: DesignResult, sequential: bool, processors: int | None = None) -> int:
    """Solver runs on the critical path with ``processors`` processors (default 2n, n the
    run's variables): every evaluation for the sequential QNMDIF; for PARQNM, each batch takes
    ``ceil(points / processors)`` rounds (its first batch has 2n + 1 points: two on 2n
    processors), plus one for the preconditioning batch of 2n panel solves."""
    if sequential:
        return run.evaluations
    if processors is None:
        processors = 2 * int(np.asarray(run.result.x).size)
    batches = run.result.evaluations.batch_computed
    count = sum(-(-int(c) // processors) for c in batches if c > 0)
    return count + (1 if run.preconditioning_evaluations and run.solver == "panel" else 0)


def _refinement_note(runs: dict[str, DesignResult]) -> str:
    """What the text says of a params="auto" refinement stage."""
    if not any(r.params == "auto" and "+lm" in r.method for r in runs.values()):
        return ""
    return (
        " (its CST stage; the normal-mode refinement of params auto that follows is the same "
        "Levenberg-Marquardt in both runs, its points asked for in batches by PARQNM and one "
        "at a time by QNMDIF)"
    )


def run(
    workers: int | None = None,
    maxfev: int = 800,
    quiet: bool = True,
    solver_seconds: float = SOLVER_SECONDS,
) -> StudyResult:
    """Run the study: PARQNM on ``workers`` processes (None: `default_workers`; 0 or 1: its
    batches vectorized in this process) against QNMDIF, one point at a time in this process.

    The target is the Cp of the exact NACA 2412 at 4 degrees; the parameterization is
    `design`'s default. A warm-up comes first, timed on its own: short designs with both
    methods compile (or load) the Numba kernels here and in every worker, and start the pool,
    which both timed runs then use as they are.
    """
    check_maxfev(maxfev)
    workers = default_workers() if workers is None else workers
    check_workers(workers)
    check_solver_seconds(solver_seconds)
    t0 = time.perf_counter()
    start = naca("0012")
    target_shape = naca("2412")
    target = TargetCp.from_airfoil(target_shape, 4.0)
    options = {"maxfev": maxfev}
    par_label = f"PARQNM ({workers} processes)" if workers > 1 else "PARQNM (in-process)"
    labels = {"parqnm": par_label, "qnmdif": "QNMDIF (serial)"}
    with contextlib.ExitStack() as stack:
        pool = stack.enter_context(process_pool(workers)) if workers > 1 else None
        where = {"parqnm": pool, "qnmdif": None}
        w0 = time.perf_counter()
        for method, budget in _WARMUP_MAXFEV.items():
            design(
                target,
                start,
                method=method,
                executor=where[method],
                options={"maxfev": budget},
                quiet=True,
            )
        warmup = time.perf_counter() - w0
        runs = {
            labels[m]: design(
                target, start, method=m, executor=where[m], options=options, quiet=quiet
            )
            for m in ("parqnm", "qnmdif")
        }
    processors = 2 * int(np.asarray(runs[par_label].result.x).size)
    rows = []
    for label, r in runs.items():
        n_rounds = rounds(r, label.startswith("QNMDIF"), processors)
        rows.append(
            StudyRow(
                label,
                int(r.result.nit),
                r.evaluations,
                n_rounds,
                r.evaluations_to(STUDY_GOAL),
                r.wall_time,
                r.rms_dcp,
                rms_against(target, r.airfoil, r.xs),
                n_rounds * float(solver_seconds),
                shape_error(r.airfoil, target_shape),
            )
        )
    return StudyResult(
        tuple(rows),
        runs,
        target_shape,
        workers,
        time.perf_counter() - t0,
        warmup,
        float(solver_seconds),
        processors,
    )


def write(study: StudyResult, out: str | Path) -> Path:
    """Write the study's run directory; returns the report path."""
    out = prepare_run_directory(out)
    for label, r in study.runs.items():
        r.airfoil.to_file(out / f"designed-{label.split()[0].lower()}.dat")
    headers, rows = study.table()
    notes = (
        "NACA 0012 designed to the Cp of the exact NACA 2412 at 4 deg, inviscid panel solver, "
        f"parameterization {par_params(study)}. " + " ".join(study.summary()) + " The last "
        "column is the largest distance of the designed contour from the exact NACA 2412, in "
        "chords."
    )
    return write_run_directory(
        out,
        "aerolab airfoil study: PARQNM against QNMDIF (inverse design to a target Cp)",
        study.to_dict(),
        headers,
        rows,
        [
            Figure("cp.png", "Target and achieved Cp", cp_figure(study.runs)),
            Figure(
                "shapes.png",
                "Start, target and designed shapes",
                shapes_figure(study.runs, study.target_shape),
            ),
            Figure(
                "convergence.png",
                "rms Cp difference against evaluations and wall time",
                convergence_figure(study.runs, STUDY_GOAL),
            ),
            Figure(
                "times.png",
                "Measured wall time on this machine and modelled time of the paper's setting",
                study_times_figure(
                    [r.label for r in study.rows],
                    [r.wall_time for r in study.rows],
                    [r.modelled_time for r in study.rows],
                    study.processors,
                    study.solver_seconds,
                ),
            ),
        ],
        notes=notes,
        sections=[parameters_table(study.runs)],
    )
