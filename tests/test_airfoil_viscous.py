"""XFOIL per-point timeouts and reasons, and viscous inverse design (issue 10, part 3).

A hung XFOIL point is made with a stand-in executable (``$AEROLAB_XFOIL``): a script that runs
the real XFOIL on the command script up to a chosen line, prints its output, and then hangs, the
way an XFOIL stuck in a point does. Skipped when xfoil is absent and CI is unset.
"""

from __future__ import annotations

import json
import os
import sys
import time

import numpy as np
import pytest

from aerolab.airfoil import naca, xfoil
from aerolab.results import Status


@pytest.fixture(scope="module", autouse=True)
def need_xfoil():
    if not xfoil.available():
        if os.environ.get("CI"):
            pytest.fail("xfoil is not installed, and CI is set: install.sh must install it")
        pytest.skip("xfoil is not installed (run ./install.sh)")


HANG = """#!{python}
# stand-in for xfoil: the real one up to the line in $AEROLAB_TEST_HANG, then a hang
import os, subprocess, sys, time
lines = sys.stdin.read().split("\\n")
hang = os.environ.get("AEROLAB_TEST_HANG", "no line hangs")
head = lines[: lines.index(hang)] + ["", "", "", "QUIT", ""] if hang in lines else lines
out = subprocess.run([{real!r}], input="\\n".join(head), capture_output=True, text=True)
sys.stdout.write(out.stdout)
sys.stdout.flush()
if hang in lines:
    time.sleep(600)
sys.exit(out.returncode)
"""


@pytest.fixture
def hanging_xfoil(tmp_path, monkeypatch):
    """Make XFOIL hang on the command line given to the returned function."""
    real = xfoil.executable()
    script = tmp_path / "xfoil"
    script.write_text(HANG.format(python=sys.executable, real=real))
    script.chmod(0o755)
    monkeypatch.setenv("AEROLAB_XFOIL", str(script))

    def on(line: str) -> None:
        monkeypatch.setenv("AEROLAB_TEST_HANG", line)

    return on


def test_xfoil_words_are_kept_per_point():
    res = xfoil.run(naca("0012"), [2.0, 25.0], re=1e6, iterations=30)
    assert res.converged.tolist() == [True, False]
    assert res.reasons[0] == "converged"
    assert "VISCAL:  Convergence failed".replace("  ", " ") in res.reasons[1]
    d = json.loads(res.to_json())
    assert d["reasons"] == list(res.reasons)


def test_a_hung_point_loses_only_itself(hanging_xfoil):
    alphas = [0.0, 2.0, 3.0, 4.0, 6.0]
    ref = xfoil.run(naca("2412"), alphas, re=1e6)
    assert ref.all_converged
    hanging_xfoil("ALFA 3.0000")
    t0 = time.perf_counter()
    res = xfoil.run(naca("2412"), alphas, re=1e6, point_timeout=1.0)
    took = time.perf_counter() - t0
    assert res.converged.tolist() == [True, True, False, True, True]
    assert res.reasons[2].startswith("timed out after 1 s")
    assert np.isnan(res.cl[2]) and np.isnan(res.cd[2])
    keep = [0, 1, 3, 4]
    # the points before the hang come from the same process as the reference ...
    np.testing.assert_allclose(res.cl[:2], ref.cl[:2], atol=1e-4)
    np.testing.assert_allclose(res.cd[:2], ref.cd[:2], rtol=1e-3)
    # ... those after from a fresh one, cold-started at 4 degrees: the same answer to XFOIL's
    # convergence tolerance
    np.testing.assert_allclose(res.cl[keep], ref.cl[keep], atol=2e-3)
    np.testing.assert_allclose(res.cd[keep], ref.cd[keep], rtol=0.03)
    assert res.status == Status.FAILED and "1 of 5 points did not converge" in res.message
    assert "timed out" in res.message
    assert took < 30  # the hang was cut, not waited out (its stand-in sleeps 600 s)


