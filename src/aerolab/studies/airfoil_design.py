"""The airfoil study of the source paper: design an airfoil to the pressure distribution of a known
shape, with the parallel PARQNM against the sequential QNMDIF baseline.

Start NACA 0012, target the Cp of NACA 2412 at 4 degrees, 16 CST variables (8 per surface), the
inviscid panel solver. The target shape is NACA 2412 as its CST-8 least-squares fit, so the exact
answer lies in the design space and "converged" has a meaning (rms Cp difference 1e-3 is the goal);
the rms of the designed shape against the exact NACA 2412's Cp (which no CST-8 shape matches closer
than about 1e-2 on these stations) is reported beside it.

PARQNM evaluates each gradient (2n points) and each line search (k points) as one batch; QNMDIF
asks for one point at a time. The report counts, besides evaluations and wall time, the *rounds*:
the number of solver runs one after the other on the critical path when every point of a batch
has its own processor (the paper's setting of 2n processors). For the sequential QNMDIF every
evaluation is a round.

`run_design` is one design run from command-line style inputs (``aerolab airfoil design``); the
figures and run directories are drawn by `aerolab.report.airfoil`.
"""

from __future__ import annotations

import dataclasses
import logging
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from aerolab.airfoil import Airfoil, naca
from aerolab.airfoil.inverse import Constraints, DesignResult, TargetCp, design, rms_against
from aerolab.airfoil.naca import parse
from aerolab.airfoil.panel import ALPHA_RANGE
from aerolab.airfoil.parameterization import CST
from aerolab.errors import InputError
from aerolab.report.airfoil import (
    constraints_table,
    convergence_figure,
    cp_figure,
    cp_grid_figure,
    parameters_table,
    point_file_name,
    points_table,
    shapes_figure,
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


def rounds(run: DesignResult, sequential: bool) -> int:
    """Solver runs on the critical path with one processor per point of a batch."""
    if sequential:
        return run.evaluations
    batches = sum(1 for c in run.result.evaluations.batch_computed if c > 0)
    return batches + (1 if run.preconditioning_evaluations and run.solver == "panel" else 0)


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
        f"{run.solver} solver, alpha {alphas} deg, Mach {run.target.mach:g}.{shape}",
        sections=[*sections, *figures, parameters_table(runs)],  # the tables before the figures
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
) -> list[TargetCp]:
    """One target per design point: the Cp of the target airfoil at every angle, or one Cp file
    per angle (each file's angle from ``alphas`` or from its header, checked to agree)."""
    specs = [target] if target is None or isinstance(target, str | Path) else list(target)
    if target_airfoil or (len(specs) == 1 and not _is_file(specs[0])):
        if not alphas:
            _need_alpha(None)
        if target_airfoil:  # read the file once, at every angle
            shape = Airfoil.from_file(target_airfoil).repanel(panels)
        else:
            try:
                parse(str(specs[0]))
            except InputError:
                raise InputError(
                    f"--target {specs[0]!r} is neither a Cp file (there is no such file) nor a "
                    "NACA designation"
                ) from None
            shape = load_airfoil(str(specs[0]), panels)
        goals = [TargetCp.from_airfoil(shape, a, mach) for a in alphas]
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
    maxfev: int,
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
    maxfev: int = 800,
    quiet: bool = False,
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
    `Constraints`. Returns the result, the summary (the ``--json`` keys) and the report path.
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
    alphas = [] if alpha_deg is None else [float(a) for a in np.atleast_1d(alpha_deg)]
    executor = options.get("executor")
    if isinstance(executor, int) and executor < 1:
        raise InputError(f"--workers must be at least 1, got {executor}")
    if isinstance(executor, str) and not executor.startswith(("tcp://", "tls://")):
        raise InputError(
            f"--executor must be a Dask address tcp://HOST:PORT or tls://HOST:PORT, got {executor}"
        )
    first = load_airfoil(start, panels)
    goals = _targets(target, target_airfoil, alphas, mach, panels)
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
        options={"maxfev": maxfev},
        n_panels=panels,
        quiet=quiet,
        constraints=constraints,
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
@dataclass(frozen=True)
class StudyRow:
    """One row of the study's comparison table (see `StudyResult.table`)."""

    label: str
    iterations: int
    evaluations: int
    rounds: int
    evaluations_to_goal: int | None
    wall_time: float
    rms_dcp: float
    rms_dcp_exact: float


