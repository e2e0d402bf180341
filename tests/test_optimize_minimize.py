"""PARQNM and QNMDIF on problems with known optima, and the minimize interface."""

import json
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
from conftest import RecordingThreads
from scipy.optimize import Bounds

from aerolab.errors import InputError
from aerolab.optimize import minimize, process_pool
from aerolab.optimize.problems import Flaky, rosenbrock
from aerolab.results import Status

METHODS = ["parqnm", "qnmdif"]


@pytest.mark.parametrize("method", METHODS)
def test_rosenbrock_2d_from_the_classic_start(method):
    res = minimize(rosenbrock, [-1.2, 1.0], method=method)
    assert res.success, res.message
    np.testing.assert_allclose(res.x, [1.0, 1.0], atol=1e-6)
    assert res.fun < 1e-12
    assert res.nit == len(res.history) > 10
    assert res.nfev == res.evaluations.computed


@pytest.mark.parametrize("method", METHODS)
def test_rosenbrock_10d_from_the_origin(method):
    res = minimize(rosenbrock, np.zeros(10), method=method)
    assert res.success, res.message
    np.testing.assert_allclose(res.x, np.ones(10), atol=1e-6)


def _batch_sizes(algorithm, n, **overrides):
    """Run an algorithm generator by hand; returns the sizes of its batches and its outcome."""
    from aerolab.optimize.asktell import AskTell
    from aerolab.optimize.minimize import parse_bounds
    from aerolab.optimize.quasi_newton import Settings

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
    lb, ub = parse_bounds(None, n)
    machine = AskTell(algorithm(np.zeros(n), lb, ub, Settings(**options)))
    sizes = []
    while (X := machine.ask()) is not None:
        sizes.append(len(X))
        machine.tell(rosenbrock(X))
    return sizes, machine.outcome


def test_parqnm_batches_have_the_paper_sizes():
    from aerolab.optimize.quasi_newton import parqnm

    n = 4
    sizes, outcome = _batch_sizes(parqnm, n)
    assert outcome.success
    # x0 with its 2n-point gradient, then 2n-point gradients and k = 6 point line searches
    assert sizes[0] == 2 * n + 1 and set(sizes[1:]) == {2 * n, 6}
    sizes, _ = _batch_sizes(parqnm, n, speculative=1)  # one stencil rides with the line search
    assert 6 + 2 * n in sizes


def test_qnmdif_line_search_is_sequential():
    from aerolab.optimize.quasi_newton import qnmdif

    sizes, outcome = _batch_sizes(qnmdif, 3)
    assert outcome.success
    # one point at a time, the gradient's points too (the switch from forward to central
    # differences: tests/test_optimize_qnmdif.py)
    assert set(sizes) == {1}


@pytest.mark.parametrize("method", METHODS)
def test_optimum_on_a_bound(method):
    # Rosenbrock with x1 <= 0.5: the constrained minimum is (0.5, 0.25) with x1 at its bound
    res = minimize(rosenbrock, [-1.2, 1.0], method=method, bounds=[(-2, 0.5), (-2, 2)])
    assert res.success, res.message
    np.testing.assert_allclose(res.x, [0.5, 0.25], atol=1e-6)
    assert res.x[0] == 0.5


def test_bounds_as_scipy_object_and_x0_outside_is_projected():
    res = minimize(rosenbrock, [3.0, 3.0], bounds=Bounds([1.5, 1.5], [4.0, 4.0]))
    np.testing.assert_allclose(res.x, [1.5, 2.25], atol=1e-6)
    assert np.all(res.x >= 1.5)


def test_same_answer_from_every_executor():
    x0 = np.zeros(4)
    serial = minimize(rosenbrock, x0)
    vectorized = minimize(rosenbrock, x0, vectorized=True)
    with ThreadPoolExecutor(4) as threads:
        threaded = minimize(rosenbrock, x0, executor=threads)
    with process_pool(2) as pool:
        processes = minimize(rosenbrock, x0, executor=pool)
        processes_vec = minimize(rosenbrock, x0, executor=pool, vectorized=True)
    for other in (vectorized, threaded, processes, processes_vec):
        np.testing.assert_allclose(other.x, serial.x, rtol=0, atol=1e-10)
        assert other.nit == serial.nit


def test_speculative_gradients_are_reused_from_the_cache():
    with ThreadPoolExecutor(16) as threads:  # 16 workers: 8 trial points and one 2n=8 stencil
        spec = minimize(rosenbrock, np.zeros(4), executor=threads)
        plain = minimize(rosenbrock, np.zeros(4), executor=threads, options={"speculative": False})
    np.testing.assert_array_equal(spec.x, plain.x)  # speculation never changes the path
    assert spec.evaluations.cached >= 8
    assert plain.evaluations.cached < spec.evaluations.cached


