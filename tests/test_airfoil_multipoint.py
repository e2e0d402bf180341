"""Inverse design at several design points, constraints, the trailing-edge gap, the remaining
dCp per surface and the pictures of a design (issue 10, parts 2, 4, 5 and 8).

The realizable multi-point target is the Cp of one CST-8 shape (NACA 2412's fit) at 0, 4 and
8 degrees, computed on the parameterization's own nodes, so that the exact answer lies in the
design space at every angle at once.
"""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from aerolab.airfoil import analyze, naca, xfoil
from aerolab.airfoil.inverse import (
    CONSTRAINT_TOLERANCE,
    Constraints,
    CpMismatch,
    TargetCp,
    design,
    header_alpha,
    rms_against,
    split_surfaces,
    stations,
    surface_mismatch,
)
from aerolab.airfoil.parameterization import CST
from aerolab.cli import main
from aerolab.errors import InputError

ALPHAS = (0.0, 4.0, 8.0)


@pytest.fixture(scope="module")
def fit():
    param, x0 = CST.from_airfoil(naca("0012"), 8)
    v = param.fit(naca("2412"))
    return param, x0, v, param.airfoil(v, "NACA 2412 (CST-8 fit)")


def _own_targets(param, v, shape, alphas=ALPHAS):
    """The Cp of the design vector ``v`` at ``alphas`` on the parameterization's own nodes."""
    one = CpMismatch(TargetCp.from_airfoil(shape, 0.0), param)
    values = CpMismatch(tuple(TargetCp.from_airfoil(shape, a) for a in alphas), param).solve(v)
    out = []
    for j, a in enumerate(alphas):
        (xu, cu), (xl, cl) = split_surfaces(values.X[0], values.cp[0, j])
        out.append(TargetCp(xu, cu, xl, cl, a, 0.0, shape.name, shape=shape))
    assert one.targets[0].shape is shape
    return tuple(out)


@pytest.fixture(scope="module")
def targets(fit):
    param, _, v, shape = fit
    return _own_targets(param, v, shape)


@pytest.fixture(scope="module")
def three_point(fit, targets):
    return design(targets, naca("0012"), "cst:8")


def test_several_angles_are_one_batched_solve_and_the_mean_of_the_points(fit, targets, monkeypatch):
    param, x0, v, _ = fit
    fun = CpMismatch(targets, param)
    assert fun(v) < 1e-24
    V = np.vstack([x0, 0.5 * (x0 + v), v + 0.01])
    singles = np.array([CpMismatch(t, param)(V) for t in targets])
    np.testing.assert_allclose(fun(V), singles.mean(axis=0), rtol=1e-12)
    weighted = CpMismatch(targets, param, weights=(1.0, 2.0, 1.0))
    np.testing.assert_allclose(
        weighted(V), (singles[0] + 2 * singles[1] + singles[2]) / 4, rtol=1e-12
    )
    assert fun.residuals(V).shape == (3, 3 * 2 * 60)
    # the whole batch at every angle is one call of the batched solver (one factorization
    # per contour, every angle a combination of the 0 and 90 degree unit solutions)
    import aerolab.airfoil.mismatch as mismatch

    calls = []
    real = mismatch.solve_arrays

    def counting(X, Y, alpha_deg, *args, **kwargs):
        calls.append((np.shape(X), np.size(alpha_deg)))
        return real(X, Y, alpha_deg, *args, **kwargs)

    monkeypatch.setattr(mismatch, "solve_arrays", counting)
    fun(V)
    assert calls == [((3, 161), 3)]
    # a one-element list is the single-point problem itself
    assert CpMismatch([targets[1]], param).target is targets[1]
    with pytest.raises(InputError, match="same Mach"):
        CpMismatch((targets[0], replace(targets[1], mach=0.3)), param)
    with pytest.raises(InputError, match="weights"):
        CpMismatch(targets, param, weights=(1.0, 2.0))


