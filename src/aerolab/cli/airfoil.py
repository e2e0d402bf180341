"""``aerolab airfoil``: analysis, inverse design and the paper's study.

``analyze NAME_OR_FILE --alpha A [A ...]``
    Inviscid panel solution (or XFOIL, viscous with ``--re``) of a NACA section or a coordinate
    file; ``--json`` prints ``cl``, ``cm``, ``cd`` (viscous only, else null), ``converged``, ``x``
    and ``cp``.
``design --start NACA0012 --target NACA2412|cp.dat [cp2.dat ...] --alpha 4 [8 ...] --out DIR``
    Inverse design to a target pressure distribution with PARQNM (or QNMDIF), at one or several
    design points (one angle each; one Cp file per angle); writes the designed
    ``designed.dat``, plots, ``report.html`` and ``result.json`` (``rms_dcp``, ``evaluations``,
    ``wall_time``, ``points``, ``max_shape_error``); ``--json`` prints the same keys.
    ``--re RE`` (``--ncrit``, ``--mach``) designs with XFOIL's viscous Cp, ``--timeout`` its
    per-point limit; failed XFOIL points are listed with XFOIL's words under ``failures``.
``study [--workers N] [--solver-seconds T] [--out DIR]``
    The source paper's study: NACA 0012 to the Cp of the exact NACA 2412 at 4 degrees, PARQNM
    (on the machine's cores) against QNMDIF, with a table of measured wall times and of the
    modelled time of 2n processors with a solver of T seconds a run.
"""

from __future__ import annotations

import argparse
import textwrap

from aerolab.cli import add_domain
from aerolab.report.rundir import prepare_run_directory, text_table
from aerolab.serialize import dumps


