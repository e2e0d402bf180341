"""The linear-vorticity panel solver against the exact Karman-Trefftz solution and identities."""

from __future__ import annotations

import re

import numpy as np
import pytest
from scipy.optimize import brentq

from aerolab.airfoil import Airfoil, analyze, naca
from aerolab.airfoil.panel import solve_arrays
from aerolab.errors import EvaluationError, InputError


class KarmanTrefftz:
    """Exact potential flow about a Karman-Trefftz airfoil (conformal map of a circle).

    Circle of centre ``zeta0`` through ``zeta = lam``; map
    ``(z - n lam) / (z + n lam) = ((zeta - lam) / (zeta + lam))**n`` with ``n = 2 - tau / pi``
    (``tau`` the trailing-edge angle). Circulation from the Kutta condition at ``zeta = lam``:
    ``Gamma = 4 pi V R sin(alpha + beta)`` with ``lam - zeta0 = R exp(-i beta)``.
    """

    def __init__(self, zeta0=-0.1 + 0.1j, lam=1.0, tau_deg=10.0):
        self.zeta0, self.lam = zeta0, lam
        self.n = 2.0 - tau_deg / 180.0
        self.R = abs(lam - zeta0)
        self.beta = -np.angle(lam - zeta0)
        self.theta_te = -self.beta

    def _r(self, zeta):
        return ((zeta - self.lam) / (zeta + self.lam)) ** self.n

    def z(self, theta):
        zeta = self.zeta0 + self.R * np.exp(1j * theta)
        with np.errstate(all="ignore"):
            r = self._r(zeta)
            z = self.n * self.lam * (1 + r) / (1 - r)
        return np.where(np.abs(zeta - self.lam) < 1e-13, self.n * self.lam, z)

    def circulation(self, alpha):
        return 4 * np.pi * self.R * np.sin(alpha + self.beta)

    def cp(self, theta, alpha):
        zeta = self.zeta0 + self.R * np.exp(1j * theta)
        dzeta = zeta - self.zeta0
        w = (
            np.exp(-1j * alpha)
            - self.R**2 * np.exp(1j * alpha) / dzeta**2
            + 1j * self.circulation(alpha) / (2 * np.pi * dzeta)
        )
        with np.errstate(all="ignore"):
            r = self._r(zeta)
            dz = 4 * self.n**2 * self.lam**2 * r / ((zeta**2 - self.lam**2) * (1 - r) ** 2)
            return 1 - np.abs(w / dz) ** 2

    def airfoil(self, n_panels):
        """Nodes from `Airfoil.repanel` of a dense contour, moved exactly onto the contour."""
        th = self.theta_te + np.linspace(0, 2 * np.pi, 6001)
        zd = self.z(th)
        dense = Airfoil(zd.real, zd.imag, "KT")
        rough = dense.repanel(n_panels)
        zr = rough.x + 1j * rough.y
        k = np.argmin(np.abs(zr[:, None] - zd[None, :]), axis=1)
        theta = np.empty(zr.size)
        for i, (kk, target) in enumerate(zip(k, zr, strict=True)):
            lo, hi = th[max(kk - 1, 0)], th[min(kk + 1, th.size - 1)]
            # the node's arc position: zero of the tangential distance along the local chord
            d = zd[min(kk + 1, th.size - 1)] - zd[max(kk - 1, 0)]

            def along(t, target=target, d=d):
                return ((self.z(t) - target) * np.conj(d)).real

            theta[i] = brentq(along, lo, hi, xtol=1e-15) if along(lo) * along(hi) < 0 else th[kk]
        theta[0], theta[-1] = th[0], th[-1]
        zn = self.z(theta)
        return Airfoil(zn.real, zn.imag, "Karman-Trefftz"), theta


@pytest.fixture(scope="module")
def kt():
    return KarmanTrefftz()


def kt_errors(kt, n_panels, alpha_deg):
    foil, theta = kt.airfoil(n_panels)
    a = np.radians(alpha_deg)
    res = analyze(foil, alpha_deg)
    cl_exact = 2 * kt.circulation(a) / foil.chord
    dcp = np.abs(res.cp - kt.cp(theta, a))[3:-3]  # away from the trailing-edge nodes
    return abs(res.cl - cl_exact) / abs(cl_exact), float(dcp.max()), res, foil