@dataclass(frozen=True, eq=False)
class StudyResult(Result):
    """Both runs of the study, with the comparison table.

    ``success`` when both runs met a convergence criterion; ``status`` is the first run's that
    did not (else `Status.SUCCESS`); ``message`` gives each run's.
    """

    rows: tuple[StudyRow, ...]
    runs: dict[str, DesignResult]
    target_shape: Airfoil
    workers: int | None
    wall_time: float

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
            f"evals to rms {GOAL:g}",
            "rounds (2n procs)",
            "wall time [s]",
            "rms dCp",
            "rms dCp vs exact 2412",
        ]
        rows = [
            [
                r.label,
                r.iterations,
                r.evaluations,
                "-" if r.evaluations_to_goal is None else r.evaluations_to_goal,
                r.rounds,
                r.wall_time,
                r.rms_dcp,
                r.rms_dcp_exact,
            ]
            for r in self.rows
        ]
        return headers, rows

    def to_dict(self) -> dict[str, Any]:
        par, seq = self.rows
        return to_jsonable(
            {
                "study": "NACA 0012 to the Cp of NACA 2412 (CST-8 fit), alpha 4 deg, "
                "16 CST variables",
                "goal_rms_dcp": GOAL,
                "workers": self.workers,
                "rounds_ratio": par.rounds / seq.rounds,
                "wall_time": self.wall_time,
                "rows": [dataclasses.asdict(r) for r in self.rows],
                "runs": {k: v.to_dict() for k, v in self.runs.items()},
                "success": self.success,
                "status": self.status,
                "message": self.message,
            }
        )


def run(workers: int | None = None, maxfev: int = 800, quiet: bool = True) -> StudyResult:
    """Run the study: PARQNM (in-process batches, or ``workers`` processes) and QNMDIF (serial)."""
    check_maxfev(maxfev)
    if workers is not None and workers < 1:
        raise InputError(f"--workers must be at least 1, got {workers}")
    t0 = time.perf_counter()
    start = naca("0012")
    param, _ = CST.from_airfoil(start, 8)
    target_shape = param.airfoil(param.fit(naca("2412")), "NACA 2412 (CST-8 fit)")
    target = TargetCp.from_airfoil(target_shape, 4.0)
    exact = TargetCp.from_airfoil(naca("2412"), 4.0)
    options = {"maxfev": maxfev}
    par_label = "PARQNM" if workers is None else f"PARQNM ({workers} processes)"
    runs = {
        par_label: design(
            target, start, "cst:8", "parqnm", executor=workers, options=options, quiet=quiet
        ),
        "QNMDIF (serial)": design(target, start, "cst:8", "qnmdif", options=options, quiet=quiet),
    }
    rows = []
    for label, r in runs.items():
        rows.append(
            StudyRow(
                label,
                int(r.result.nit),
                r.evaluations,
                rounds(r, sequential=label.startswith("QNMDIF")),
                r.evaluations_to(GOAL),
                r.wall_time,
                r.rms_dcp,
                rms_against(exact, r.airfoil, r.xs),
            )
        )
    return StudyResult(tuple(rows), runs, target_shape, workers, time.perf_counter() - t0)


def write(study: StudyResult, out: str | Path) -> Path:
    """Write the study's run directory; returns the report path."""
    out = prepare_run_directory(out)
    for label, r in study.runs.items():
        r.airfoil.to_file(out / f"designed-{label.split()[0].lower()}.dat")
    headers, rows = study.table()
    par, seq = study.rows
    notes = (
        "NACA 0012 designed to the Cp of NACA 2412 at 4 deg (target shape: its CST-8 fit, so "
        "the exact answer is in the design space), 16 CST variables, inviscid panel solver. "
        f"Rounds: solver runs one after another with a processor per batch point (QNMDIF "
        f"sequential: one per evaluation); PARQNM needs {par.rounds / seq.rounds:.2f} of "
        "QNMDIF's. The last column compares the designed shape's Cp with that of the exact NACA "
        "2412, which is not a CST-8 shape."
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
                convergence_figure(study.runs, GOAL),
            ),
        ],
        notes=notes,
        sections=[parameters_table(study.runs)],
    )