def register(subparsers) -> None:
    # Options written out per subcommand: see the aerolab.cli docstring.
    sub = add_domain(
        subparsers,
        "airfoil",
        help="airfoil analysis (panel method, XFOIL) and inverse design to a target Cp",
        description="Airfoil analysis and inverse design.",
    )

    a = sub.add_parser(
        "analyze",
        help="Cp, CL, CM (and CD with XFOIL) of an airfoil",
        description="Analyze a NACA section (e.g. NACA2412, 0012, 23012) or a Selig/Lednicer "
        "coordinate file.",
    )
    a.add_argument("airfoil", metavar="NAME_OR_FILE")
    a.add_argument(
        "--alpha", type=float, nargs="+", required=True, help="angle(s) of attack in degrees"
    )
    a.add_argument("--panels", type=int, default=160, help="number of panels (default 160)")
    a.add_argument("--mach", type=float, default=0.0, help="Mach number (Karman-Tsien)")
    a.add_argument("--re", type=float, default=None, help="Reynolds number (viscous, XFOIL)")
    a.add_argument("--ncrit", type=float, default=9.0, help="XFOIL e^N factor (default 9)")
    a.add_argument(
        "--solver",
        choices=("panel", "xfoil"),
        default=None,
        help="panel (default) or xfoil (default when --re is given)",
    )
    a.add_argument("--out", default=None, metavar="DIR", help="also write a run directory")
    a.add_argument("--json", action="store_true", help="print the result as JSON on stdout")
    a.set_defaults(func=analyze_main)

    d = sub.add_parser(
        "design",
        help="inverse design to a target Cp (PARQNM or QNMDIF)",
        description="Find the shape, starting from --start, whose Cp at --alpha matches the "
        "target: the Cp of a NACA section, of an airfoil file (--target-airfoil) or a Cp file "
        "(x Cp lines: one block around the contour, or one block per surface).",
    )
    d.add_argument("--start", required=True, metavar="NAME_OR_FILE", help="start shape")
    target = d.add_mutually_exclusive_group(required=True)
    target.add_argument(
        "--target",
        nargs="+",
        metavar="NACA|CP_FILE",
        help="NACA designation, or a file of x Cp (one Cp file per angle for several angles)",
    )
    target.add_argument(
        "--target-airfoil", metavar="FILE", help="airfoil coordinate file whose Cp is the target"
    )
    d.add_argument(
        "--alpha",
        type=float,
        nargs="+",
        default=None,
        help="angle(s) of attack in degrees, one design point each (a Cp file may name its "
        "angle instead: '# alpha = 4')",
    )
    d.add_argument(
        "--weights",
        type=float,
        nargs="+",
        default=None,
        help="weight of each design point in the mismatch (default equal)",
    )
    for name, what in (
        ("--cl-min", "least CL"),
        ("--cl-max", "largest CL"),
        ("--cm-min", "least CM (quarter chord, nose up)"),
        ("--cm-max", "largest CM (quarter chord, nose up)"),
    ):
        d.add_argument(
            name,
            type=float,
            nargs="+",
            default=None,
            help=f"{what}: one value for every design point, or one per angle (penalty)",
        )
    d.add_argument(
        "--min-max-thickness",
        type=float,
        default=None,
        help="the largest thickness at least this (chord units; penalty)",
    )
    d.add_argument(
        "--max-max-thickness",
        type=float,
        default=None,
        help="the largest thickness at most this (chord units; penalty)",
    )
    d.add_argument("--mach", type=float, default=0.0, help="Mach number (Karman-Tsien)")
    d.add_argument("--method", choices=("parqnm", "qnmdif"), default="parqnm")
    d.add_argument(
        "--params",
        default="auto",
        help="auto (default: a CST-8 stage, then normal-mode refinement; any realizable target "
        "to rms 2e-3), cst:N (N per surface), hh:N bumps or nm:N normal modes",
    )
    d.add_argument(
        "--solver",
        choices=("panel", "xfoil"),
        default=None,
        help="panel (default) or xfoil (default when --re is given)",
    )
    d.add_argument(
        "--panels",
        type=int,
        default=160,
        help="panels of the designs (default 160; with --re also XFOIL's own paneling of the "
        "designs and of an airfoil target)",
    )
    d.add_argument(
        "--re", type=float, default=None, help="Reynolds number: design with XFOIL's viscous Cp"
    )
    d.add_argument("--ncrit", type=float, default=9.0, help="XFOIL e^N factor (default 9)")
    d.add_argument(
        "--timeout",
        type=float,
        default=30.0,
        help="seconds one design may take in XFOIL at one angle (default 30); a design past it "
        "is flagged failed and the rest of its batch runs on",
    )
    where = d.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, default=None, help="worker processes")
    where.add_argument(
        "--executor", default=None, metavar="tcp://HOST:PORT", help="Dask scheduler address"
    )
    d.add_argument("--journal", default=None, metavar="FILE", help="evaluation journal (resume)")
    d.add_argument(
        "--journal-repair",
        action="store_true",
        help="keep the valid records of a journal with a bad line, and bind an old journal "
        "to this design",
    )
    d.add_argument(
        "--maxfev",
        type=int,
        default=None,
        help="evaluation budget (default 3000 with --params auto, 800 otherwise)",
    )
    d.add_argument("--rms-goal", type=float, default=None, help="stop at this rms Cp difference")
    d.add_argument("--closed-te", action="store_true", help="close the trailing edge (--te-gap 0)")
    d.add_argument(
        "--te-gap",
        type=float,
        default=None,
        help="trailing-edge gap of the design, chord units (default: the target airfoil's, "
        "or the start's for a Cp file)",
    )
    d.add_argument(
        "--min-thickness", type=float, default=0.0, help="thickness floor (chord units, default 0)"
    )
    d.add_argument(
        "--no-precondition",
        action="store_true",
        help="optimize the raw CST coefficients (no sensitivity scaling)",
    )
    d.add_argument("--out", required=True, metavar="DIR", help="run directory")
    d.add_argument("--json", action="store_true", help="print the result keys as JSON")
    d.set_defaults(func=design_main)

    s = sub.add_parser(
        "study",
        help="the paper's study: NACA 0012 to the Cp of NACA 2412, PARQNM against QNMDIF",
        description="NACA 0012 designed to the Cp of the exact NACA 2412 at 4 degrees; "
        "PARQNM against the sequential QNMDIF; a report comparing evaluations, the wall time "
        "measured on this machine after a warm-up, and the time modelled for the paper's "
        "setting (2n processors, a solver of --solver-seconds a run).",
    )
    s.add_argument(
        "--workers",
        type=int,
        default=None,
        help="PARQNM's worker processes (default: the machine's cores when more than one; "
        "0 or 1: its batches as one vectorized solve in this process)",
    )
    s.add_argument(
        "--solver-seconds",
        type=float,
        default=60.0,
        metavar="T",
        help="modelled seconds of one solver run for the modelled time column (default 60)",
    )
    s.add_argument("--maxfev", type=int, default=800, help="evaluation budget (default 800)")
    s.add_argument("--out", default=None, metavar="DIR", help="run directory")
    s.add_argument("--json", action="store_true", help="print the table as JSON")
    s.set_defaults(func=study_main)