@pytest.mark.parametrize("alpha_deg", [0.0, 4.0, 8.0])
def test_karman_trefftz_160_panels(kt, alpha_deg):
    rel_cl, max_dcp, res, foil = kt_errors(kt, 160, alpha_deg)
    assert rel_cl < 1e-3
    assert max_dcp < 3e-3
    assert res.cl > 0.5  # a cambered section: real lift at every angle here


def test_karman_trefftz_converges(kt):
    e80 = kt_errors(kt, 80, 4.0)
    e160 = kt_errors(kt, 160, 4.0)
    e320 = kt_errors(kt, 320, 4.0)
    assert e320[1] < e160[1] / 2.5 < e80[1] / 2.5**2  # second order: 4x per halving
    assert e320[0] < e160[0] < e80[0] or e320[0] < 1e-5
    assert e320[1] < 1e-3


def test_karman_trefftz_moment_against_integrated_exact_cp(kt):
    # the exact moment: integrate the exact Cp on a very fine contour with the same rule
    from aerolab.airfoil.panel import loads

    alpha = np.radians(4.0)
    th = kt.theta_te + np.linspace(0, 2 * np.pi, 40001)
    zf = kt.z(th)
    fine = Airfoil(zf.real, zf.imag, "fine")
    cpf = np.nan_to_num(kt.cp(th, alpha), nan=1.0)
    xref = fine.le_point + 0.25 * (fine.te_point - fine.le_point)
    _, cm_exact = loads(
        zf.real[None], zf.imag[None], cpf[None, None], np.array([alpha]), fine.chord, xref[None]
    )
    res = analyze(kt.airfoil(160)[0], 4.0)
    assert res.cm == pytest.approx(float(cm_exact[0, 0]), abs=1e-3)


def test_symmetric_section_identities():
    a = naca("0012", 120)
    r = analyze(a, [-6.0, 0.0, 6.0])
    assert abs(r.cl[1]) < 1e-12 and abs(r.cm[1]) < 1e-12
    assert r.cl[0] == pytest.approx(-r.cl[2], rel=1e-12)
    # lift slope a little above thin-airfoil 2 pi for 12 % thickness
    slope = (r.cl[2] - r.cl[0]) / np.radians(12.0)
    assert 2 * np.pi < slope < 2 * np.pi * 1.15
    np.testing.assert_allclose(r.cp[1], r.cp[1][::-1], atol=1e-12)


def test_many_angles_and_many_geometries_batch_equal_single():
    foils = [naca(c, 100) for c in ("0012", "2412", "4415")]
    alphas = [0.0, 3.0, 7.0]
    batch = analyze(foils, alphas)
    assert isinstance(batch, tuple) and len(batch) == 3
    for foil, res in zip(foils, batch, strict=True):
        for j, a in enumerate(alphas):
            single = analyze(foil, a)
            assert isinstance(single.cl, float)
            assert res.cl[j] == pytest.approx(single.cl, abs=1e-12)
            np.testing.assert_allclose(res.cp[j], single.cp, atol=1e-10)
    mixed = analyze([naca("0012", 60), naca("0012", 100)], 2.0)
    assert mixed[0].cp.size == 61 and mixed[1].cp.size == 101


def test_invariance_to_scale_and_translation():
    a = naca("2412", 100)
    b = Airfoil(a.x * 3 + 5, a.y * 3 - 2, "moved")
    ra, rb = analyze(a, 5.0), analyze(b, 5.0)
    assert rb.cl == pytest.approx(ra.cl, rel=1e-4)
    assert rb.cm == pytest.approx(ra.cm, abs=1e-4)


def test_karman_tsien():
    a = naca("0012", 120)
    r0, r5 = analyze(a, 2.0), analyze(a, 2.0, mach=0.5)
    # Karman-Tsien: Cp = Cp0 / (beta + M^2 / (1 + beta) Cp0 / 2) at every node
    beta = np.sqrt(0.75)
    np.testing.assert_allclose(r5.cp, r0.cp / (beta + 0.25 / (1 + beta) * r0.cp / 2), rtol=1e-12)
    # more than Prandtl-Glauert's 1 / beta where suctions are large, and close to it overall
    assert 1 / beta < r5.cl / r0.cl < 1.1 / beta
    with pytest.raises(InputError):
        analyze(a, 2.0, mach=1.2)


