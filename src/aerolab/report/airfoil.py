"""Figures, tables and run directories of airfoil analysis and inverse design
(``aerolab airfoil``): target against achieved Cp, start and designed shapes, convergence, the
design parameters."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure as MplFigure

from aerolab.airfoil.geometry import Airfoil
from aerolab.airfoil.inverse import DCP_LEVEL, DesignResult
from aerolab.report.plots import subplots
from aerolab.report.rundir import Figure, Table, write_run_directory


def _listed(v: Any, n: int = 1) -> list:
    return v if isinstance(v, list) else [v] * n


def analysis_text(out: dict[str, Any]) -> str:
    """The text report of ``airfoil analyze``: one line per angle (the dict of
    `aerolab.studies.airfoil_analysis.analyze`), then the message when it is not a success."""
    alphas = _listed(out["alpha_deg"])

    def col(key):
        return _listed(out[key], len(alphas)) if key != "cp" else [out[key]] * len(alphas)

    def num(v):
        return f"{v:9.4f}" if v is not None else f"{'-':>9}"

    lines = [
        f"{out['name']}  ({out['solver']}, Mach {out['mach']:g}"
        + (f", Re {out['re']:.3g})" if out["re"] else ")"),
        f"{'alpha':>7} {'CL':>9} {'CM c/4':>9} {'CD':>9}  converged",
    ]
    for a, cl, cm, cd, ok in zip(
        alphas, col("cl"), col("cm"), col("cd"), col("converged"), strict=True
    ):
        lines.append(f"{a:7.2f} {num(cl)} {num(cm)} {num(cd)}  {'yes' if ok else 'NO'}")
    if not out.get("success", True):
        lines.append(f"not a success: {out['message']}")
    return "\n".join(lines)


def write_analysis(out: dict[str, Any], directory: str | Path) -> Path:
    """Run directory of an analysis: ``result.json`` (``out``, the ``to_dict()`` of
    `aerolab.studies.airfoil_analysis.AirfoilAnalysis`), ``cp.png`` and ``report.html``."""

    alphas = _listed(out["alpha_deg"])
    cps = out["cp"] if len(alphas) > 1 else [out["cp"]]
    fig, ax = subplots(figsize=(7, 4.5))
    for a, cp in zip(alphas, cps, strict=True):
        if cp is not None and out["x"] is not None and len(cp) == len(out["x"]):
            ax.plot(out["x"], -np.asarray(cp), ".-", ms=2, label=f"alpha {a:g} deg")
    ax.set_xlabel("x / c")
    ax.set_ylabel("-Cp")
    ax.grid(True, alpha=0.3)
    ax.legend()
    cl, cm, cd = _listed(out["cl"]), _listed(out["cm"]), _listed(out["cd"], len(alphas))
    return write_run_directory(
        directory,
        f"aerolab airfoil analyze: {out['name']}",
        out,
        ["alpha [deg]", "CL", "CM c/4", "CD"],
        [[a, c, m, "-" if d is None else d] for a, c, m, d in zip(alphas, cl, cm, cd, strict=True)],
        [Figure("cp.png", "Pressure distribution", fig)],
        notes=f"Solver: {out['solver']}.",
    )


def parameters_table(runs: dict[str, DesignResult]) -> Table:
    """The design variables of one or more runs of the same parameterization: name, start value,
    the final value of each run, bounds and units. Runs whose variables differ (``auto`` runs
    that ended in stages of different mode counts) get every name once, "-" where a run has
    no such variable."""
    first = next(iter(runs.values()))
    finals = {label: run.parameters for label, run in runs.items()}
    one = len(runs) == 1
    headers = ["parameter", "start", *(["final"] if one else [f"final, {k}" for k in runs])]
    headers += ["lower", "upper", "units"]
    known = dict(first.parameters_start.items())
    for run in runs.values():
        for name, p in run.parameters_start.items():
            known.setdefault(name, p)
    rows = [
        [
            name,
            p.value,
            *(f[name].value if name in f else "-" for f in finals.values()),
            p.lower,
            p.upper,
            p.units,
        ]
        for name, p in known.items()
    ]
    return Table(headers, rows, caption=f"Design parameters ({first.params})")


def _point_curves(run: DesignResult, point: int) -> tuple[Any, np.ndarray, np.ndarray]:
    """The target, achieved upper and lower Cp of one design point of ``run``."""
    if run.points:
        p = run.points[point]
        return p.target, p.cp_upper, p.cp_lower
    return run.target, run.cp_upper, run.cp_lower


def _draw_cp(ax_cp, ax_d, runs: dict[str, DesignResult], point: int, legend: bool) -> None:
    first = next(iter(runs.values()))
    target, _, _ = _point_curves(first, point)
    tu, tl = target.at(first.xs)
    ax_cp.plot(first.xs, -tu, "k-", lw=2.5, alpha=0.35, label="target, upper")
    ax_cp.plot(first.xs, -tl, "k--", lw=2.5, alpha=0.35, label="target, lower")
    for label, run in runs.items():
        _, cu, cl = _point_curves(run, point)
        line = ax_cp.plot(run.xs, -cu, ".-", ms=3, label=f"{label}, upper")[0]
        color = line.get_color()
        ax_cp.plot(run.xs, -cl, ".--", ms=3, color=color, label=f"{label}, lower")
        ax_d.plot(run.xs, cu - tu, ".-", ms=3, color=color, label=f"{label}, upper")
        ax_d.plot(run.xs, cl - tl, ".--", ms=3, color=color, label=f"{label}, lower")
    ax_d.axhline(0.0, color="0.5", lw=0.8)
    ax_cp.set_ylabel("-Cp")
    ax_cp.set_title(f"Cp at alpha = {target.alpha_deg:g} deg")
    ax_d.set_xlabel("x / c")
    ax_d.set_ylabel("dCp")
    for ax in (ax_cp, ax_d):
        ax.grid(True, alpha=0.3)
    if legend:
        ax_cp.legend(fontsize=8)


def cp_figure(runs: dict[str, DesignResult], point: int = 0) -> MplFigure:
    """Target Cp against the achieved Cp of each run at one design point (the first by
    default), at the stations (-Cp up), with the difference (achieved minus target) below."""

    fig, (ax_cp, ax_d) = subplots(
        2, 1, figsize=(7, 6), sharex=True, gridspec_kw={"height_ratios": [3, 1.3]}
    )
    _draw_cp(ax_cp, ax_d, runs, point, legend=True)
    fig.tight_layout()
    return fig


def cp_grid_figure(run: DesignResult) -> MplFigure:
    """Target and achieved Cp of every design point of a multi-point design side by side, each
    with its difference below."""
    m = len(run.points)
    cols = min(m, 3)
    rows = -(-m // cols)
    fig, axes = subplots(
        2 * rows,
        cols,
        figsize=(4.2 * cols, 4.6 * rows),
        squeeze=False,
        gridspec_kw={"height_ratios": [3, 1.3] * rows},
    )
    for k in range(rows * cols):
        r, c = divmod(k, cols)
        ax_cp, ax_d = axes[2 * r, c], axes[2 * r + 1, c]
        if k < m:
            _draw_cp(ax_cp, ax_d, {run.method.upper(): run}, k, legend=k == 0)
            ax_d.sharex(ax_cp)
        else:
            ax_cp.set_visible(False)
            ax_d.set_visible(False)
    fig.tight_layout()
    return fig


def point_file_name(alpha_deg: float) -> str:
    """The per-point Cp figure's file name: ``cp_alpha4.png``, ``cp_alpha-2.5.png``."""
    return f"cp_alpha{alpha_deg:g}.png"


