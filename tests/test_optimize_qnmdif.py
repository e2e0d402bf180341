"""QNMDIF as the paper's baseline: one evaluation at a time, forward differences switching to
central ones, and a line minimization by safeguarded parabolic interpolation (Gill and Murray);
the Armijo backtracking kept as an option."""

import numpy as np
import pytest

from aerolab.errors import InputError
from aerolab.optimize import linesearch, minimize
from aerolab.optimize.asktell import AskTell
from aerolab.optimize.problems import rosenbrock
from aerolab.optimize.quasi_newton import Settings, qnmdif


def _line(search, fun, x, p, lb=None, ub=None, slope=None, **kw):
    """Drive a line search by hand on ``fun`` (of one point); returns its result and the number
    of points asked for, checking that each batch is one point."""
    n = x.size
    lb = np.full(n, -np.inf) if lb is None else lb
    ub = np.full(n, np.inf) if ub is None else ub
    f0 = fun(x)
    slope = float(_grad(fun, x) @ p) if slope is None else slope
    gen = search(x, f0, slope, p, lb, ub, **kw)
    reply, asked = None, 0
    try:
        while True:
            ask = gen.send(reply)
            assert ask.X.shape == (1, n)
            asked += 1
            reply = np.array([fun(ask.X[0])])
    except StopIteration as stop:
        return stop.value, asked


def _grad(fun, x, h=1e-6):
    e = np.eye(x.size) * h
    return np.array([(fun(x + e[i]) - fun(x - e[i])) / (2 * h) for i in range(x.size)])


A = np.array([[3.0, 1.0], [1.0, 2.0]])
C = np.array([0.4, -0.7])


def _quadratic(x):
    d = x - C
    return 0.5 * float(d @ A @ d)


def _exact_step(x, p):
    g = A @ (x - C)
    return -float(g @ p) / float(p @ A @ p)


@pytest.mark.parametrize("scale", [0.37, 0.8, 1.0, 1.9, 3.5, 0.2, 0.05])
def test_parabolic_finds_the_exact_minimizer_of_a_quadratic_along_the_line(scale):
    # the direction is scaled so that the exact minimizer along it sits at q* = 1 / scale...
    # i.e. at 2.7, 1.25, 1, 0.53, 0.29, 5 and 20 times the unit step
    x = np.array([-1.0, 1.5])
    p = -scale * np.linalg.solve(A, A @ (x - C)) * np.array([1.0, 0.7])
    q_star = _exact_step(x, p)
    slope = float(A @ (x - C) @ p)
    line, asked = _line(linesearch.parabolic, _quadratic, x, p, slope=slope)
    assert line.q == pytest.approx(q_star, rel=1e-9)
    assert line.trials == asked
    # a parabola through f(0), the slope at 0 and one trial is the function itself: the
    # second trial is the minimizer, the third (when the first had no decrease, or the
    # minimizer lay beyond the first expansion) at most
    assert asked <= (2 if q_star <= 4.0 else 4)
    np.testing.assert_allclose(line.x, x + q_star * p, rtol=0, atol=1e-12)


def test_parabolic_closes_in_on_the_minimum_of_a_non_quadratic_line():
    # f = exp(q) - 2 q along the line from 0: minimum at ln 2, curvature changing along it
    def fun(x):
        return float(np.exp(x[0]) - 2.0 * x[0])

    x, p = np.zeros(1), np.array([1.0])
    line, asked = _line(linesearch.parabolic, fun, x, p)
    slope0 = -1.0
    # Gill and Murray's condition: the directional derivative has fallen to 0.1 of its start
    assert abs(np.exp(line.q) - 2.0) <= 0.1 * abs(slope0)
    assert line.q == pytest.approx(np.log(2.0), abs=0.02)
    assert asked <= 4
    tight, asked_tight = _line(linesearch.parabolic, fun, x, p, eta=1e-6, rtol=1e-9)
    assert tight.q == pytest.approx(np.log(2.0), abs=1e-6)
    assert asked < asked_tight <= 20