def test_ten_percent_of_evaluations_failing():
    flaky = Flaky(rosenbrock, fraction=0.1, seed=3)
    res = minimize(flaky, [-1.2, 1.0])
    assert res.success, res.message
    assert res.evaluations.failed >= 0.05 * res.evaluations.computed
    np.testing.assert_allclose(res.x, [1.0, 1.0], atol=1e-6)


def test_per_variable_steps_and_floors():
    # a badly scaled problem: x1 lives around 1e4
    def fun(x):
        return (x[0] - 2.0) ** 2 + ((x[1] - 3e4) / 1e4) ** 2

    res = minimize(fun, [0.0, 1e4], options={"fd_step": [1e-6, 1e-6], "fd_floor": [1e-6, 1e-2]})
    np.testing.assert_allclose(res.x, [2.0, 3e4], rtol=1e-6)


def test_limits_and_callback():
    res = minimize(rosenbrock, [-1.2, 1.0], options={"maxiter": 3})
    assert res.status == 1 and not res.success and res.nit == 3

    seen = []

    def stop_after_two(intermediate):
        seen.append(intermediate.fun)
        return len(seen) == 2

    res = minimize(rosenbrock, [-1.2, 1.0], callback=stop_after_two)
    assert res.status == 3 and res.nit == 2 and res.fun == seen[-1]

    res = minimize(rosenbrock, [-1.2, 1.0], options={"maxfev": 30})
    assert res.status == 1 and res.nfev >= 30 and res.nfev < 60


def test_history_and_json():
    res = minimize(rosenbrock, [-1.2, 1.0], method="qnmdif")
    record = res.history[-1]
    assert record.fun == res.fun and record.grad_norm <= 1e-6 or res.message
    assert sum(r.nfev for r in res.history) <= res.nfev
    assert all(r.wall_time >= 0 and r.step > 0 for r in res.history)
    data = json.loads(res.to_json())
    assert data["method"] == "qnmdif" and data["success"] is True
    assert len(data["history"]) == res.nit and data["evaluations"]["computed"] == res.nfev


def test_bad_input_is_refused():
    with pytest.raises(InputError, match="unknown method"):
        minimize(rosenbrock, [0, 0], method="newton")
    with pytest.raises(InputError, match="unknown option 'gtoll'"):
        minimize(rosenbrock, [0, 0], options={"gtoll": 1e-3})
    with pytest.raises(InputError, match="lower bound"):
        minimize(rosenbrock, [0, 0], bounds=[(1, 0), (0, 1)])
    with pytest.raises(InputError, match="2 variables"):
        minimize(rosenbrock, [0, 0], bounds=[(0, 1)])
    with pytest.raises(InputError, match="NaN"):
        minimize(rosenbrock, [0, np.nan])
    with pytest.raises(InputError, match="line_range"):
        minimize(rosenbrock, [0, 0], options={"line_range": (2.0, 1.0)})


def test_failure_at_the_start_is_reported():
    res = minimize(Flaky(rosenbrock, fraction=1.0), [0.0, 0.0])
    assert res.status == 4 and not res.success and "starting point" in res.message
    assert res.status is Status.ALL_FAILED and res.fun == np.inf
    data = json.loads(res.to_json())  # strict JSON: the infinite objective is null
    assert data["fun"] is None and data["status"] == 4 and data["success"] is False


def test_line_refine_adds_a_finer_batch_and_still_converges():
    from aerolab.optimize.quasi_newton import parqnm

    sizes, outcome = _batch_sizes(parqnm, 3, line_refine=True, line_points=5)
    assert outcome.success
    np.testing.assert_allclose(outcome.x, np.ones(3), atol=1e-6)
    assert 5 in sizes and 2 * 3 in sizes


def test_progress_bar_is_silent_off_a_terminal(capsys):
    minimize(rosenbrock, [-1.2, 1.0])
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err == ""


def test_chunking_options_split_batches_and_keep_the_path():
    x0 = np.zeros(4)
    plain = minimize(rosenbrock, x0, vectorized=True)
    with RecordingThreads(2) as pool:
        chunked = minimize(
            rosenbrock,
            x0,
            executor=pool,
            vectorized=True,
            options={"chunks_per_worker": 4, "min_chunk": 2},
        )
    np.testing.assert_allclose(chunked.x, plain.x, rtol=0, atol=1e-10)
    assert chunked.nit == plain.nit and chunked.nfev == plain.nfev
    # the 2n = 8 stencils and 8-point line searches in 4 chunks, every point submitted once
    assert max(pool.sizes) <= 3 and pool.sizes.count(2) >= 4 * chunked.nit
    assert sum(pool.sizes) == chunked.nfev
    with pytest.raises(InputError, match="chunks_per_worker"):
        minimize(rosenbrock, x0, vectorized=True, options={"chunks_per_worker": 0})


# ---- Parameters as x0 -------------------------------------------------------------------------