def test_a_three_angle_design_matches_every_point(three_point, targets, fit):
    run = three_point
    assert run.success
    assert [p.alpha_deg for p in run.points] == list(ALPHAS)
    for p, t in zip(run.points, targets, strict=True):
        assert p.rms_dcp < 1e-5
        # the point's rms is that of an independent solve of the designed airfoil
        assert p.rms_dcp == pytest.approx(rms_against(t, run.airfoil, run.xs), rel=1e-6, abs=1e-9)
        ref = analyze(run.airfoil, p.alpha_deg)
        assert p.cl == pytest.approx(ref.cl, abs=2e-3) and p.cm == pytest.approx(ref.cm, abs=2e-3)
        assert p.cd is None
    assert run.rms_dcp == pytest.approx(np.sqrt(np.mean([p.rms_dcp**2 for p in run.points])))
    # CL grows by about 2 pi per radian between the points (a real set of angles, not one)
    cls = [p.cl for p in run.points]
    assert np.diff(cls) == pytest.approx([0.48, 0.48], abs=0.03)
    assert run.max_shape_error < 1e-4  # the target airfoil recovered
    d = json.loads(run.to_json())
    assert [p["alpha_deg"] for p in d["points"]] == list(ALPHAS)
    assert d["max_shape_error"] == run.max_shape_error and d["alphas_deg"] == list(ALPHAS)
    assert set(d["points"][0]) >= {"alpha_deg", "rms_dcp", "cl", "cm", "cd", "surfaces"}


def test_one_point_alone_does_not_match_the_others(fit, targets, three_point):
    """The multi-point design differs from a design at the first angle only on a target that no
    single shape meets: here the targets of two shapes, at 0 and at 8 degrees."""
    param, _, v, shape = fit
    other = param.fit(naca("4412"))
    mixed = (_own_targets(param, v, shape, (0.0,))[0], _own_targets(param, other, shape, (8.0,))[0])
    both = design(mixed, naca("0012"), "cst:8")
    first = design(mixed[0], naca("0012"), "cst:8")
    assert first.rms_dcp < 1e-5  # its own point matched
    miss = CpMismatch(mixed[1], param)(first.parameters.values())
    assert np.sqrt(miss) > 0.05  # and the other one not at all
    # the two-point design compromises: both points between the exact ones
    assert 0.01 < both.points[0].rms_dcp < 0.1 and 0.01 < both.points[1].rms_dcp < 0.1
    assert both.rms_dcp < np.sqrt(0.5 * miss)


def test_a_binding_lift_bound_changes_the_design_and_ends_satisfied(fit, targets, three_point):
    free_cl = three_point.points[1].cl  # 0.742 at 4 degrees
    bound = round(free_cl - 0.1, 3)
    run = design(
        targets, naca("0012"), "cst:8", constraints=Constraints(cl_max=[None, bound, None])
    )
    p = run.points[1]
    assert p.cl <= bound + CONSTRAINT_TOLERANCE and p.cl == pytest.approx(bound, abs=1e-3)
    assert analyze(run.airfoil, 4.0).cl == pytest.approx(p.cl, abs=2e-3)
    assert run.rms_dcp > 0.01  # the bound cost the match
    [row] = run.constraints
    assert row["quantity"] == "cl" and row["alpha_deg"] == 4.0 and row["kind"] == "max"
    assert row["satisfied"] and row["value"] == p.cl
    # a bound that does not bind leaves the design as it was
    loose = design(targets, naca("0012"), "cst:8", constraints=Constraints(cl_min=0.1))
    assert loose.rms_dcp < 1e-3 and all(r["satisfied"] for r in loose.constraints)
    assert loose.max_shape_error < 1e-3


def test_thickness_and_moment_bounds_act(fit, targets):
    run = design(
        targets[1],
        naca("0012"),
        "cst:8",
        constraints=Constraints(min_max_thickness=0.14, cm_min=-0.04),
    )
    assert run.airfoil.max_thickness >= 0.14 - CONSTRAINT_TOLERANCE
    assert run.points[0].cm >= -0.04 - CONSTRAINT_TOLERANCE
    assert all(r["satisfied"] for r in run.constraints) and len(run.constraints) == 2
    free = design(targets[1], naca("0012"), "cst:8")
    assert free.airfoil.max_thickness == pytest.approx(0.12, abs=3e-3)  # would have been 12 %
    assert free.points[0].cm < -0.055
    with pytest.raises(InputError, match="cl-min: 2 values for 3"):
        CpMismatch(targets, fit[0], constraints=Constraints(cl_min=[0.1, 0.2]))
    with pytest.raises(InputError, match="cm-min lies above cm-max"):
        Constraints(cm_min=0.1, cm_max=0.0).check(1)