def test_a_hung_airfoil_inside_a_batch_loses_only_itself(hanging_xfoil):
    foils = [naca(c) for c in ("0012", "2412", "4412", "0010")]
    ref = xfoil.run_many(foils, [3.0], re=1e6, cp=True)
    hanging_xfoil("LOAD a1.dat")  # the second airfoil hangs (while loading)
    got = xfoil.run_many(foils, [3.0], re=1e6, cp=True, point_timeout=1.0)
    assert [r.converged[0] for r in got] == [True, False, True, True]
    assert got[1].reasons[0].startswith("timed out after 1 s") and got[1].cp[0] is None
    for i in (0, 2, 3):
        assert got[i].success and got[i].cl[0] == pytest.approx(ref[i].cl[0], abs=1e-4)
        assert got[i].cd[0] == pytest.approx(ref[i].cd[0], rel=1e-3)
        np.testing.assert_allclose(got[i].cp[0], ref[i].cp[0], atol=2e-4)
        assert got[i].x is not None and got[i].x.size == ref[i].x.size


def test_sweep_passes_the_point_timeout(hanging_xfoil):
    foils = [naca("0012", 100), naca("2412", 100)]
    hanging_xfoil("ALFA 5.0000")
    res = xfoil.sweep(foils, [2.0, 5.0, 6.0], executor=2, re=1e6, point_timeout=1.0)
    for r in res:
        assert r.converged.tolist() == [True, False, True]
        assert "timed out after 1 s" in r.reasons[1]


def test_whole_process_timeout_keeps_finished_points(hanging_xfoil):
    hanging_xfoil("ALFA 5.0000")
    res = xfoil.run(naca("0012"), [2.0, 5.0, 6.0], re=1e6, timeout=3.0)
    assert res.converged.tolist() == [True, False, False]
    assert res.status == Status.FAILED and "timed out after 3 s" in res.message
    assert res.reasons[2] == "xfoil timed out after 3 s"


def test_bad_point_timeout_is_an_input_error():
    from aerolab.errors import InputError

    with pytest.raises(InputError, match="point_timeout"):
        xfoil.run(naca("0012"), [2.0], point_timeout=-1)


def test_a_stalled_viscous_point_converges_when_retried_from_a_neighbouring_angle():
    # NACA 0012 at 2 deg, Re 1e6, 120 XFOIL panels: XFOIL's Newton iteration stalls (rms
    # residual constant from its 5th iteration on) when the point is run alone
    foil, kw = naca("0012", 160), {"re": 1e6, "n_panels": 120, "cp": True}
    alone = xfoil.run_many([foil], [2.0], **kw)[0]
    assert not alone.converged[0] and "VISCAL" in alone.reasons[0]
    got = xfoil.run_many([foil, naca("2412", 160)], [2.0], retry=True, **kw)
    assert [r.success for r in got] == [True, True]
    assert got[0].reasons == ("converged",) and got[0].message == "converged"
    # the same point as XFOIL's own sweep from -1 deg: one boundary-layer solution
    ref = xfoil.run(foil, [-1.0, 2.0], **kw)
    assert ref.converged.all()
    np.testing.assert_allclose(got[0].cp[0], ref.cp[1], atol=2e-5)
    assert got[0].cl[0] == pytest.approx(ref.cl[1], abs=1e-4)
    assert got[0].cd[0] == pytest.approx(ref.cd[1], rel=1e-3)
    assert got[0].xtr_top[0] == pytest.approx(ref.xtr_top[1], abs=1e-3)
    assert got[0].x.size == ref.x.size == got[0].cp[0].size
    # the design that converged at once is what it is without the retry
    plain = xfoil.run(naca("2412", 160), [2.0], **kw)
    np.testing.assert_array_equal(got[1].cp[0], plain.cp[0])


