"""Inverse design: NACA 0012 to the Cp of NACA 2412 at 4 degrees with 16 CST variables.

The target whose exact answer lies in the design space is the CST (8 + 8) least-squares fit of
NACA 2412: matching its Cp must recover its shape. The exact NACA 2412 is not a CST-8 shape; its
Cp can only be matched to the representation floor (rms about 1e-2 on these stations), which the
independent check below (Gauss-Newton by SciPy's least_squares on the same residuals) confirms.
"""

from __future__ import annotations

import json
import pickle
from dataclasses import dataclass

import numpy as np
import pytest

from aerolab.airfoil import naca
from aerolab.airfoil.inverse import (
    CpMismatch,
    Preconditioned,
    TargetCp,
    design,
    sensitivity_scaling,
    stations,
)
from aerolab.airfoil.parameterization import CST, parse_spec
from aerolab.errors import EvaluationError, InputError
from aerolab.results import Result, Status


@pytest.fixture(scope="module")
def cst_2412():
    param, _ = CST.from_airfoil(naca("0012"), 8)
    v = param.fit(naca("2412"))
    return param, v, param.airfoil(v, "NACA 2412 (CST-8 fit)")


@pytest.fixture(scope="module")
def target(cst_2412):
    # on the CST's own nodes (n_panels=None), those of the cst:8 designs: the answer is exact
    return TargetCp.from_airfoil(cst_2412[2], 4.0, n_panels=None)


@pytest.fixture(scope="module")
def parqnm_run(target):
    return design(target, naca("0012"), "cst:8", method="parqnm")


def test_objective_is_picklable_batched_and_zero_at_the_target(cst_2412, target):
    param, v, _ = cst_2412
    fun = CpMismatch(target, param)
    assert fun(v) < 1e-24
    _, x0 = CST.from_airfoil(naca("0012"), 8)
    batch = fun(np.vstack([x0, v, 0.5 * (x0 + v)]))
    assert batch.shape == (3,)
    assert batch[0] == pytest.approx(fun(x0), rel=1e-12)
    assert batch[0] > 1e-3 and batch[2] < batch[0]
    again = pickle.loads(pickle.dumps(fun))
    assert again(x0) == fun(x0)
    # the mismatch is the mean square over 2 x 60 stations
    r = fun.residuals(x0[None])
    assert r.shape == (1, 120)
    tu, tl = target.at(fun.xs)
    cu, cl = fun.surface_cp(x0[None])
    msq = 0.5 * (np.mean((cu - tu) ** 2) + np.mean((cl - tl) ** 2))
    assert fun(x0) == pytest.approx(msq, rel=1e-12)


def test_parqnm_reaches_the_goal(parqnm_run, cst_2412):
    run = parqnm_run
    assert run.rms_dcp_start > 0.1  # NACA 0012 starts far off
    assert run.rms_dcp <= 1e-3
    assert run.evaluations_to(1e-3) <= 800
    assert run.evaluations <= 800
    assert run.method == "parqnm" and run.result.success
    # the shape is recovered: the target's coefficients, hence its contour
    _, v, target_foil = cst_2412
    base = run.airfoil
    assert np.max(np.abs(base.y - target_foil.y)) < 2e-4
    # and it is, physically, a NACA 2412: 2 % camber near 40 % chord, 12 % thick
    xs = np.linspace(0.05, 0.95, 91)
    camber = base.camber(xs)
    assert camber.max() == pytest.approx(0.02, abs=1e-3)
    assert xs[np.argmax(camber)] == pytest.approx(0.4, abs=0.06)
    assert base.max_thickness == pytest.approx(0.12, abs=2e-3)
    # convergence history: starts at the start value, ends at the result
    assert run.history_rms[0] == pytest.approx(run.rms_dcp_start, rel=1e-9)
    assert run.history_rms[-1] == pytest.approx(run.rms_dcp, rel=1e-6)
    assert np.all(np.diff(run.history_evaluations) > 0)
    d = run.to_dict()
    assert d["rms_dcp"] == run.rms_dcp and d["evaluations"] == run.evaluations
    assert d["wall_time"] > 0