def points_table(run: DesignResult) -> Table:
    """One row per design point: angle, weight, rms dCp, CL, CM, CD (inviscid: -)."""
    rows = [
        [p.alpha_deg, p.weight, p.rms_dcp, p.cl, p.cm, "-" if p.cd is None else p.cd]
        for p in run.points
    ]
    return Table(
        ["alpha [deg]", "weight", "rms dCp", "CL", "CM c/4", "CD"],
        rows,
        caption=f"Design points (overall rms dCp {run.rms_dcp:.3g})",
    )


def _ranges(ranges: list[list[float]]) -> str:
    return ", ".join(f"{a:.3g}-{b:.3g}" for a, b in ranges) or "none"


def surfaces_table(run: DesignResult) -> Table:
    """The remaining Cp difference per design point and surface: rms, largest |dCp| and where,
    and the x-ranges where |dCp| exceeds `aerolab.airfoil.inverse.DCP_LEVEL`."""
    rows = []
    level = DCP_LEVEL
    for p in run.points:
        for name, s in p.surfaces().items():
            level = s["level"]
            rows.append(
                [
                    p.alpha_deg,
                    name,
                    s["rms_dcp"],
                    s["max_abs_dcp"],
                    s["x_max"],
                    _ranges(s["x_ranges"]),
                ]
            )
    return Table(
        [
            "alpha [deg]",
            "surface",
            "rms dCp",
            "max |dCp|",
            "x/c of max",
            f"x/c where |dCp| > {level:g}",
        ],
        rows,
        caption="Remaining Cp difference per surface",
    )