def test_sharp_and_blunt_trailing_edges_agree_closely():
    open_te, closed = naca("2412", 160), naca("2412", 160, closed_te=True)
    ro, rc = analyze(open_te, 4.0), analyze(closed, 4.0)
    assert ro.cl == pytest.approx(rc.cl, abs=0.01)
    assert np.all(np.isfinite(rc.cp))


def test_solve_arrays_shapes_and_errors():
    a = naca("0012", 40)
    cl, cm, cp, gam = solve_arrays(np.stack([a.x, a.x]), np.stack([a.y, a.y]), [0, 2, 4])
    assert cl.shape == (2, 3) and cp.shape == (2, 3, 41)
    with pytest.raises(InputError):
        analyze([], 2.0)
    with pytest.raises(InputError):
        analyze(a, float("nan"))


def test_one_batched_solve_for_many_geometries_and_angles(monkeypatch):
    # many geometries: one batched LAPACK call; many angles: the same factorization (two unit
    # right-hand sides), so 3 geometries x 5 angles cost exactly one call with 3 x 2 columns
    calls = []
    real = np.linalg.solve

    def counting(a, b):
        calls.append((a.shape, b.shape))
        return real(a, b)

    monkeypatch.setattr(np.linalg, "solve", counting)
    foils = [naca(c, 80) for c in ("0012", "2412", "4415")]
    res = analyze(foils, [0.0, 2.0, 4.0, 6.0, 8.0])
    assert calls == [((3, 82, 82), (3, 82, 2))]
    assert all(r.cl.shape == (5,) for r in res)
    # and every angle is the combination of the two unit solutions (0 and 90 degrees)
    a = np.radians([0.0, 2.0, 4.0, 6.0, 8.0])
    g0, g90 = analyze(foils[1], [0.0, 90.0]).gamma
    expect = np.cos(a)[:, None] * g0 + np.sin(a)[:, None] * g90
    np.testing.assert_allclose(res[1].gamma, expect, atol=1e-12)


def test_influence_coefficients_against_quadrature():
    # the assembled coefficients (4 pi times the stream function of a unit hat function of
    # sheet strength) against adaptive quadrature of (1 / 2 pi) * integral of gamma(s) ln r ds
    from scipy.integrate import quad

    from aerolab.airfoil.panel import influence_matrix

    a = naca("2412", 40)
    x, y = a.x, a.y
    A = influence_matrix(x, y)[0]
    n = x.size

    def hat_integral(i, j, rising):
        # integral over panel j of ln|P_i - P(s)| times s / L (rising) or 1 - s / L
        dx, dy = x[j + 1] - x[j], y[j + 1] - y[j]
        length = np.hypot(dx, dy)

        def f(s):
            t = s / length
            r = np.hypot(x[i] - (x[j] + t * dx), y[i] - (y[j] + t * dy))
            return (t if rising else 1.0 - t) * np.log(r)

        ends = [p for p, k in ((0.0, j), (length, j + 1)) if k == i]
        return quad(f, 0.0, length, points=ends or None, limit=200, epsabs=1e-13)[0]

    for i in (0, 5, 11, 20, 21, 33, n - 2):
        for j in (3, 11, 12, 20, 28, 35):
            expect = 2.0 * (hat_integral(i, j, False) + hat_integral(i, j - 1, True))
            assert A[i, j] == pytest.approx(expect, abs=1e-10)
    assert np.all(A[:-1, n] == -1.0) and A[n, 0] == A[n, n - 1] == 1.0  # psi0 column, Kutta row


def test_coincident_nodes_are_refused():
    # a contour the solver cannot solve (a design's, inside a run) is a failed evaluation, not a
    # user mistake: coordinate files with repeated points are refused by the reader already
    a = naca("2412", 40)
    for i, j in ((5, 4), (30, 10)):  # consecutive, and two far apart along the contour
        x, y = a.x.copy(), a.y.copy()
        x[i], y[i] = x[j], y[j]
        with pytest.raises(EvaluationError, match="coincide"):
            solve_arrays(x, y, 2.0)