def test_the_design_takes_the_target_airfoils_trailing_edge_gap(fit):
    start = naca("0012")  # an open trailing edge of 0.00252 chord
    assert start.te_gap == pytest.approx(0.00252, abs=1e-5)
    shape = naca("2412").set_te_gap(0.008)
    target = TargetCp.from_airfoil(shape, 4.0)
    gap = shape.te_gap / shape.chord  # 0.0080014: the TE points are not one above the other
    assert gap == pytest.approx(0.008, abs=2e-6)
    run = design(target, start, "cst:6", options={"maxfev": 40})
    assert run.airfoil.te_gap == pytest.approx(gap, abs=1e-9)
    assert run.start.te_gap == pytest.approx(gap, abs=1e-9)
    given = design(target, start, "cst:6", te_gap=0.004, options={"maxfev": 40})
    assert given.airfoil.te_gap == pytest.approx(0.004, abs=1e-6)
    closed = design(target, start, "cst:6", closed_te=True, options={"maxfev": 40})
    assert closed.airfoil.te_gap < 1e-12
    # a Cp file carries no shape: the start's own gap stays
    bare = replace(target, shape=None)
    kept = design(bare, start, "cst:6", options={"maxfev": 40})
    assert kept.airfoil.te_gap == pytest.approx(start.te_gap, abs=1e-6)
    assert kept.max_shape_error is None and run.max_shape_error is not None


def test_surface_mismatch_finds_where_the_difference_lies():
    xs = stations()
    dcp = np.where((xs > 0.2) & (xs < 0.4), 0.05, 0.001)
    dcp[np.argmin(np.abs(xs - 0.3))] = -0.08
    s = surface_mismatch(xs, dcp, level=0.01)
    inside = xs[(xs > 0.2) & (xs < 0.4)]
    assert s["x_ranges"] == [[inside[0], inside[-1]]]
    assert s["max_abs_dcp"] == 0.08 and s["dcp_at_max"] == -0.08
    assert s["x_max"] == pytest.approx(0.3, abs=0.02)
    assert s["rms_dcp"] == pytest.approx(np.sqrt(np.mean(dcp**2)), rel=1e-12)
    assert surface_mismatch(xs, np.zeros_like(xs))["x_ranges"] == []


def test_a_non_realizable_target_reports_the_remaining_dcp_per_surface(fit, targets):
    """A designer's edit: the upper rooftop of a realizable Cp flattened between 10 and 50 %."""
    t = targets[1]
    x, c = t.x_upper, t.cp_upper.copy()
    c0, c1 = np.interp([0.1, 0.5], x, c)
    m = (x > 0.1) & (x < 0.5)
    c[m] = c0 + (c1 - c0) * ((x[m] - 0.1) / 0.4) ** 3
    edited = replace(t, cp_upper=c, name="flattened rooftop", shape=None)
    run = design(edited, naca("0012"), "cst:8")
    assert run.rms_dcp < 0.5 * run.rms_dcp_start  # the closest shape, no blow-up
    s = run.points[0].surfaces()
    up, lo = s["upper"], s["lower"]
    assert 0.1 <= up["x_max"] <= 0.5  # the largest difference lies in the edited range
    assert up["max_abs_dcp"] > lo["max_abs_dcp"] > 0.01
    assert any(a <= 0.15 and b >= 0.2 for a, b in up["x_ranges"])
    # the per-surface numbers are those of the achieved and target Cp
    tu, tl = edited.at(run.xs)
    assert up["rms_dcp"] == pytest.approx(np.sqrt(np.mean((run.cp_upper - tu) ** 2)), rel=1e-12)
    assert np.hypot(up["rms_dcp"], lo["rms_dcp"]) / np.sqrt(2) == pytest.approx(run.rms_dcp)