def constraints_table(run: DesignResult) -> Table:
    """The bounds of the design at the designed shape (value, violation, satisfied)."""
    rows = [
        [
            c["quantity"],
            "-" if c["alpha_deg"] is None else c["alpha_deg"],
            c["kind"],
            c["bound"],
            c["value"],
            c["violation"],
            "yes" if c["satisfied"] else "NO",
        ]
        for c in run.constraints
    ]
    return Table(
        ["quantity", "alpha [deg]", "bound", "limit", "value", "violation", "satisfied"],
        rows,
        caption="Constraints (quadratic penalty)",
    )


def design_text(run: DesignResult) -> str:
    """The text report of ``airfoil design``: the run, each design point, the remaining dCp per
    surface, the shape error against a target airfoil and the constraints."""
    lines = [
        f"{run.method.upper()}: rms dCp {run.rms_dcp_start:.3g} -> {run.rms_dcp:.3g} in "
        f"{run.evaluations} evaluations, {run.result.nit} iterations, "
        f"{run.wall_time:.2f} s ({run.result.message})",
        f"{'alpha':>7} {'rms dCp':>9} {'CL':>8} {'CM c/4':>8} {'CD':>8}",
    ]
    for p in run.points:
        cd = f"{p.cd:8.5f}" if p.cd is not None else f"{'-':>8}"
        lines.append(f"{p.alpha_deg:7.2f} {p.rms_dcp:9.2e} {p.cl:8.4f} {p.cm:8.4f} {cd}")
    lines.append(f"remaining dCp per surface (x-ranges where |dCp| > {DCP_LEVEL:g}):")
    for p in run.points:
        for name, s in p.surfaces().items():
            lines.append(
                f"  alpha {p.alpha_deg:g} {name}: rms {s['rms_dcp']:.2e}, max |dCp| "
                f"{s['max_abs_dcp']:.2e} at x/c {s['x_max']:.3g}; over the level: "
                f"{_ranges(s['x_ranges'])}"
            )
    if run.max_shape_error is not None:
        lines.append(f"shape error against the target airfoil: {run.max_shape_error:.2e} chord")
    if run.result.evaluations.failed:
        rows = run.failures()
        often = f"; most often ({rows[0]['count']}x): {rows[0]['error']}" if rows else ""
        lines.append(
            f"{run.result.evaluations.failed} evaluations failed (flagged, the run went on){often}"
        )
    for c in run.constraints:
        at = "" if c["alpha_deg"] is None else f" at alpha {c['alpha_deg']:g}"
        lines.append(
            f"constraint {c['quantity']} {c['kind']} {c['bound']:g}{at}: {c['value']:.5g} "
            f"({'satisfied' if c['satisfied'] else 'VIOLATED by ' + format(c['violation'], '.3g')})"
        )
    return "\n".join(lines)


def _surface_dy(foil: Airfoil, reference: Airfoil) -> list[tuple[np.ndarray, np.ndarray]]:
    """``y - y_reference`` at ``foil``'s nodes, upper then lower surface (x from 0.5 % chord)."""
    out = []
    for (x, y), (xr, yr) in zip(
        (foil.upper(), foil.lower()), (reference.upper(), reference.lower()), strict=True
    ):
        order = np.argsort(xr)
        keep = x >= 0.005
        out.append((x[keep], y[keep] - np.interp(x[keep], xr[order], yr[order])))
    return out