def test_a_retried_point_that_fails_again_keeps_xfoils_words():
    res = xfoil.run_many([naca("0012")], [2.0, 25.0], re=1e6, iterations=30, retry=True)[0]
    assert res.converged.tolist() == [True, False]
    assert res.status == Status.NOT_CONVERGED and res.message == "1 of 2 points did not converge"
    assert "VISCAL: Convergence failed".replace("  ", " ") in res.reasons[1]


def test_a_timed_out_point_is_not_retried(hanging_xfoil, monkeypatch):
    calls = []
    real = xfoil.run_many

    def counted(*args, **kwargs):
        calls.append(args[1])
        return real(*args, **kwargs)

    monkeypatch.setattr(xfoil, "run_many", counted)
    hanging_xfoil("ALFA 3.0000")
    res = real([naca("2412")], [2.0, 3.0], re=1e6, point_timeout=1.0, retry=True)[0]
    assert res.converged.tolist() == [True, False]
    assert res.reasons[1].startswith("timed out after 1 s")
    assert calls == []  # no retry ran (run_many calls itself only for a retry)
    # a point that stalls is retried: once from alpha - 3 deg (it converges then)
    res = real([naca("0012", 160)], [2.0], re=1e6, n_panels=120, retry=True)[0]
    assert res.success and [list(a) for a in calls] == [[-1.0, 2.0]]


# ----------------------------------------------------------------------------- viscous design
RE, ALPHA, PANELS = 1e6, 4.0, 120


@pytest.fixture(scope="module")
def cst8():
    """CST-8 of NACA 0012 (the start) and NACA 2412 as its CST-8 fit (a realizable target)."""
    from aerolab.airfoil.parameterization import CST

    start = naca("0012", 160)
    param, x0 = CST.from_airfoil(start, 8)
    return start, param, x0, param.airfoil(param.fit(naca("2412")), "NACA 2412 (CST-8 fit)")


def test_viscous_design_reaches_a_realizable_viscous_target(cst8):
    from aerolab.airfoil.geometry import shape_error
    from aerolab.airfoil.inverse import TargetCp, design, interp_sorted, split_surfaces

    start, _, _, shape = cst8
    target = TargetCp.from_airfoil(shape, ALPHA, solver="xfoil", re=RE, xfoil_panels=PANELS)
    run = design(
        target,
        start,
        "cst:8",
        solver="xfoil",
        re=RE,
        xfoil_panels=PANELS,
        rms_goal=3e-3,
        options={"maxfev": 800},
    )
    assert run.rms_dcp_start > 0.1
    assert run.rms_dcp <= 3e-3 and run.re == RE
    # the designed shape on its own, in a fresh XFOIL run: its viscous Cp matches the target's
    ref = xfoil.run(shape, [ALPHA], re=RE, n_panels=PANELS, cp=True)
    got = xfoil.run(run.airfoil, [ALPHA], re=RE, n_panels=PANELS, cp=True)
    assert got.success and ref.success
    (xu, cu), (xl, cl) = split_surfaces(got.x, got.cp[0])
    tu, tl = target.at(run.xs)
    du, dl = interp_sorted(run.xs, xu, cu) - tu, interp_sorted(run.xs, xl, cl) - tl
    rms = float(np.sqrt(0.5 * (np.mean(du**2) + np.mean(dl**2))))
    assert rms == pytest.approx(run.rms_dcp, rel=0.02)
    assert got.cl[0] == pytest.approx(ref.cl[0], abs=0.01)  # start: CL 0.44 against 0.69
    assert got.cd[0] == pytest.approx(ref.cd[0], rel=0.03)
    assert got.xtr_top[0] == pytest.approx(ref.xtr_top[0], abs=0.03)
    assert shape_error(run.airfoil, shape) < 4e-3  # start: 2.0e-2 (the camber)
    d = run.to_dict()
    assert d["re"] == RE and d["ncrit"] == 9.0
    assert (
        d["failed_evaluations"]
        == run.result.evaluations.failed
        == len(run.result.evaluations.errors)
    )