def test_cp_files_name_their_angle(tmp_path, targets):
    assert header_alpha("# alpha = 4") == 4.0
    assert header_alpha("#  Alfa =  -2.500  Mach 0.3") == -2.5
    assert header_alpha("# alpha: 1e-1") == 0.1
    assert header_alpha("# x Cp  target NACA 2412, alpha 6 deg") == 6.0
    assert header_alpha("# alpha (deg) = 3") == 3.0
    assert header_alpha("# x Cp") is None and header_alpha("# alphabet 4") is None
    written = targets[2].to_file(tmp_path / "eight.cp")  # its header names 8 deg
    assert TargetCp.from_file(written).alpha_deg == 8.0
    assert TargetCp.from_file(written, 8.0).alpha_deg == 8.0
    with pytest.raises(InputError, match=r"eight\.cp, line 1: the file's angle of attack 8 deg"):
        TargetCp.from_file(written, 4.0)
    body = written.read_text().splitlines()[1:]
    bare = tmp_path / "bare.cp"
    bare.write_text("\n".join(body) + "\n")
    with pytest.raises(InputError, match="no angle of attack"):
        TargetCp.from_file(bare)
    two = tmp_path / "two.cp"
    two.write_text("# alpha = 2\n# alpha = 3\n" + "\n".join(body) + "\n")
    with pytest.raises(InputError, match="more than one angle"):
        TargetCp.from_file(two)


def _cp_file(path, target, header):
    x = np.concatenate([target.x_upper[::-1], target.x_lower[1:]])
    cp = np.concatenate([target.cp_upper[::-1], target.cp_lower[1:]])
    rows = "\n".join(f"{a:.7f} {b:.7f}" for a, b in zip(x, cp, strict=True))
    path.write_text(f"{header}#      x          Cp\n{rows}\n")
    return path