def _rosenbrock_parameters(**common):
    from aerolab.parameters import Parameter, Parameters

    return Parameters(
        [Parameter("a", -1.2, lower=-2.0, upper=0.5, **common), Parameter("b", 1.0, **common)]
    )


@pytest.mark.parametrize("method", METHODS)
def test_parameters_run_equals_the_array_run_with_the_same_bounds(method):
    params = _rosenbrock_parameters()
    by_array = minimize(rosenbrock, [-1.2, 1.0], method=method, bounds=[(-2, 0.5), (None, None)])
    by_params = minimize(rosenbrock, params, method=method)
    np.testing.assert_array_equal(by_params.x, by_array.x)
    assert (by_params.fun, by_params.nit, by_params.nfev) == (
        by_array.fun,
        by_array.nit,
        by_array.nfev,
    )
    assert by_array.params is None
    assert by_params.params.names == ("a", "b")
    np.testing.assert_array_equal(by_params.params.values(), by_params.x)
    assert by_params.params["a"].upper == 0.5  # bounds and the rest are kept


def test_fixed_parameters_stay_fixed_and_the_objective_sees_every_value():
    from aerolab.parameters import Parameter, Parameters

    params = Parameters(
        [Parameter("a", -1.2), Parameter("unused", 7.0, free=False), Parameter("b", 1.0)]
    )
    seen = []

    def fun(v):
        seen.append(np.array(v))
        return rosenbrock(v[[0, 2]])

    res = minimize(fun, params)
    assert res.success, res.message
    assert res.x.shape == (2,) and res.jac.shape == (2,)
    np.testing.assert_allclose(res.x, [1.0, 1.0], atol=1e-6)
    assert all(v.shape == (3,) and v[1] == 7.0 for v in seen)
    assert res.params.names == ("a", "unused", "b") and res.params.free_names == ("a", "b")
    assert res.params["unused"].value == 7.0 and not res.params["unused"].free
    np.testing.assert_array_equal([res.params["a"].value, res.params["b"].value], res.x)
    # the same path as the free variables alone
    alone = minimize(rosenbrock, [-1.2, 1.0])
    np.testing.assert_array_equal(res.x, alone.x)


def test_fixed_parameters_in_a_vectorized_process_run():
    from aerolab.parameters import Parameter, Parameters

    # Rosenbrock in (a, b, c) with c = 1 fixed: the minimum is at a = b = 1
    params = Parameters([Parameter("a", 0.0), Parameter("b", 0.0), Parameter("c", 1.0)]).fix("c")
    with process_pool(2) as pool:
        res = minimize(rosenbrock, params, vectorized=True, executor=pool)
    assert res.success, res.message
    np.testing.assert_allclose(res.x, [1.0, 1.0], atol=1e-6)
    assert res.params["c"].value == 1.0


def test_parameter_scale_sets_the_floor_of_the_finite_difference_steps():
    from aerolab.optimize.gradient import CENTRAL_STEP
    from aerolab.parameters import Parameter, Parameters

    def fun(x):
        return (x[0] - 20.0) ** 2 / 100.0 + (x[1] - 3.0) ** 2

    scales = np.array([100.0, 1.0])
    params = Parameters([Parameter("a", 0.0, scale=100.0), Parameter("b", 0.0)])
    by_params = minimize(fun, params)
    by_floor = minimize(fun, [0.0, 0.0], options={"fd_floor": CENTRAL_STEP * scales})
    np.testing.assert_array_equal(by_params.x, by_floor.x)
    assert by_params.nfev == by_floor.nfev
    # the first gradient at the origin steps by fd_step * scale
    points = []
    minimize(lambda x: points.append(np.array(x)) or fun(x), params, options={"maxiter": 1})
    np.testing.assert_allclose(points[1] - points[0], [CENTRAL_STEP * 100.0, 0.0])
    # an explicit floor wins over the scale
    explicit = minimize(fun, params, options={"fd_floor": CENTRAL_STEP})
    plain = minimize(fun, [0.0, 0.0])
    np.testing.assert_array_equal(explicit.x, plain.x)


def test_parameters_with_bounds_or_nothing_free_are_refused():
    params = _rosenbrock_parameters()
    with pytest.raises(InputError, match="leave out bounds="):
        minimize(rosenbrock, params, bounds=[(-1, 1), (-1, 1)])
    with pytest.raises(InputError, match="no free parameter"):
        minimize(rosenbrock, params.fix("a", "b"))


def test_parameters_in_the_callback_and_the_json():
    params = _rosenbrock_parameters()
    seen = []
    res = minimize(rosenbrock, params, callback=lambda r: seen.append(r.params) and False)
    assert seen and all(p.names == ("a", "b") for p in seen)
    data = json.loads(res.to_json())
    assert data["params"]["a"]["upper"] == 0.5
    assert data["params"]["b"]["lower"] is None and data["params"]["b"]["std"] is None