def test_a_failed_viscous_point_is_flagged_with_xfoils_words_and_the_batch_kept(cst8):
    from aerolab.airfoil.inverse import CpMismatch, TargetCp
    from aerolab.optimize.evaluate import BatchFailures, Evaluator

    start, param, x0, shape = cst8
    target = TargetCp.from_airfoil(shape, ALPHA, solver="xfoil", re=RE, xfoil_panels=PANELS)
    fun = CpMismatch(target, param, "xfoil", re=RE, xfoil_panels=PANELS)
    # a wavy contour (CST coefficients +-0.35 in turn) on which XFOIL's boundary layer does not
    # converge at 4 degrees (nor with +-0.25 ... 0.5)
    bad = x0 + 0.35 * (-1.0) ** np.arange(x0.size)
    V = np.vstack([x0, bad, 0.5 * (x0 + param.fit(shape))])
    with pytest.raises(BatchFailures) as info:
        fun.evaluate(V)
    assert info.value.errors[0] is None and info.value.errors[2] is None
    assert "VISCAL: Convergence failed" in info.value.errors[1]
    with Evaluator(fun, x0.size, vectorized=True) as ev:
        values, errors = ev.evaluate(V)
        stats = ev.stats
    assert stats.computed == 3 and stats.failed == 1  # one batch, nothing evaluated again
    assert errors[1] == stats.errors[0] and "VISCAL" in errors[1]
    assert values[1] == np.inf
    # the others are exactly what they are alone (XFOIL starts each design afresh)
    assert values[0] == fun(V[0]) and values[2] == fun(V[2])
    assert values[0] > values[2] > 0


def test_cli_viscous_design_on_workers_goes_on_past_hung_points(hanging_xfoil, tmp_path):
    import subprocess

    hanging_xfoil("LOAD a3.dat")  # the 4th design of every chunk of 4 or more hangs
    out = tmp_path / "run"
    cmd = [
        sys.executable, "-m", "aerolab", "airfoil", "design", "--start", "NACA0012",
        "--target", "NACA2412", "--alpha", "3", "--re", "1e6", "--panels", "100",
        "--params", "cst:3", "--maxfev", "60", "--timeout", "1", "--workers", "2",
        "--out", str(out), "--json",
    ]  # fmt: skip
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout)
    assert summary["solver"] == "xfoil" and summary["re"] == 1e6
    assert summary["iterations"] >= 2 and summary["rms_dcp"] < 0.5 * summary["rms_dcp_start"]
    assert summary["failed_evaluations"] >= 2
    texts = [f["error"] for f in summary["failures"]]
    assert any("timed out after 1 s" in t for t in texts)
    saved = json.loads((out / "result.json").read_text())
    assert saved["failures"] == summary["failures"]
    assert saved["run"]["optimize"]["evaluations"]["failed"] == summary["failed_evaluations"]


def test_viscous_options_are_checked(tmp_path):
    import subprocess

    from aerolab.errors import InputError
    from aerolab.studies.airfoil_design import check_viscous

    cmd = [sys.executable, "-m", "aerolab", "airfoil", "design", "--start", "0012"]
    cmd += ["--target", "2412", "--alpha", "2", "--out", str(tmp_path / "r")]
    proc = subprocess.run(
        cmd + ["--re", "1e6", "--solver", "panel"], capture_output=True, text=True, timeout=120
    )
    assert proc.returncode == 2 and "--re needs --solver xfoil" in proc.stderr
    assert "Traceback" not in proc.stderr and not (tmp_path / "r").exists()
    for args, word in (
        (("xfoil", 10.0, 9.0, 30.0), "--re must be in"),
        (("xfoil", 1e6, 0.0, 30.0), "--ncrit must be in"),
        (("xfoil", 1e6, 9.0, -1.0), "--timeout must be in"),
        (("xfoil", 1e6, 9.0, float("nan")), "--timeout"),
    ):
        with pytest.raises(InputError, match=word):
            check_viscous(*args)
    check_viscous("xfoil", 1e6, 9.0, 0.5)