def test_vectorizable_log_and_atan2_match_numpy():
    # the panel kernels' own log and atan2 (polynomials after range reduction) against NumPy
    from numba import njit

    from aerolab.airfoil.vecmath import atan2, log_positive

    @njit
    def logs(v):
        out = np.empty_like(v)
        for i in range(v.size):
            out[i] = log_positive(v[i])
        return out

    @njit
    def angles(yv, xv):
        out = np.empty_like(yv)
        for i in range(yv.size):
            out[i] = atan2(yv[i], xv[i])
        return out

    rng = np.random.default_rng(7)
    v = np.concatenate(
        [np.exp(rng.uniform(-40.0, 40.0, 20000)), np.linspace(0.5, 2.0, 20001), [1.0, 2.0**-30]]
    )
    got, ref = logs(v), np.log(v)
    assert np.max(np.abs(got - ref) / np.maximum(np.abs(ref), 1.0)) < 3e-15
    assert logs(np.array([1.0]))[0] == 0.0
    yv = rng.standard_normal(20000) * np.exp(rng.uniform(-12.0, 12.0, 20000))
    xv = rng.standard_normal(20000) * np.exp(rng.uniform(-12.0, 12.0, 20000))
    theta = np.linspace(-np.pi, np.pi, 20001)
    yv = np.concatenate([yv, np.sin(theta), [0.0, 0.0, 1.0, -1.0, 0.0, 2.0, 2.0]])
    xv = np.concatenate([xv, np.cos(theta), [1.0, -1.0, 0.0, 0.0, 0.0, 2.0, -2.0]])
    assert np.max(np.abs(angles(yv, xv) - np.arctan2(yv, xv))) < 2e-15