def test_design_result_follows_the_contract_and_names_its_parameters(parqnm_run, cst_2412):
    run = parqnm_run
    assert isinstance(run, Result)
    assert run.success and run.status == Status.SUCCESS and run.message == run.result.message
    d = json.loads(run.to_json(), parse_constant=lambda token: pytest.fail(token))
    assert d["success"] is True and d["status"] == 0 and d["message"] == run.message
    # the design variables in the parameterization's own terms, though the optimizer worked on
    # the preconditioned ones
    param, x0 = parse_spec("cst:8", naca("0012"))
    assert run.parameters.names == param.parameters().names
    np.testing.assert_allclose(run.parameters_start.values(), x0, rtol=1e-12)
    np.testing.assert_allclose(param.airfoil(run.parameters.values()).y, run.airfoil.y, atol=1e-14)
    np.testing.assert_allclose(run.parameters.values(), cst_2412[1], atol=1e-3)
    rows = d["parameters"]
    assert [r["name"] for r in rows] == list(run.parameters.names)
    assert rows[0]["start"] == run.parameters_start["cst_upper_0"].value
    assert rows[0]["final"] == run.parameters["cst_upper_0"].value
    assert rows[0]["lower"] is None and rows[0]["upper"] is None  # unbounded: JSON null
    assert rows[0]["units"] == "chord"


@dataclass(frozen=True)
class _Frozen:
    """A parameterization whose shape does not depend on its variables."""

    n_vars: int = 2
    name: str = "frozen"

    def coordinates(self, V):
        a = naca("0012", 80)
        k = np.atleast_2d(V).shape[0]
        return np.tile(a.x, (k, 1)), np.tile(a.y, (k, 1))


def test_a_design_space_without_effect_is_a_failed_evaluation(target):
    with pytest.raises(EvaluationError, match="does not depend"):
        sensitivity_scaling(target, _Frozen(), np.zeros(2))


def test_result_numbers_are_those_of_the_objective(target):
    # the best and start points are solved in one final batch: the numbers must still be the
    # objective's own, the start value with its thickness penalty (0.13: above NACA 0012)
    run = design(target, naca("0012"), "cst:8", min_thickness=0.13, options={"maxfev": 100})
    param, x0 = parse_spec("cst:8", naca("0012"), n_panels=160)
    pre = Preconditioned(param, x0, sensitivity_scaling(target, param, x0))
    fun = CpMismatch(target, pre, min_thickness=0.13)
    best, start = run.result.x[None], np.zeros((1, x0.size))
    assert run.rms_dcp == pytest.approx(np.sqrt(fun.mismatch(best)[0]), rel=1e-9)
    assert run.rms_dcp_start == pytest.approx(np.sqrt(fun.mismatch(start)[0]), rel=1e-9)
    assert run.history_rms[0] ** 2 == pytest.approx(fun(start[0]), rel=1e-9)
    assert run.history_rms[0] > 2 * run.rms_dcp_start  # the penalty is in the start value
    cu, cl = fun.surface_cp(best)
    np.testing.assert_allclose(run.cp_upper, cu[0], rtol=0, atol=1e-10)
    np.testing.assert_allclose(run.cp_lower, cl[0], rtol=0, atol=1e-10)


def test_qnmdif_by_name_converges(target):
    run = design(target, naca("0012"), "cst:8", method="qnmdif")
    assert run.method == "qnmdif"
    assert run.rms_dcp <= 1e-3
    assert run.evaluations <= 800


def test_process_pool_gives_the_same_answer(target, parqnm_run):
    pooled = design(target, naca("0012"), "cst:8", executor=2)
    assert pooled.rms_dcp == pytest.approx(parqnm_run.rms_dcp, rel=1e-6, abs=1e-12)
    np.testing.assert_allclose(pooled.result.x, parqnm_run.result.x, atol=1e-8)
    assert pooled.evaluations == parqnm_run.evaluations


def test_preconditioning_is_what_makes_it_converge(target):
    # without the sensitivity scaling the 16 CST coefficients are badly conditioned: the same
    # method does not reach the goal in 400 evaluations (with it: about 200)
    plain = design(target, naca("0012"), "cst:8", precondition=False, options={"maxfev": 400})
    assert plain.preconditioning_evaluations == 0
    assert plain.rms_dcp > 1e-3
    param, x0 = CST.from_airfoil(naca("0012"), 8)
    T = sensitivity_scaling(target, param, x0)
    pre = Preconditioned(param, x0, T)
    np.testing.assert_allclose(pre.to_base(np.zeros(16)), x0)
    z = np.linspace(-1, 1, 16)
    np.testing.assert_allclose(pre.from_base(pre.to_base(z))[0], z, atol=1e-8)