def test_parabolic_stops_at_the_bound_when_the_minimum_lies_beyond():
    x, p = np.array([-1.0, 0.0]), np.array([1.0, 0.0])
    lb, ub = np.array([-2.0, -2.0]), np.array([-0.5, 2.0])

    def fun(x):
        return float((x[0] - 3.0) ** 2 + x[1] ** 2)

    line, asked = _line(linesearch.parabolic, fun, x, p, lb, ub, q0=0.1)
    np.testing.assert_allclose(line.x, [-0.5, 0.0])
    assert asked <= 4


def test_parabolic_gives_up_on_an_uphill_direction():
    # the slope handed over says downhill, the function goes up: no step is taken
    x, p = np.array([0.5]), np.array([1.0])
    f0 = float(x[0] ** 2)
    gen = linesearch.parabolic(x, f0, -1.0, p, np.array([-np.inf]), np.array([np.inf]))
    reply, asked = None, 0
    try:
        while True:
            ask = gen.send(reply)
            asked += 1
            reply = np.array([float(ask.X[0, 0] ** 2)])
    except StopIteration as stop:
        line = stop.value
    assert line.q == 0.0 and line.f == f0 and np.array_equal(line.x, x)
    assert line.trials == asked == 20


def _settings(**overrides):
    options = dict(
        maxiter=200,
        maxfev=None,
        gtol=1e-6,
        ftol=1e-12,
        xtol=1e-12,
        fd_step=None,
        fd_floor=None,
        line_points=6,
        line_range=(0.25, 2.0),
        line_refine=False,
        speculative=False,
        workers=1,
    )
    options.update(overrides)
    return Settings(**options)


def _run(fun, x0, **overrides):
    """Run QNMDIF by hand: the points asked for, in order, the batch sizes and the outcome."""
    n = len(x0)
    machine = AskTell(
        qnmdif(
            np.asarray(x0, float), np.full(n, -np.inf), np.full(n, np.inf), _settings(**overrides)
        )
    )
    points, sizes = [], []
    while (X := machine.ask()) is not None:
        sizes.append(len(X))
        points.extend(X.copy())
        machine.tell(np.array([fun(x) for x in X]))
    return np.array(points), sizes, machine.outcome


@pytest.mark.parametrize("line_search", ["parabolic", "backtracking"])
def test_every_evaluation_is_asked_for_on_its_own(line_search):
    _, sizes, outcome = _run(rosenbrock, np.zeros(3), line_search=line_search)
    assert outcome.success
    assert set(sizes) == {1}


def test_central_differences_take_over_when_the_forward_direction_fails():
    # f = x^2 from x = -0.3 with a finite-difference step of 1: the forward difference is
    # (f(0.7) - f(-0.3)) / 1 = +0.4 where the slope is -0.6, so the first direction goes uphill,
    # the line search finds no decrease, and the central difference (f(0.7) - f(-1.3)) / 2 =
    # -0.6, exact on a quadratic, takes over and leads to the minimum
    def fun(x):
        return float(x @ x)

    points, _, outcome = _run(fun, [-0.3], fd_step=np.array([1.0]), fd_floor=np.array([1.0]))
    q = points[:, 0]
    assert q[0] == pytest.approx(-0.3) and q[1] == pytest.approx(0.7)  # start, forward point
    central = int(np.flatnonzero(np.isclose(q, -1.3))[0])  # the backward point of the stencil
    failed = q[2 : central - 1]
    # the wasted trial, uphill: the search gives up below the finite-difference step
    assert failed.size == 1 and failed[0] < -0.3
    assert q[central - 1] == pytest.approx(0.7)  # the stencil: x + h, then x - h
    assert outcome.success
    np.testing.assert_allclose(outcome.x, [0.0], atol=1e-9)
    assert outcome.jac is not None and abs(outcome.jac[0]) < 1e-9