def test_threaded_batch_equals_one_thread(monkeypatch):
    # a large batch is split over threads, one LAPACK call each; the numbers do not change
    from aerolab.airfoil import panel

    foils = [naca(f"{m}4{t}", 80) for m in (0, 2, 4) for t in (10, 12, 15)]
    foils.append(naca("0012", 80, closed_te=True).repanel(81))
    foils = [f for f in foils if f.n_points == 81]
    X = np.stack([f.x for f in foils])
    Y = np.stack([f.y for f in foils])
    one = solve_arrays(X, Y, [0.0, 5.0], threads=1)
    calls = []
    real = np.linalg.solve

    def counting(a, b):
        calls.append(a.shape[0])
        return real(a, b)

    monkeypatch.setattr(np.linalg, "solve", counting)
    two = solve_arrays(X, Y, [0.0, 5.0], threads=2)
    assert sorted(calls) == [len(foils) // 2, len(foils) - len(foils) // 2]
    for a, b in zip(one, two, strict=True):
        np.testing.assert_array_equal(a, b)
    monkeypatch.setenv("AEROLAB_NUM_THREADS", "3")
    assert panel.default_threads() == 3
    monkeypatch.delenv("AEROLAB_NUM_THREADS")
    monkeypatch.setenv("OMP_NUM_THREADS", "1")  # as in the engine's worker processes
    assert panel.default_threads() == 1


def _threaded_cl_sum(_=None) -> float:
    foils = [naca(f"{m}412", 60) for m in range(8)]
    X = np.stack([f.x for f in foils])
    Y = np.stack([f.y for f in foils])
    return float(solve_arrays(X, Y, 4.0, threads=2)[0].sum())


def test_threaded_batch_in_a_forked_child():
    # a child forked after the parent started its solver threads gets threads of its own
    # (the inherited pool has no live threads: a batch submitted to it would wait forever)
    import multiprocessing

    expect = _threaded_cl_sum()
    with multiprocessing.get_context("fork").Pool(1) as pool:
        assert pool.map_async(_threaded_cl_sum, [0]).get(timeout=60) == [expect]


# ----------------------------------------------------------------------------- issue 14
def test_angles_outside_the_model_are_flagged_not_hidden():
    from aerolab.results import Status

    foil = naca("2412")
    ok = analyze(foil, 4.0)
    assert ok.success and ok.status == Status.SUCCESS
    assert ok.message == "solved (inviscid panel method)" and ok.in_range is True
    for alpha in (26.0, 90.0, -90.0, 180.0, -180.0):
        res = analyze(foil, alpha)
        assert not res.success and res.status == Status.NOT_CONVERGED, alpha
        assert "the inviscid panel method does not apply" in res.message
        assert res.to_dict()["success"] is False and np.isfinite(res.cl)  # numbers kept
    several = analyze(foil, [0.0, 4.0, 90.0])
    assert list(several.in_range) == [True, True, False]
    assert several.message.startswith("1 of 3 angles outside the model's range: alpha 90 deg")
    np.testing.assert_array_equal(several.cl[:2], analyze(foil, [0.0, 4.0]).cl)
    # the angle counts from the chord line: a section rotated nose-up by 20 deg at 10 deg
    tilted = analyze(foil.rotate(20.0), 10.0)
    assert not tilted.success
    assert re.search(r"alpha 10 deg \((29|30)\.\d deg from the chord line\)", tilted.message)
    # Karman-Tsien breaks down where the incompressible Cp is too low for the Mach number
    fast = analyze(foil, 6.0, mach=0.9)
    assert not fast.success and "Karman-Tsien correction breaks down" in fast.message
    assert analyze(foil, 2.0, mach=0.9).success


def test_large_batches_are_solved_in_parts_with_the_same_answers(monkeypatch):
    from aerolab.airfoil import panel

    foils = [naca(c, 60) for c in ("0012", "2412", "4415")] * 3
    X, Y = np.stack([f.x for f in foils]), np.stack([f.y for f in foils])
    whole = panel.unit_solutions(X, Y)
    monkeypatch.setattr(panel, "MAX_BATCH_BYTES", 2 * 8 * 62**2)  # two contours a part
    parts = panel.unit_solutions(X, Y)
    for a, b in zip(whole, parts, strict=True):
        np.testing.assert_array_equal(a, b)


def test_a_contour_without_thickness_is_refused():
    x = 0.5 * (1 - np.cos(np.linspace(0, np.pi, 41)))
    camber = 0.02 / 0.16 * (0.8 * x - x**2)  # the cambered line: CL was -3.97e7
    line = Airfoil(np.r_[x[::-1], x[1:]], np.r_[camber[::-1], camber[1:]], "line")
    with pytest.raises(InputError, match="airfoil 'line' encloses an area of .* no thickness"):
        analyze(line, 2.0)
    assert analyze(naca("0001"), 2.0).success  # 1 % thick: a section


# ----------------------------------------------------------------------------- issue 10, part 7
def test_analyze_of_new_airfoils_in_one_call_equals_one_by_one_and_the_spline_search(kt):
    # analyze finds the leading edges of a whole batch at once (geometry.leading_edge_arrays);
    # every number equals analyze one airfoil at a time and a solve whose chord and quarter-chord
    # point come from each airfoil's own spline search (Airfoil.le_point)
    sections = [naca(c, 100) for c in ("0012", "2412", "4415", "0030", "23012", "23112")]
    sections += [naca("2412", 100, closed_te=True), naca("4415", 100).rotate(12.0)]
    sections += [naca("2412", 60), naca("0012", 60).rotate(-8.0), kt.airfoil(100)[0]]
    alphas = [0.0, 4.0]

    def fresh():
        return [Airfoil(a.x, a.y, a.name) for a in sections]

    new = fresh()
    batch = analyze(new, alphas)
    assert all("_splines" not in a.__dict__ for a in new)  # no per-airfoil spline built
    for a, res, one in zip(sections, batch, fresh(), strict=True):
        single = analyze(one, alphas)
        for name in ("cl", "cm", "cp", "gamma"):
            np.testing.assert_allclose(getattr(res, name), getattr(single, name), atol=1e-12)
        assert res.chord_angle_deg == single.chord_angle_deg
        ref = Airfoil(a.x, a.y)  # its own contour spline and Newton search
        le, te = ref.le_point, ref.te_point
        chord = float(np.hypot(*(te - le)))
        cl, cm, cp, _ = solve_arrays(a.x, a.y, alphas, chord=chord, xref=le + 0.25 * (te - le))
        np.testing.assert_allclose(res.cl, cl[0], atol=1e-12)
        np.testing.assert_allclose(res.cm, cm[0], atol=1e-12)
        np.testing.assert_allclose(res.cp, cp[0], atol=1e-12)
    # the Karman-Trefftz section's CL against the exact circulation (2 Gamma / c), to 1 %
    kt_res = batch[-1]
    exact = 2 * kt.circulation(np.radians(4.0)) / sections[-1].chord
    assert kt_res.cl[1] == pytest.approx(exact, rel=1e-2)


def test_analyze_refuses_coincident_consecutive_nodes_as_the_solver_does():
    a = naca("2412", 40)
    x, y = a.x.copy(), a.y.copy()
    x[5], y[5] = x[4], y[4]
    with pytest.raises(EvaluationError, match="two consecutive nodes coincide"):
        analyze([naca("0012", 40), Airfoil(x, y, "repeated node")], 2.0)