def _fails_where_negative(X):
    """A vectorized objective that fails on the points whose first coordinate is negative."""
    from aerolab.optimize.evaluate import BatchFailures

    X = np.atleast_2d(X)
    errors = [f"negative x0 {x[0]:g}" if x[0] < 0 else None for x in X]
    values = np.sum(X**2, axis=1)
    if any(errors):
        raise BatchFailures(values, errors)
    return values


@pytest.mark.parametrize("executor", [None, 2])
def test_evaluator_keeps_the_good_points_of_a_partly_failed_batch(executor):
    from aerolab.optimize.evaluate import Evaluator

    X = np.array([[1.0, 2.0], [-1.0, 0.0], [3.0, 1.0], [-2.0, 5.0], [0.5, 0.5]])
    with Evaluator(_fails_where_negative, 2, executor=executor, vectorized=True) as ev:
        values, errors = ev.evaluate(X)
        stats = ev.stats
    np.testing.assert_array_equal(values, [5.0, np.inf, 10.0, np.inf, 0.5])
    assert errors == [None, "negative x0 -1", None, "negative x0 -2", None]
    assert stats.computed == 5 and stats.failed == 2  # no point evaluated twice
    assert sorted(stats.errors) == ["negative x0 -1", "negative x0 -2"]


def test_refinement_jacobian_steps_around_failed_points():
    from aerolab.airfoil.refine import _jacobian

    rng = np.random.default_rng(3)
    A = rng.standard_normal((7, 4))
    r = rng.standard_normal(7)
    h = 1e-3
    plus = np.array([r + h * A[:, i] + 0.5 * h**2 for i in range(4)])  # a curvature term
    minus = np.array([r - h * A[:, i] + 0.5 * h**2 for i in range(4)])
    plus[1] = np.inf  # mode 1: only the minus point solved
    minus[2] = np.inf  # mode 2: only the plus point
    plus[3] = minus[3] = np.inf  # mode 3: neither
    J = _jacobian(plus, minus, r, h)
    np.testing.assert_allclose(J[:, 0], A[:, 0], atol=1e-12)  # central: exact here
    np.testing.assert_allclose(J[:, 1], A[:, 1], atol=1e-3)  # one-sided, O(h)
    np.testing.assert_allclose(J[:, 2], A[:, 2], atol=1e-3)
    assert np.all(J[:, 3] == 0.0)  # held this iteration
    assert _jacobian(plus[3:], minus[3:], r, h) is None


def _auto_viscous(section: str, alpha: float):
    """params="auto" from NACA 0012 to XFOIL's viscous Cp of the exact NACA ``section``."""
    from aerolab.airfoil.inverse import TargetCp, design

    shape = naca(section, 160)  # the exact section: no CST-8 shape matches it
    target = TargetCp.from_airfoil(shape, alpha, solver="xfoil", re=RE, xfoil_panels=PANELS)
    kw = {"solver": "xfoil", "re": RE, "xfoil_panels": PANELS, "n_panels": PANELS}
    return design(target, naca("0012", 160), "auto", rms_goal=3e-3, options={"maxfev": 1200}, **kw)


def test_auto_viscous_design_matches_the_exact_naca2412():
    from aerolab.airfoil.geometry import shape_error

    shape = naca("2412", 160)
    run = _auto_viscous("2412", 2.0)
    assert run.rms_dcp_start > 0.1 and run.rms_dcp <= 3e-3  # measured 2.3e-3 to 2.8e-3
    assert run.max_shape_error < 2e-3  # measured 2.7e-4 to 4.1e-4
    assert run.max_shape_error == pytest.approx(shape_error(run.airfoil, shape))
    assert run.result.evaluations.failed == len(run.result.evaluations.errors)


