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