def test_cli_two_cp_files_with_their_angles(tmp_path, capsys, targets):
    a = _cp_file(tmp_path / "a.cp", targets[0], "# alpha = 0\n")
    b = _cp_file(tmp_path / "b.cp", targets[2], " NACA 2412 fit\n Alfa =   8.00000\n")
    out_dir = tmp_path / "run"
    argv = ["airfoil", "design", "--start", "0012", "--target", a, b, "--params", "cst:8"]
    assert main([str(v) for v in [*argv, "--out", out_dir, "--json"]]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["alpha_deg"] == [0.0, 8.0] and out["target"] == ["a", "b"]
    assert [p["alpha_deg"] for p in out["points"]] == [0.0, 8.0]
    for p in out["points"]:
        assert p["rms_dcp"] < 1e-4 and p["cd"] is None
        assert set(p["surfaces"]) == {"upper", "lower"}
    assert out["points"][1]["cl"] - out["points"][0]["cl"] == pytest.approx(0.96, abs=0.05)
    assert out["max_shape_error"] is None  # Cp files: no target shape
    assert out["rms_dcp"] == pytest.approx(
        np.sqrt(np.mean([p["rms_dcp"] ** 2 for p in out["points"]]))
    )
    saved = json.loads((out_dir / "result.json").read_text())
    assert saved["points"] == out["points"]
    # the pictures: one Cp figure per point and the grid, all PNG, all in the report
    page = (out_dir / "report.html").read_text()
    for name in ("cp.png", "cp_alpha0.png", "cp_alpha8.png", "shapes.png", "convergence.png"):
        assert (out_dir / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
        assert f'src="{name}"' in page
    assert "Design points" in page and "Remaining Cp difference per surface" in page
    # text output: a line per point and the remaining dCp per surface
    assert main([str(v) for v in [*argv, "--alpha", "0", "8", "--out", tmp_path / "t"]]) == 0
    text = capsys.readouterr().out
    assert text.startswith("PARQNM: rms dCp") and "alpha 8 upper: rms" in text


def test_cli_airfoil_target_json_keys_and_pictures(tmp_path, capsys):
    out_dir = tmp_path / "run"
    argv = ["airfoil", "design", "--start", "0012", "--target", "4412", "--alpha", "2", "6"]
    argv += ["--params", "cst:8", "--cl-max", "1.1", "--out", out_dir, "--json"]
    assert main([str(v) for v in argv]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["alpha_deg"] == [2.0, 6.0] and len(out["points"]) == 2
    assert 0 < out["max_shape_error"] < 0.02  # the real NACA 4412: near, not exact with CST-8
    assert out["te_gap"] == pytest.approx(naca("4412").te_gap, abs=2e-5)
    at2, at6 = out["constraints"]  # one bound for both points
    assert at2["alpha_deg"] == 2.0 and at2["satisfied"] and at2["violation"] == 0.0
    assert at6["quantity"] == "cl" and at6["alpha_deg"] == 6.0 and at6["bound"] == 1.1
    assert at6["value"] == out["points"][1]["cl"] and at6["satisfied"]
    page = (out_dir / "report.html").read_text()
    assert "Constraints (quadratic penalty)" in page
    assert "Start, target and designed shapes" in page  # the target airfoil is drawn
    for key in ("rms_dcp", "rms_dcp_start", "evaluations", "wall_time", "success", "te_gap"):
        assert key in out  # the single-point keys stay
    # one angle: the single-point keys as before, alpha a number, one point
    argv = ["airfoil", "design", "--start", "0012", "--target", "2412", "--alpha", "4"]
    argv += ["--params", "cst:4", "--maxfev", "60", "--out", tmp_path / "one", "--json"]
    assert main([str(v) for v in argv]) == 0
    one = json.loads(capsys.readouterr().out)
    assert one["alpha_deg"] == 4.0 and one["target"] == "NACA 2412" and len(one["points"]) == 1
    assert one["points"][0]["rms_dcp"] == pytest.approx(one["rms_dcp"], rel=1e-12)


def one_error_line(capsys, argv, needle):
    assert main([str(a) for a in argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("aerolab: error:"), err
    assert needle in err, err


def test_cli_errors_exit_2_with_one_line(tmp_path, capsys, targets):
    a = targets[0].to_file(tmp_path / "a.cp")  # names 0 deg
    b = targets[2].to_file(tmp_path / "b.cp")  # names 8 deg
    base = ["airfoil", "design", "--start", "0012", "--out", tmp_path / "o"]
    one_error_line(
        capsys, [*base, "--target", a, b, "--alpha", "0"], "2 Cp files for 1 angle (--alpha)"
    )
    one_error_line(capsys, [*base, "--target", a, "--alpha", "0", "8"], "1 Cp file for 2 angles")
    one_error_line(capsys, [*base, "--target", a, b, "--alpha", "0", "4"], "b.cp, line 1")
    one_error_line(capsys, [*base, "--target", "2412", "4412", "--alpha", "0", "4"], "no such Cp")
    one_error_line(capsys, [*base, "--target", "2412"], "--alpha is needed")
    one_error_line(capsys, [*base, "--target", "2412", "--alpha", "2", "2"], "both at 2 deg")
    one_error_line(
        capsys, [*base, "--target", "2412", "--alpha", "2", "4", "--weights", "1"], "--weights"
    )
    one_error_line(
        capsys,
        [*base, "--target", "2412", "--alpha", "2", "4", "6", "--cl-min", "0.1", "0.2"],
        "--cl-min: 2 values for 3 design points",
    )
    one_error_line(
        capsys,
        [*base, "--target", "2412", "--alpha", "2", "--cl-min", "0.5", "--cl-max", "0.4"],
        "cl-min lies above cl-max",
    )
    one_error_line(
        capsys,
        [*base, "--target", "2412", "--alpha", "2", "--closed-te", "--te-gap", "0.01"],
        "--closed-te",
    )
    one_error_line(
        capsys, [*base, "--target", "2412", "--alpha", "2", "--te-gap", "0.5"], "--te-gap"
    )
    one_error_line(
        capsys,
        [*base, "--target", "2412", "--alpha", "2", "--min-max-thickness", "0.7"],
        "--min-max-thickness",
    )
    one_error_line(
        capsys, [*base, "--target", "2412", "--alpha", *[str(a) for a in range(21)]], "at most 20"
    )
    assert not (tmp_path / "o").exists()  # nothing written before the inputs are checked


@pytest.mark.skipif(not xfoil.available(), reason="xfoil is not installed")
def test_xfoil_gives_every_point_in_one_process(fit, targets):
    param, _, v, _ = fit
    panel = CpMismatch(targets[:2], param).solve(v)
    real = CpMismatch(targets[:2], param, solver="xfoil").solve(v)
    assert real.cp.shape == panel.cp.shape == (1, 2, 161) and real.cd is None
    np.testing.assert_allclose(real.cl, panel.cl, atol=2e-3)
    np.testing.assert_allclose(real.cm, panel.cm, atol=2e-3)
    np.testing.assert_allclose(real.cp[0, :, 5:-5], panel.cp[0, :, 5:-5], atol=2e-2)


def test_a_multipoint_journal_resumes_and_binds_to_its_angles(tmp_path, capsys):
    journal = tmp_path / "j.jsonl"
    argv = ["airfoil", "design", "--start", "0012", "--target", "2412", "--params", "cst:4"]
    argv += ["--rms-goal", "0.05", "--journal", journal, "--json"]
    first = json.loads(_cli(capsys, [*argv, "--alpha", "2", "6", "--out", tmp_path / "a"]))
    again = json.loads(_cli(capsys, [*argv, "--alpha", "2", "6", "--out", tmp_path / "b"]))
    assert again["points"] == first["points"] and again["evaluations"] == first["evaluations"]
    stats = json.loads((tmp_path / "b" / "result.json").read_text())["run"]["optimize"]
    assert stats["evaluations"]["computed"] == 0 and stats["evaluations"]["replayed"] > 0
    # the same journal for other angles is another problem
    one_error_line(
        capsys, [*argv, "--alpha", "2", "8", "--out", tmp_path / "c"], "objective.target"
    )


def _cli(capsys, argv):
    assert main([str(a) for a in argv]) == 0
    return capsys.readouterr().out


def test_objective_residuals_square_to_the_objective(fit, targets):
    """For a least-squares method on the whole objective: Cp residuals, thickness shortfalls
    and constraint violations, whose sum of squares is the objective."""
    param, x0, v, _ = fit
    fun = CpMismatch(
        targets,
        param,
        min_thickness=0.125,
        constraints=Constraints(cl_max=[0.1, 0.5, 0.9], cm_min=-0.05, min_max_thickness=0.13),
    )
    V = np.vstack([x0, v, 0.5 * (x0 + v)])
    R = fun.objective_residuals(V)
    assert R.shape == (3, 360 + 61 + 4 * 3 + 2)
    np.testing.assert_allclose(np.sum(R**2, axis=1), fun(V), rtol=1e-12)
    assert np.all(fun(V) > fun.mismatch(V))  # every bound and the floor act on these


def test_auto_matches_an_exact_section_at_three_angles_and_keeps_a_bound():
    """The default parameterization (``auto``: CST-8, then normal modes by Levenberg-Marquardt)
    on the real NACA 4412 at 0, 4 and 8 degrees, from NACA 0012: the issue's bars at every
    point."""
    goals = [TargetCp.from_airfoil(naca("4412"), a) for a in ALPHAS]
    run = design(goals, naca("0012"))
    assert run.params == "auto" and run.evaluations <= 3000
    for p in run.points:
        assert p.rms_dcp <= 2e-3, p.alpha_deg
    assert run.max_shape_error <= 2e-3
    bounded = design(goals, naca("0012"), constraints=Constraints(cl_max=[None, 0.8, None]))
    [row] = bounded.constraints
    assert row["satisfied"] and row["value"] == pytest.approx(0.8, abs=1e-3)
    assert bounded.points[1].cl == row["value"] < run.points[1].cl - 0.1