def test_auto_viscous_design_reaches_the_exact_naca2412_at_3_degrees():
    # before failed points were retried (xfoil.run_many retry), 22 % of XFOIL's points here did
    # not converge and the design stalled at rms 4.4e-3 (784 evaluations)
    run = _auto_viscous("2412", 3.0)
    assert run.rms_dcp_start > 0.1 and run.rms_dcp <= 3e-3  # measured 2.9e-3 (358 evaluations)
    assert run.max_shape_error < 2e-3  # measured 3.6e-4
    assert run.result.evaluations.failed < 0.1 * run.evaluations  # measured 15 of 358


def test_a_viscous_target_and_its_designs_carry_xfoils_transition_points():
    from aerolab.airfoil.inverse import CpMismatch, TargetCp, stations
    from aerolab.airfoil.parameterization import NormalModes

    shape = naca("23012", 160)
    target = TargetCp.from_airfoil(shape, 2.0, solver="xfoil", re=RE, xfoil_panels=PANELS)
    res = xfoil.run(shape, [2.0], re=RE, repanel=True, n_panels=PANELS)
    assert target.transition == pytest.approx((res.xtr_top[0], res.xtr_bottom[0]), abs=1e-4)
    assert 0.2 < target.transition[0] < 0.5 and 0.8 < target.transition[1] < 1.0
    assert TargetCp.from_airfoil(shape, 2.0).transition is None  # inviscid: none
    fun = CpMismatch(
        target,
        NormalModes(shape, 8, PANELS),
        solver="xfoil",
        re=RE,
        xs=stations(),
        xfoil_panels=PANELS,
    )
    values = fun.solve(np.zeros((2, 8)))
    assert values.xtr.shape == (2, 1, 2)
    np.testing.assert_allclose(values.xtr[0, 0], target.transition, atol=0.02)


def test_auto_viscous_design_gets_past_the_transition_jump_of_naca23012():
    # the stages with XFOIL's transition windows weighed down (refine.transition_weights): with
    # every station at full weight this design stalled at rms 3.8e-3 (972 evaluations) with the
    # shape bent by 1.7e-3 chord at 0.6-0.8 c on the lower surface
    run = _auto_viscous("23012", 2.0)
    assert run.rms_dcp_start > 0.1 and run.rms_dcp <= 3e-3  # measured 2.7e-3 (578 evaluations)
    assert run.max_shape_error < 1e-3  # measured 2.8e-4


def test_auto_viscous_design_to_a_cp_file_written_from_xfoil(tmp_path):
    # a Cp file has no transition point and its first refinement base was one XFOIL failed on:
    # the run stopped with "the panel solver failed on the refinement's base"; now the stage
    # steps off a failed base (refine._stage) and the windows use the designs' transition points
    from aerolab.airfoil.inverse import TargetCp, design

    res = xfoil.run(naca("23012", 160), [2.0], re=RE, cp=True, repanel=True, n_panels=PANELS)
    path = tmp_path / "cp.txt"
    rows = "".join(f"{x:9.5f} {c:9.5f}\n" for x, c in zip(res.x, res.cp[0], strict=True))
    path.write_text("# NACA 23012, XFOIL, Re 1e6, alpha = 2\n" + rows)
    target = TargetCp.from_file(path)
    assert target.transition is None
    kw = {"solver": "xfoil", "re": RE, "xfoil_panels": PANELS, "n_panels": PANELS}
    start = naca("0012", PANELS)  # as the CLI's --start NACA0012 --panels 120
    run = design(target, start, "auto", rms_goal=3e-3, options={"maxfev": 1200}, **kw)
    assert run.rms_dcp_start > 0.1 and run.rms_dcp <= 3e-3  # measured 2.1e-3 (582 evaluations)
