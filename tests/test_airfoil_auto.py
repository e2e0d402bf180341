"""Inverse design with ``params="auto"``: one paneling rule, normal modes, any realizable target.

Every realizable case starts from NACA 0012 (with the target's trailing-edge gap) and must reach
rms dCp <= 2e-3 at the 60 stations, a shape within 2e-3 chord of the true section everywhere
(`shape_error`), in at most 3000 evaluations.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from aerolab.airfoil import Airfoil, naca
from aerolab.airfoil.files import checked_contour
from aerolab.airfoil.geometry import shape_error
from aerolab.airfoil.inverse import TargetCp, design, rms_against, stations
from aerolab.airfoil.naca import camber5
from aerolab.airfoil.parameterization import NormalModes, parse_spec
from aerolab.airfoil.refine import panel_nodes
from aerolab.errors import InputError


def karman_trefftz(zeta0: complex, tau_deg: float, n: int = 4001) -> Airfoil:
    """The exact Karman-Trefftz contour (formulas of tests/test_airfoil_panel.py), unit chord:
    the circle through ``zeta = 1`` about ``zeta0`` mapped by
    ``(z - k) / (z + k) = ((zeta - 1) / (zeta + 1))^k``, ``k = 2 - tau / 180 deg``."""
    k = 2.0 - tau_deg / 180.0
    radius = abs(1.0 - zeta0)
    beta = -np.angle(1.0 - zeta0)
    zeta = zeta0 + radius * np.exp(1j * (-beta + np.linspace(0.0, 2.0 * np.pi, n)))
    with np.errstate(all="ignore"):
        r = ((zeta - 1.0) / (zeta + 1.0)) ** k
        z = k * (1.0 + r) / (1.0 - r)
    z[0] = z[-1] = k  # the trailing edge, where the map is 0/0
    return Airfoil(z.real, z.imag, f"Karman-Trefftz {zeta0} {tau_deg:g}").normalize()


def _nodes(foil: Airfoil) -> Airfoil:
    fine = foil.repanel(800)
    X, Y = panel_nodes(fine.x, fine.y, 160)
    return Airfoil(X[0], Y[0], foil.name)


def test_one_paneling_rule_makes_the_cp_a_function_of_the_shape():
    xs = stations()
    for code in ("2412", "23012"):
        target = TargetCp.from_airfoil(naca(code, 640), 4.0)  # on naca(...).repanel(160)
        # the same shape from other resolutions, paneled by the same rule: the same Cp
        for src in (120, 320):
            assert rms_against(target, naca(code, src).repanel(160), xs) < 3e-4
            assert rms_against(target, _nodes(naca(code, src)), xs) < 5e-4
        # the section's own nodes (cosine in x) are another rule: a floor no design goes below
        assert rms_against(target, naca(code, 160), xs) > 2.5e-3
    # panel_nodes places the nodes of Airfoil.repanel, batched, on a fine polyline
    a = naca("4412", 400)
    b = _nodes(a)
    r = a.repanel(160)
    assert np.max(np.hypot(b.x - r.x, b.y - r.y)) < 2e-3
    assert rms_against(TargetCp.from_airfoil(a, 2.0), b, xs) < 1e-4


def test_normal_modes_move_along_the_normals_and_keep_the_trailing_edge():
    base = naca("2412")
    p, v0 = parse_spec("nm:12", base)
    assert isinstance(p, NormalModes) and p.n_vars == 12 and np.all(v0 == 0)
    assert list(p.parameters())[:2] == ["nm_0", "nm_1"] and p.parameters()["nm_0"].units == "chord"
    X0, Y0 = p.coordinates(v0)
    assert X0.shape == (1, 161)
    # the base with v = 0: the rule's nodes of the base
    assert np.max(np.hypot(X0[0] - base.repanel(160).x, Y0[0] - base.repanel(160).y)) < 2e-3
    v = np.zeros(12)
    v[2] = 1e-3  # a mode on the upper surface (the modes run TE, upper, LE, lower, TE)
    Xf, Yf = p.polylines(np.vstack([v0, v]))
    move = np.hypot(Xf[1] - Xf[0], Yf[1] - Yf[0])
    assert move[0] == move[-1] == 0.0  # trailing-edge points kept: the gap is kept
    assert 5e-4 < move.max() <= 1e-3 + 1e-12
    # outward: a positive amplitude on an upper-surface mode raises the upper surface
    i = int(np.argmax(move))
    assert i < Xf.shape[1] // 2 and Yf[1][i] > Yf[0][i] and Xf[0][i] > 0.05
    assert p.airfoil(v).te_gap == pytest.approx(base.te_gap, rel=1e-9)
    # a least-squares fit along the normals: a shape nearby is reached, the base itself is 0
    q = NormalModes(naca("0012"), 24)
    assert np.max(np.abs(q.fit(naca("0012", 300)))) < 1e-5
    assert shape_error(q.airfoil(q.fit(naca("2412", 300))), naca("2412", 300)) < 2e-4
    for bad in ("nm:1", "nm:x", "nm:500"):
        with pytest.raises(InputError, match="nm"):
            parse_spec(bad, base)


def test_reflexed_camber_lines_have_the_published_design_properties():
    # NACA 5-digit camber lines for design lift 0.3 (Abbott & von Doenhoff; reflexed constants
    # m, k1, k2/k1 = 0.1300, 51.990, 0.000764 ... 0.4410, 3.191, 0.1355): maximum camber at p,
    # thin-airfoil ideal lift pi A1 = 0.3 and, for the reflexed lines, no quarter-chord moment
    theta = np.linspace(0.0, np.pi, 200001)
    x = 0.5 * (1.0 - np.cos(theta))
    for p in (0.10, 0.15, 0.20, 0.25):
        for reflex in (False, True):
            yc, dyc = camber5(x, 0.3, p, reflex)
            a1, a2 = (2 / np.pi * np.trapezoid(dyc * np.cos(n * theta), theta) for n in (1, 2))
            cm = -np.pi / 4 * (a1 - a2)
            assert x[np.argmax(yc)] == pytest.approx(p, abs=1e-3)
            assert np.pi * a1 == pytest.approx(0.3, abs=0.006)
            if reflex:
                assert abs(cm) < 2e-3
            else:
                assert cm < -7e-3  # a simple line carries a nose-down moment
    # 23112 and 25112 are such sections
    assert naca("23112").name == "NACA 23112" and naca("25112").max_thickness == pytest.approx(
        0.12, abs=2e-3
    )


def _assert_a_real_contour(foil: Airfoil) -> None:
    """The design reads back as a coordinate file: no fold, kink-loop or crossing (without
    the bending term, nodes bunched in a 1e-4 chord fold at the CST stage's old nose, and
    some designs crossed themselves there)."""
    checked_contour(np.column_stack([foil.x, foil.y]), np.arange(1, foil.n_points + 1), "d", "d")


def _check_realizable(true: Airfoil, alpha_deg: float) -> None:
    target = TargetCp.from_airfoil(true, alpha_deg)
    start = naca("0012").set_te_gap(true.te_gap)
    run = design(target, start)  # params="auto" is the default
    assert run.params == "auto" and run.success, run.message
    assert run.rms_dcp_start > 0.05
    assert run.rms_dcp <= 2e-3
    assert shape_error(run.airfoil, true) <= 2e-3
    assert run.evaluations <= 3000
    _assert_a_real_contour(run.airfoil)
    # the reported rms is the designed airfoil's own (panel solver on its nodes)
    assert rms_against(target, run.airfoil, run.xs) == pytest.approx(run.rms_dcp, rel=1e-6)
    # the history is monotone and ends at the reported value (its values include the
    # penalties: the nose guard's few 1e-6 chord and the bending of the normal modes, a few %)
    assert np.all(np.diff(run.history_rms) <= 1e-15)
    assert run.rms_dcp * (1 - 1e-9) <= run.history_rms[-1] <= run.rms_dcp + 1.5e-4
    assert run.history_evaluations[-1] <= run.evaluations


@pytest.mark.parametrize(
    ("code", "alpha_deg"),
    [
        ("2412", 4.0),  # camber-line kink at 40 %
        ("4412", 2.0),
        ("6409", 3.0),  # 6 % camber, 9 % thick
        ("23012", 4.0),
        ("23015", 2.0),
        ("23112", 3.0),  # reflexed
        ("25112", 3.0),  # reflexed
        ("0024", 2.0),  # thick
        ("4424", 3.0),  # thick, cambered
        ("23021", 3.0),  # thick 5-digit: without the nose guard its nose grew 3e-3 forward
        ("0006", 2.0),  # thin
    ],
)
def test_auto_matches_naca_sections(code, alpha_deg):
    _check_realizable(naca(code, 400), alpha_deg)


@pytest.mark.parametrize(
    ("zeta0", "tau_deg", "alpha_deg"), [(-0.1 + 0.1j, 10.0, 3.0), (-0.08 + 0.05j, 5.0, 2.0)]
)
def test_auto_matches_karman_trefftz_sections(zeta0, tau_deg, alpha_deg):
    _check_realizable(karman_trefftz(zeta0, tau_deg), alpha_deg)


def test_auto_matches_a_coordinate_file(tmp_path):
    # a section written with 6 decimals, as published files are, and read back
    path = naca("4415", 200).with_name("my section").to_file(tmp_path / "my.dat")
    text = path.read_text().splitlines()
    rows = [f"{float(a):.6f} {float(b):.6f}" for a, b in (line.split() for line in text[1:])]
    path.write_text("\n".join([text[0], *rows]) + "\n")
    true = Airfoil.from_file(path)
    _check_realizable(true, 3.0)
    # the Cp of the file, written and read as a Cp file, is a target as well (taken as given)
    cp = TargetCp.from_airfoil(true, 3.0).to_file(tmp_path / "my.cp")
    run = design(TargetCp.from_file(cp, 3.0), naca("0012").set_te_gap(true.te_gap))
    assert run.rms_dcp <= 2e-3 and shape_error(run.airfoil, true) <= 2e-3
    _assert_a_real_contour(run.airfoil)


def _curvature_sign_changes(x: np.ndarray, y: np.ndarray, level: float = 0.3) -> int:
    """Sign changes of y'' between 5 and 95 % chord, where |y''| is above ``level`` (a flat
    stretch's curvature, near zero, changes sign from rounding alone)."""
    d2 = np.gradient(np.gradient(y, x), x)
    d2 = d2[(x > 0.05) & (x < 0.95)]
    d2 = d2[np.abs(d2) > level]
    return int(np.sum(np.diff(np.sign(d2)) != 0))


def _edited_2412(edit: str) -> TargetCp:
    """NACA 2412's Cp at 4 deg as a designer edits it (upper surface only)."""
    true = TargetCp.from_airfoil(naca("2412"), 4.0)
    xu, cu = true.x_upper, true.cp_upper.copy()
    if edit == "flat rooftop":
        # held at its 10 % value from 10 to 50 % chord, then a jump back to the recovery: a Cp
        # step that no attached inviscid flow has
        band = (xu >= 0.1) & (xu <= 0.5)
        cu[band] = np.interp(0.1, xu, cu)
    else:
        # the recovery moved aft: what lay at 30 % chord now lies at 50 %
        cu = np.interp(np.interp(xu, [0.0, 0.1, 0.5, 1.0], [0.0, 0.1, 0.3, 1.0]), xu, cu)
    return TargetCp(xu, cu, true.x_lower, true.cp_lower, 4.0, name=edit)


@pytest.mark.parametrize("edit", ["flat rooftop", "recovery moved"])
def test_a_target_that_is_not_realizable_ends_with_a_smooth_closest_shape(edit):
    target = _edited_2412(edit)
    run = design(target, naca("0012"))
    assert run.status.name in ("SUCCESS", "LIMIT") and run.evaluations <= 3000
    assert np.isfinite(run.rms_dcp) and run.rms_dcp < 0.15 * run.rms_dcp_start
    if edit == "flat rooftop":
        # a Cp step no attached flow has: the closest shape, not the edit (the recovery moved
        # aft is nearly realizable: it ends at about 2e-3)
        assert run.rms_dcp > 5e-3
    a = run.airfoil
    xs = np.linspace(0.01, 0.99, 400)
    assert a.thickness(xs).min() > 5e-3 and 0.1 < a.max_thickness < 0.2
    _assert_a_real_contour(a)
    for surface in (a.upper(), a.lower()):
        assert _curvature_sign_changes(*surface) <= 2  # no wiggles
    if edit == "flat rooftop":
        # the mismatch lies on the upper surface, where the target was edited
        tu, tl = target.at(run.xs)
        upper = np.sqrt(np.mean((run.cp_upper - tu) ** 2))
        lower = np.sqrt(np.mean((run.cp_lower - tl) ** 2))
        assert lower < 0.02 and upper > 2 * lower


def test_auto_resumes_from_its_journals_and_runs_on_a_pool(tmp_path):
    true = naca("4412", 400)
    target = TargetCp.from_airfoil(true, 2.0)
    journal = tmp_path / "j.jsonl"
    first = design(target, naca("0012"), journal=str(journal), options={"maxfev": 1200})
    # one journal for the CST stage, one per normal-mode stage
    assert journal.is_file() and (tmp_path / "j.jsonl.nm1").is_file()
    again = design(target, naca("0012"), journal=str(journal), options={"maxfev": 1200})
    assert again.result.evaluations.computed == 0  # every point replayed
    assert again.rms_dcp == first.rms_dcp and again.evaluations == first.evaluations
    np.testing.assert_array_equal(again.airfoil.y, first.airfoil.y)
    # on two worker processes: the batches are chunked over the workers; the Jacobians agree
    # to rounding, so the path may part from the in-process one, to an answer as good
    pooled = design(target, naca("0012"), executor=2, options={"maxfev": 1200})
    assert pooled.rms_dcp <= 2e-3 and shape_error(pooled.airfoil, true) <= 2e-3
    assert pooled.evaluations <= 1200
    # a goal stops the refinement early
    goal = design(target, naca("0012"), rms_goal=2e-3)
    assert goal.rms_dcp <= 2e-3 and goal.evaluations < first.evaluations
    assert "rms goal" in goal.message


def test_the_serial_baseline_refines_one_point_at_a_time_on_the_same_path():
    from aerolab.airfoil.refine import refine

    true = naca("2412", 400)
    target = TargetCp.from_airfoil(true, 4.0)
    base = design(target, naca("0012"), "cst:8", options={"maxfev": 200})
    kw = {"schedule": (24,), "maxfev": 300}
    batched = refine(target, base.airfoil, **kw)
    serial = refine(target, base.airfoil, sequential=True, **kw)
    # the same points, so the same answer (to the rounding of a batched against a one-contour
    # solve, amplified by the 1e-6 difference step); each point its own solver run
    assert serial.nfev == batched.nfev
    scale = np.max(np.abs(batched.v))
    np.testing.assert_allclose(serial.v, batched.v, rtol=0, atol=1e-2 * scale)
    assert serial.fun == pytest.approx(batched.fun, rel=1e-3)
    assert set(serial.evaluations.batch_computed) == {1}
    assert max(batched.evaluations.batch_computed) == 48
    # and design() gives QNMDIF's refinement the serial way
    run = design(target, naca("0012"), method="qnmdif", options={"maxfev": 400})
    assert set(run.result.evaluations.batch_computed) == {1}


def test_transition_windows_weigh_down_the_stations_near_each_transition_point():
    from aerolab.airfoil import refine
    from aerolab.airfoil.inverse import CpMismatch

    shape = naca("2412", 160)
    t1 = TargetCp.from_airfoil(shape, 2.0)
    t2 = dataclasses.replace(TargetCp.from_airfoil(shape, 4.0), transition=(0.3, 1.0))
    fun = CpMismatch([t1, t2], NormalModes(shape, 8, 120), xs=stations())
    ns = fun.xs.size
    xtr = np.array([[0.5, np.nan], [0.1, 0.9]])  # the base's: point 1 upper 0.5, lower unknown
    w = refine.transition_weights(fun, xtr)
    low = refine.TRANSITION_WEIGHT
    near = lambda x: np.abs(fun.xs - x) < refine.TRANSITION_WINDOW  # noqa: E731
    expect = np.ones(4 * ns)  # upper and lower of each point: the Cp rows
    expect[:ns][near(0.5)] = low  # point 1, upper: the base's transition
    expect[2 * ns : 3 * ns][near(0.1) | near(0.3)] = low  # point 2, upper: base's and target's
    expect[3 * ns : 4 * ns][near(0.9)] = low  # point 2, lower: the base's (the target's is 1)
    np.testing.assert_array_equal(w, expect)
    assert 2 <= np.sum(near(0.5)) <= 6  # a few stations, not a surface
    assert np.all(refine.transition_weights(fun, None)[: 2 * ns] == 1.0)
    np.testing.assert_array_equal(refine.padded(w, 4 * ns + 5), np.r_[w, np.ones(5)])


def test_a_stage_minimizes_the_weighted_residuals_and_reports_the_plain_ones():
    from aerolab.airfoil.refine import _stage

    rng = np.random.default_rng(3)
    A, b = rng.normal(size=(30, 4)), rng.normal(size=30)
    w = np.where(np.arange(30) < 10, 0.2, 1.0)

    class Linear:  # residuals A v - b, exact
        def evaluate(self, V):
            return np.atleast_2d(V) @ A.T - b, None

    v, r, used, records, _ = _stage(Linear(), 4, -b, 10_000, 1e-3, 0, max_iter=3, row_weights=w)
    expect = np.linalg.lstsq(w[:, None] * A, w * b, rcond=None)[0]
    np.testing.assert_allclose(v, expect, rtol=1e-6)
    np.testing.assert_allclose(r, A @ v - b, atol=1e-12)
    assert records[-1].fun == pytest.approx(np.sum(r**2))  # the plain mismatch, not weighted
    plain = np.linalg.lstsq(A, b, rcond=None)[0]
    assert np.linalg.norm(v - plain) > 1e-2  # the weights changed the answer


def test_a_stage_steps_off_a_failed_base():
    # XFOIL may fail on the refinement's base (a Cp file target, viscous, stopped the run with
    # "the panel solver failed on the refinement's base"): its residuals are taken from the
    # central-difference pairs around it, and the first solved step is taken
    from aerolab.airfoil.refine import _stage

    rng = np.random.default_rng(4)
    A, b = rng.normal(size=(30, 4)), rng.normal(size=30)

    class FailsAtTheOrigin:  # residuals A v - b, except at v = 0, where the solver fails
        def evaluate(self, V):
            V = np.atleast_2d(V)
            R = V @ A.T - b
            R[np.all(V == 0.0, axis=1)] = np.inf
            return R, None

    v, r, _, records, stalled = _stage(
        FailsAtTheOrigin(), 4, np.array([np.inf]), 10_000, 1e-3, 0, max_iter=3
    )
    np.testing.assert_allclose(v, np.linalg.lstsq(A, b, rcond=None)[0], rtol=1e-6)
    assert np.all(np.isfinite(r)) and records and not stalled


def test_auto_keeps_the_cst_design_when_the_refinement_cannot_start(monkeypatch):
    from aerolab.airfoil import refine
    from aerolab.results import Status

    def no_start(target, base, **kwargs):  # as when XFOIL fails on the base and every step
        modes = NormalModes(base, 4, 120)
        msg = "XFOIL failed on the refinement's base and on every step from it"
        return refine.Refined(modes, np.zeros(4), np.inf, 9, (), Status.NO_PROGRESS, msg)

    monkeypatch.setattr(refine, "refine", no_start)
    target = TargetCp.from_airfoil(naca("2412"), 4.0)
    run = design(target, naca("0012"), options={"maxfev": 300})
    cst = design(target, naca("0012"), "cst:8", options={"maxfev": refine.CST_EVALUATIONS})
    assert run.params == "auto" and run.rms_dcp == pytest.approx(cst.rms_dcp)
    assert run.evaluations == cst.evaluations + 9
    assert "refinement: XFOIL failed on the refinement's base" in run.result.message


def test_a_stage_whose_every_difference_fails_keeps_its_base():
    from aerolab.airfoil.refine import _stage

    r0 = np.ones(30)

    class FailsAway:  # the solver fails everywhere but at the base
        def evaluate(self, V):
            return np.full((np.atleast_2d(V).shape[0], 1), np.inf), None

    v, r, used, records, stalled = _stage(
        FailsAway(), 4, r0, 10_000, 1e-3, 0, row_weights=np.full(10, 0.2)
    )
    assert stalled and not records and used == 8
    np.testing.assert_array_equal(v, 0.0)
    np.testing.assert_array_equal(r, r0)


def test_auto_takes_every_keyword_of_design():
    import inspect

    from aerolab.airfoil.inverse import DESIGN_KEYWORDS
    from aerolab.airfoil.refine import design_auto

    assert "xfoil_panels" in DESIGN_KEYWORDS and "params" not in DESIGN_KEYWORDS
    assert tuple(inspect.signature(design_auto).parameters)[2:] == DESIGN_KEYWORDS