def test_central_differences_confirm_convergence():
    # convergence is declared on a central-difference gradient only: the last stencil has the
    # point on both sides of the answer
    points, _, outcome = _run(rosenbrock, [-1.2, 1.0])
    assert outcome.success
    x, h = outcome.x, 6e-6 * np.maximum(np.abs(outcome.x), 1.0)
    for i in range(2):
        for sign in (1.0, -1.0):
            target = x.copy()
            target[i] += sign * h[i]
            assert np.any(np.all(np.isclose(points, target, rtol=0, atol=1e-12), axis=1))


@pytest.mark.parametrize(
    ("x0", "nfev", "nit"),
    [([-1.2, 1.0], 148, 42), (np.zeros(10), 698, 57)],
)
def test_backtracking_option_gives_the_old_run(x0, nfev, nit):
    # the counts of QNMDIF before the line minimization came in (Armijo backtracking, the
    # gradient points in one batch): the same points, now asked for one at a time
    res = minimize(rosenbrock, x0, method="qnmdif", options={"line_search": "backtracking"})
    assert res.success, res.message
    assert (res.nfev, res.nit) == (nfev, nit)
    np.testing.assert_allclose(res.x, np.ones(len(x0)), atol=2e-7)


@pytest.mark.parametrize("x0", [[-1.2, 1.0], np.zeros(10)])
def test_qnmdif_with_line_minimization_converges_on_rosenbrock(x0):
    res = minimize(rosenbrock, x0, method="qnmdif")
    assert res.success, res.message
    np.testing.assert_allclose(res.x, np.ones(len(x0)), atol=1e-6)
    assert res.fun < 1e-12
    old = minimize(rosenbrock, x0, method="qnmdif", options={"line_search": "backtracking"})
    # the line minimization takes fewer, longer steps than the first sufficient decrease
    assert res.nit < old.nit


def test_unknown_line_search_is_an_input_error():
    with pytest.raises(InputError, match="option 'line_search' must be one of"):
        minimize(rosenbrock, [0.0, 0.0], method="qnmdif", options={"line_search": "wolfe"})


def test_qnmdif_designs_an_airfoil_with_either_line_search():
    from aerolab.airfoil import naca
    from aerolab.airfoil.inverse import TargetCp, design
    from aerolab.airfoil.parameterization import CST

    start = naca("0012")
    param, _ = CST.from_airfoil(start, 8)
    fit = param.airfoil(param.fit(naca("2412")), "NACA 2412 (CST-8 fit)")
    target = TargetCp.from_airfoil(fit, 4.0, n_panels=None)  # CST nodes, as the designs
    for line_search in ("parabolic", "backtracking"):
        run = design(target, start, "cst:8", "qnmdif", options={"line_search": line_search})
        assert run.success, run.message
        assert run.rms_dcp < 1e-6
        assert run.evaluations <= 400
        assert set(run.result.evaluations.batch_computed) <= {0, 1}


def test_parabolic_steps_around_failed_evaluations():
    # f = (q - 3)^2 along the line, failing (inf) beyond q = 1.5: the best point below the
    # failures is taken; failing at the first trial q = 1 (and only there): it steps back
    def failing_beyond(x):
        return np.inf if x[0] > 1.5 else float((x[0] - 3.0) ** 2)

    x, p = np.zeros(1), np.array([1.0])
    with np.errstate(all="raise"):
        line, asked = _line(linesearch.parabolic, failing_beyond, x, p, slope=-6.0)
    assert 1.0 <= line.q <= 1.5 and np.isfinite(line.f) and asked <= 20

    def failing_at_one(x):
        return np.inf if abs(x[0] - 1.0) < 1e-12 else float((x[0] - 0.3) ** 2)

    with np.errstate(all="raise"):
        line, asked = _line(linesearch.parabolic, failing_at_one, x, p, slope=-0.6)
    assert line.q == pytest.approx(0.3, rel=1e-6) and asked <= 4