def analyze_main(args: argparse.Namespace) -> int:
    from aerolab.report.airfoil import analysis_text, write_analysis
    from aerolab.studies.airfoil_analysis import analyze
    from aerolab.studies.airfoil_design import check_out

    if args.out is not None:
        check_out(args.out)
    result = analyze(
        args.airfoil, args.alpha, args.panels, args.mach, args.re, args.ncrit, args.solver
    )
    out = result.to_dict()
    if args.out is not None:
        prepare_run_directory(args.out)  # a name that cannot be a folder fails before output
    print(dumps(out, indent=None) if args.json else analysis_text(out))
    if args.out is not None:
        write_analysis(out, args.out)
    return 0


def design_main(args: argparse.Namespace) -> int:
    from aerolab.studies.airfoil_design import run_design

    run, summary, report = run_design(
        args.start,
        args.target,
        args.alpha,
        args.out,
        target_airfoil=args.target_airfoil,
        mach=args.mach,
        panels=args.panels,
        solver=args.solver or ("xfoil" if args.re is not None else "panel"),
        maxfev=args.maxfev,
        re=args.re,
        ncrit=args.ncrit,
        timeout=args.timeout,
        quiet=args.json,
        params=args.params,
        method=args.method,
        executor=args.workers if args.workers is not None else args.executor,
        journal=args.journal,
        journal_repair=args.journal_repair,
        min_thickness=args.min_thickness,
        closed_te=args.closed_te,
        te_gap=args.te_gap,
        precondition=not args.no_precondition,
        rms_goal=args.rms_goal,
        weights=args.weights,
        cl_min=args.cl_min,
        cl_max=args.cl_max,
        cm_min=args.cm_min,
        cm_max=args.cm_max,
        min_max_thickness=args.min_max_thickness,
        max_max_thickness=args.max_max_thickness,
    )
    if args.json:
        print(dumps(summary, indent=None))
    else:
        from aerolab.report.airfoil import design_text

        print(design_text(run))
        print(f"designed: {summary['designed']}\nreport: {report}")
    return 0


def study_main(args: argparse.Namespace) -> int:
    from aerolab.studies import airfoil_design

    airfoil_design.check_maxfev(args.maxfev)
    if args.workers is not None:
        airfoil_design.check_workers(args.workers)
    airfoil_design.check_solver_seconds(args.solver_seconds)
    if args.out is not None:
        airfoil_design.check_out(args.out)
        prepare_run_directory(args.out)  # a name that cannot be a folder fails before the runs
    study = airfoil_design.run(
        workers=args.workers, maxfev=args.maxfev, quiet=True, solver_seconds=args.solver_seconds
    )
    headers, rows = study.table()
    if args.json:
        print(dumps({"headers": headers, "rows": rows, **_study_keys(study)}, indent=None))
    else:
        print(
            "NACA 0012 -> Cp of the exact NACA 2412 at alpha 4 deg, "
            f"{airfoil_design.par_params(study)} parameterization, panel solver\n"
        )
        print(text_table(headers, rows, spec=".3g"))
        print()
        print("\n".join(textwrap.fill(line, 100) for line in study.summary()))
    if args.out:
        report = airfoil_design.write(study, args.out)
        if not args.json:
            print(f"report: {report}")
    return 0


def _study_keys(study) -> dict:
    """The study's numbers besides the table, for ``--json``."""
    data = study.to_dict()
    keys = ("warmup_seconds", "solver_seconds", "processors", "workers", "cores")
    return {k: data[k] for k in keys + ("modelled_time", "measured_ratio", "rounds_ratio")}