def test_true_naca2412_reaches_the_representation_floor(target):
    # the real NACA 2412 as target: a CST-8 shape cannot match it exactly; SciPy's Gauss-Newton
    # (least_squares on the same residuals) gives the floor independently of our optimizer
    from scipy.optimize import least_squares

    true = TargetCp.from_airfoil(naca("2412"), 4.0)
    run = design(true, naca("0012"), "cst:8")
    param, x0 = CST.from_airfoil(naca("0012"), 8)
    fun = CpMismatch(true, param)
    ref = least_squares(lambda v: fun.residuals(v[None])[0], param.fit(naca("2412")))
    floor = float(np.sqrt(2 * ref.cost))
    assert 5e-3 < floor < 2e-2
    assert run.rms_dcp == pytest.approx(floor, rel=0.02)


def _write(path, text):
    path.write_text(text)
    return path


def test_target_from_cp_files(tmp_path, target, cst_2412):
    xs = stations()
    # one block around the contour (XFOIL's CPWR order)
    one = TargetCp.from_file(target.to_file(tmp_path / "contour.cp"), 4.0)
    for a, b in zip(one.at(xs), target.at(xs), strict=True):
        np.testing.assert_allclose(a, b, atol=2e-5)  # 7 decimals written
    # two blocks, one per surface, lower first and labelled, x descending in one of them
    lines = ["# lower surface"]
    lines += [f"{x:.8f} {c:.8f}" for x, c in zip(target.x_lower, target.cp_lower, strict=True)]
    lines += ["", "# upper surface"]
    lines += [
        f"{x:.8f} {c:.8f}" for x, c in zip(target.x_upper[::-1], target.cp_upper[::-1], strict=True)
    ]
    two = TargetCp.from_file(_write(tmp_path / "two.cp", "\n".join(lines) + "\n"), 4.0)
    for a, b in zip(two.at(xs), target.at(xs), strict=True):
        np.testing.assert_allclose(a, b, atol=1e-5)  # 8 decimals written
    run = design(two, naca("0012"), "cst:8", rms_goal=1e-3)
    assert run.rms_dcp <= 1e-3
    assert run.result.message == "stopped by the callback"
    # bad files name the file and the line
    with pytest.raises(InputError, match=r"bad\.cp, line 4: expected 'x Cp'"):
        TargetCp.from_file(_write(tmp_path / "bad.cp", "x cp\n0 1\n0.1 0.5\n0.2 oops\n"), 4.0)
    with pytest.raises(InputError, match="at least 10 points"):
        TargetCp.from_file(_write(tmp_path / "short.cp", "0 1\n0.5 0\n1 0.1\n"), 4.0)
    with pytest.raises(InputError, match="cannot read"):
        TargetCp.from_file(tmp_path / "missing.cp", 4.0)


def test_a_cp_target_must_be_a_pressure_distribution(tmp_path, target):
    """Issue 14: coordinate files, x in percent, -Cp, unreadable files: one error naming the
    file (and what to use instead)."""
    foil = naca("2412", 120)
    selig = foil.to_file(tmp_path / "selig.dat")
    with pytest.raises(InputError, match=r"selig\.dat: this looks like an airfoil coordinate"):
        TargetCp.from_file(selig, 4.0)
    with pytest.raises(InputError, match="--target-airfoil"):
        TargetCp.from_file(selig, 4.0)
    lednicer = foil.to_file(tmp_path / "led.dat", fmt="lednicer")
    with pytest.raises(InputError, match=r"led\.dat, line 2: .*header of a Lednicer"):
        TargetCp.from_file(lednicer, 4.0)
    headless = lednicer.read_text().splitlines()
    headless = _write(tmp_path / "headless.dat", "\n".join(headless[:1] + headless[3:]))
    with pytest.raises(InputError, match="looks like an airfoil coordinate file"):
        TargetCp.from_file(headless, 4.0)
    x = np.concatenate([target.x_upper[::-1], target.x_lower[1:]])
    cp = np.concatenate([target.cp_upper[::-1], target.cp_lower[1:]])
    percent = "\n".join(f"{100 * a:.5f} {b:.6f}" for a, b in zip(x, cp, strict=True))
    with pytest.raises(InputError, match="chord fractions"):
        TargetCp.from_file(_write(tmp_path / "percent.cp", percent), 4.0)
    big = "\n".join(f"{a:.6f} {3 * b:.6f}" for a, b in zip(x, cp, strict=True))
    with pytest.raises(InputError, match=r"big\.cp, line \d+: Cp .* above 2"):
        TargetCp.from_file(_write(tmp_path / "big.cp", big), 4.0)
    (tmp_path / "latin.cp").write_bytes(b"# x Cp \xb0\n0 1\n")
    with pytest.raises(InputError, match=r"latin\.cp, line 1: not UTF-8"):
        TargetCp.from_file(tmp_path / "latin.cp", 4.0)
    (tmp_path / "blank.cp").write_text("\n\n  \n")
    with pytest.raises(InputError, match="only blank lines"):
        TargetCp.from_file(tmp_path / "blank.cp", 4.0)
    with pytest.raises(InputError, match="is a directory"):
        TargetCp.from_file(tmp_path, 4.0)
    # a Cp at zero lift of a symmetric section (surfaces alike) is a pressure distribution
    zero = TargetCp.from_airfoil(naca("0012"), 0.0, n_panels=None).to_file(tmp_path / "zero.cp")
    assert TargetCp.from_file(zero, 0.0).x_upper.size == 81


