"""``aerolab airfoil study``: PARQNM against QNMDIF on the exact NACA 2412, a warm-up outside
the timed runs, PARQNM on the machine's cores, measured and modelled times."""

from __future__ import annotations

import json
import os
from types import SimpleNamespace

import pytest

from aerolab.airfoil.refine import DAMPING, SCHEDULE
from aerolab.cli import main
from aerolab.studies import airfoil_design

# the exact NACA 2412 is no CST-8 shape: with cst:8 both runs stop at the representation floor
# (rms 9.9e-3, found independently by SciPy's least_squares in test_airfoil_inverse.py); the
# auto parameterization goes below 2e-3
RMS_CEILING = 1.04e-2
SHAPE_CEILING = 2.5e-3


def _one_error_line(capsys, argv, needle):
    assert main([str(a) for a in argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("aerolab: error:")
    assert needle in err


@pytest.mark.slow
def test_study_command(tmp_path, capsys):
    out = tmp_path / "study"
    assert main(["airfoil", "study", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "exact NACA 2412" in text and "report:" in text
    assert "Warm-up (" in text and "outside both timed runs" in text
    assert "Measured on this machine" in text and "Modelled, the paper's setting" in text
    result = json.loads((out / "result.json").read_text())
    cores = os.cpu_count() or 1
    workers = cores if cores > 1 else 0
    assert result["workers"] == workers and result["cores"] == cores
    # 2n processors, n the design variables of the last stage of params="auto" (48 or 96 modes)
    assert result["solver_seconds"] == 60.0 and result["processors"] in (96, 192)
    assert result["warmup_seconds"] > 0
    assert result["measured_columns"] == ["wall_time"]
    assert result["modelled_columns"] == ["modelled_time"]
    par, seq = result["rows"]
    assert par["label"] == (f"PARQNM ({workers} processes)" if workers else "PARQNM (in-process)")
    assert seq["label"] == "QNMDIF (serial)"
    for row in (par, seq):
        assert row["rms_dcp"] <= RMS_CEILING and row["max_shape_error"] <= SHAPE_CEILING
        assert row["rms_dcp_exact"] == pytest.approx(row["rms_dcp"], rel=1e-9)
        assert row["evaluations"] <= 800
        assert row["modelled_time"] == pytest.approx(60.0 * row["rounds"])
        assert result["modelled_time"][row["label"]] == row["modelled_time"]
    assert seq["rounds"] == seq["evaluations"]  # sequential: every evaluation is a round
    assert par["rounds"] < 0.1 * seq["rounds"]
    # QNMDIF's (CST) stage went one point at a time; the batches of params="auto"'s
    # refinement (Jacobians of 2m points, the candidate steps) are the only larger ones
    refinement = {len(DAMPING)} | {2 * m for m in SCHEDULE}
    assert (
        set(result["runs"][seq["label"]]["optimize"]["evaluations"]["batch_computed"])
        <= {
            0,
            1,
        }
        | refinement
    )
    for name in ("cp.png", "shapes.png", "convergence.png", "times.png", "report.html"):
        assert (out / name).is_file()
    report = (out / "report.html").read_text()
    assert "Measured on this machine" in report and "Modelled" in report


def test_json_and_solver_seconds_in_process(capsys):
    assert main(["airfoil", "study", "--workers", "0", "--solver-seconds", "2.5", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["workers"] == 0 and data["solver_seconds"] == 2.5
    assert any("measured wall time" in h for h in data["headers"])
    assert any("modelled time" in h and "2.5 s a run" in h for h in data["headers"])
    # 2n processors, n the design variables of the last stage of params="auto"
    rounds = next(i for i, h in enumerate(data["headers"]) if h.startswith("rounds ("))
    modelled = next(i for i, h in enumerate(data["headers"]) if h.startswith("modelled"))
    par, seq = data["rows"]
    assert par[0] == "PARQNM (in-process)"
    for row in (par, seq):
        assert row[modelled] == pytest.approx(2.5 * row[rounds])
    assert data["rounds_ratio"] == pytest.approx(par[rounds] / seq[rounds])
    assert data["warmup_seconds"] > 0


def test_warm_up_and_pool_start_stay_out_of_the_timed_runs(monkeypatch):
    # the pool is made once, before any design; short warm-up designs with both methods come
    # first (the PARQNM one on the pool, so every worker compiles or loads its kernels), then
    # the two timed runs, PARQNM on that same pool
    calls, pools = [], []
    real_design, real_pool = airfoil_design.design, airfoil_design.process_pool

    def pool(workers):
        made = real_pool(workers)
        pools.append((workers, made, len(calls)))
        return made

    def design(target, start, **kw):
        calls.append((kw["method"], kw["executor"], kw["options"]["maxfev"]))
        return real_design(target, start, **kw)

    monkeypatch.setattr(airfoil_design, "process_pool", pool)
    monkeypatch.setattr(airfoil_design, "design", design)
    study = airfoil_design.run(workers=2, maxfev=120)
    assert len(pools) == 1 and pools[0][0] == 2 and pools[0][2] == 0
    made = pools[0][1]
    warm = airfoil_design._WARMUP_MAXFEV
    assert calls == [
        ("parqnm", made, warm["parqnm"]),
        ("qnmdif", None, warm["qnmdif"]),
        ("parqnm", made, 120),
        ("qnmdif", None, 120),
    ]
    assert study.workers == 2 and study.warmup_seconds > 0
    assert [r.label for r in study.rows] == ["PARQNM (2 processes)", "QNMDIF (serial)"]
    # the timed runs' wall times are their own, the warm-up's is not in them
    assert study.wall_time > study.warmup_seconds + sum(r.wall_time for r in study.rows) * 0.99


def test_default_workers_are_the_cores(monkeypatch):
    monkeypatch.setattr(os, "cpu_count", lambda: 8)
    assert airfoil_design.default_workers() == 8
    monkeypatch.setattr(os, "cpu_count", lambda: 1)
    assert airfoil_design.default_workers() == 0
    monkeypatch.setattr(os, "cpu_count", lambda: None)
    assert airfoil_design.default_workers() == 0


def test_rounds_count_batches_of_up_to_2n_points():
    run = SimpleNamespace(
        evaluations=400,
        preconditioning_evaluations=32,
        solver="panel",
        result=SimpleNamespace(
            evaluations=SimpleNamespace(batch_computed=(33, 8, 32, 0, 8, 40, 64))
        ),
    )
    # 33 points on 32 processors: two rounds; a cached batch (0): none; + the preconditioning
    assert airfoil_design.rounds(run, False, 32) == 2 + 1 + 1 + 1 + 2 + 2 + 1
    assert airfoil_design.rounds(run, True, 32) == 400
    run.result.x = [0.0] * 16  # by default 2n processors
    assert airfoil_design.rounds(run, False) == airfoil_design.rounds(run, False, 32)


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--solver-seconds", "0"], "--solver-seconds must be in (0, 86400]"),
        (["--solver-seconds", "-5"], "--solver-seconds must be in"),
        (["--solver-seconds", "nan"], "--solver-seconds"),
        (["--workers", "-1"], "--workers must be a whole number from 0 to"),
        (["--workers", "100000"], "--workers must be a whole number from 0 to"),
    ],
)
def test_bad_study_options_exit_2_with_one_line(capsys, argv, needle):
    _one_error_line(capsys, ["airfoil", "study", *argv], needle)