def shapes_figure(runs: dict[str, DesignResult], target_shape: Airfoil | None = None) -> MplFigure:
    """Start, designed and (when known) target contours; with a target, the designed minus the
    target surface height below."""

    first = next(iter(runs.values()))
    if target_shape is None:
        fig, ax = subplots(figsize=(8, 2.8), layout="constrained")
        ax_d = None
    else:
        fig, (ax, ax_d) = subplots(
            2, 1, figsize=(8, 4.6), layout="constrained", gridspec_kw={"height_ratios": [1, 0.8]}
        )
    ax.plot(first.start.x, first.start.y, color="0.6", lw=1, label=f"start: {first.start.name}")
    if target_shape is not None:
        ax.plot(
            target_shape.x,
            target_shape.y,
            "k-",
            lw=2.5,
            alpha=0.35,
            label=f"target: {target_shape.name}",
        )
    for label, run in runs.items():
        line = ax.plot(run.airfoil.x, run.airfoil.y, lw=1, label=f"designed: {label}")[0]
        if ax_d is not None:
            (xu, du), (xl, dl) = _surface_dy(run.airfoil, target_shape)
            ax_d.plot(xu, du, "-", color=line.get_color(), lw=1, label=f"{label}, upper")
            ax_d.plot(xl, dl, "--", color=line.get_color(), lw=1, label=f"{label}, lower")
    ax.set_aspect("equal")
    ax.set_xlabel("x / c")
    ax.set_ylabel("y / c")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="lower center", bbox_to_anchor=(0.5, 1.0), ncol=3, frameon=False)
    if ax_d is not None:
        ax_d.axhline(0.0, color="0.5", lw=0.8)
        ax_d.set_xlabel("x / c")
        ax_d.set_ylabel("y designed - y target")
        ax_d.grid(True, alpha=0.3)
        ax_d.legend(fontsize=8)
    return fig


def convergence_figure(runs: dict[str, DesignResult], goal: float | None = None) -> MplFigure:
    """rms Cp difference against evaluations and against wall time (a dotted line at ``goal``)."""

    fig, (ax_n, ax_t) = subplots(1, 2, figsize=(10, 4))
    for label, run in runs.items():
        wall = np.concatenate([[0.0], np.cumsum([r.wall_time for r in run.result.history])])
        rms = np.maximum(run.history_rms, 1e-300)
        ax_n.semilogy(run.history_evaluations, rms, marker=".", label=label)
        ax_t.semilogy(wall, rms, marker=".", label=label)
    for ax in (ax_n, ax_t):
        if goal is not None:
            ax.axhline(goal, color="0.5", lw=0.8, ls=":")
        ax.set_ylabel("rms Cp difference")
        ax.grid(True, which="both", alpha=0.3)
    ax_n.set_xlabel("evaluations")
    ax_t.set_xlabel("optimizer wall time [s]")
    ax_n.legend()
    fig.tight_layout()
    return fig


def study_times_figure(
    labels: list[str],
    measured: list[float],
    modelled: list[float],
    processors: int,
    solver_seconds: float,
) -> MplFigure:
    """The study's two times side by side: the wall time measured on this machine and the time
    modelled for ``processors`` processors and a solver of ``solver_seconds`` a run."""
    fig, (ax_m, ax_p) = subplots(1, 2, figsize=(10, 3.6))
    pos = np.arange(len(labels))
    colors = [f"C{k}" for k in range(len(labels))]
    ax_m.barh(pos, measured, color=colors)
    ax_m.set_xlabel("measured wall time on this machine [s]")
    ax_p.barh(pos, np.asarray(modelled) / 3600.0, color=colors)
    ax_p.set_xlabel(f"modelled time [h]: {processors} processors, {solver_seconds:g} s a run")
    for ax in (ax_m, ax_p):
        ax.set_yticks(pos, labels)
        ax.invert_yaxis()
        ax.grid(True, axis="x", alpha=0.3)
    ax_p.set_yticklabels([])
    ax_m.set_title("measured")
    ax_p.set_title("modelled (rounds x solver time)")
    fig.tight_layout()
    return fig