def test_closed_trailing_edge_constraint(target):
    assert naca("2412").te_gap > 2e-3  # the target and the start have open trailing edges
    run = design(target, naca("0012"), "cst:8", closed_te=True, rms_goal=5e-3)
    assert run.airfoil.te_gap < 1e-12
    assert run.start.te_gap < 1e-12
    free = design(target, naca("0012"), "cst:8", rms_goal=5e-3)
    assert free.airfoil.te_gap == pytest.approx(naca("0012").te_gap, rel=1e-3)


def test_thickness_constraint_acts():
    # positive thickness: a crossed contour is penalized, a normal one is not
    param, x0 = CST.from_airfoil(naca("0012"), 8)
    crossed = param.fit(naca("0006"))
    crossed[13:] += [0.1, 0.2, 0.2]  # lower surface pushed above the upper one aft
    fun = CpMismatch(TargetCp.from_airfoil(naca("0012"), 0.0), param)
    assert fun.thickness_violation(np.vstack([x0, crossed])).tolist()[0] == 0.0
    assert fun.thickness_violation(crossed[None])[0] > 1e-6
    # a thickness floor: matching the Cp of a 6 % section from a 12 % one, with the thickness
    # held above 80 % of NACA 0012's, stops at the floor; without the floor it goes through it
    xt = np.r_[stations(), 1.0]
    floor = 0.8 * naca("0012").thickness(xt)
    floor[-1] = 0.0
    thin = TargetCp.from_airfoil(naca("0006"), 0.0)
    options = {"maxfev": 400}
    free = design(thin, naca("0012"), "cst:8", options=options)
    held = design(thin, naca("0012"), "cst:8", options=options, min_thickness=floor)
    assert np.min(free.airfoil.thickness(xt) - floor) < -0.02
    assert np.min(held.airfoil.thickness(xt) - floor) > -2e-3
    assert held.rms_dcp > 5 * free.rms_dcp
    with pytest.raises(InputError, match="min_thickness"):
        CpMismatch(thin, param, min_thickness=np.ones(5))


@pytest.mark.slow
def test_xfoil_as_the_solver_on_two_processes(cst_2412):
    from aerolab.airfoil import xfoil

    if not xfoil.available():
        pytest.skip("xfoil is not installed (run ./install.sh)")
    target = TargetCp.from_airfoil(cst_2412[2], 4.0, solver="xfoil")
    run = design(target, naca("0012"), "cst:8", solver="xfoil", executor=2, rms_goal=2e-3)
    assert run.solver == "xfoil" and run.result.evaluations.failed == 0
    assert run.rms_dcp <= 2e-3 < 0.1 < run.rms_dcp_start
    # the panel solver agrees with XFOIL on the designed shape's Cp (both inviscid)
    from aerolab.airfoil.inverse import rms_against

    assert rms_against(target, run.airfoil, run.xs) < 5e-3


def test_hicks_henne_bumps_at_a_mach_number():
    # Hicks-Henne bumps on the start shape, Karman-Tsien Cp at M = 0.3: the target is NACA 0012
    # with a bump of the same family, so it is reachable
    from aerolab.airfoil.parameterization import HicksHenne

    start = naca("0012")
    hh = HicksHenne(start.repanel(160), 4, 4)
    bump = np.array([0.0, 0.004, 0.0, 0.0, 0.0, 0.0, -0.003, 0.0])
    target = TargetCp.from_airfoil(hh.airfoil(bump, "bumped"), 2.0, mach=0.3, n_panels=None)
    run = design(target, start, (hh, np.zeros(8)), rms_goal=1e-4, options={"maxfev": 400})
    assert run.target.mach == 0.3 and run.params == "HicksHenne"
    assert run.rms_dcp_start > 0.01 and run.rms_dcp <= 1e-4
    np.testing.assert_allclose(run.airfoil.y, hh.airfoil(bump).y, atol=2e-4)
