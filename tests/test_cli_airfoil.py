"""``aerolab airfoil``: analyze, design and study from the command line."""

from __future__ import annotations

import json

import numpy as np
import pytest

from aerolab.airfoil import analyze, naca, xfoil
from aerolab.airfoil.inverse import TargetCp
from aerolab.cli import main


def run_json(capsys, *argv):
    assert main([str(a) for a in argv]) == 0
    return json.loads(capsys.readouterr().out)


def test_analyze_json_panel(capsys):
    out = run_json(capsys, "airfoil", "analyze", "NACA2412", "--alpha", "4", "--json")
    ref = analyze(naca("2412", 160), 4.0)
    assert out["solver"] == "panel" and out["converged"] is True and out["cd"] is None
    assert out["success"] is True and out["status"] == 0 and out["message"]
    assert out["cl"] == pytest.approx(ref.cl, rel=1e-12)
    assert out["cm"] == pytest.approx(ref.cm, rel=1e-12)
    np.testing.assert_allclose(out["cp"], ref.cp)
    assert len(out["x"]) == len(out["cp"]) == 161
    # several angles, another paneling, a Mach number
    out = run_json(
        capsys,
        "airfoil",
        "analyze",
        "0012",
        "--alpha",
        "-2",
        "2",
        "--panels",
        "100",
        "--mach",
        "0.3",
        "--json",
    )
    assert len(out["cl"]) == 2 and out["cl"][0] == pytest.approx(-out["cl"][1], rel=1e-10)
    assert len(out["x"]) == 101 and np.shape(out["cp"]) == (2, 101)


def test_analyze_text_and_file(tmp_path, capsys):
    path = naca("4415", 120).to_file(tmp_path / "n4415.dat")
    assert main(["airfoil", "analyze", str(path), "--alpha", "0", "5"]) == 0
    text = capsys.readouterr().out
    assert "NACA 4415" in text and "5.00" in text
    out = run_json(
        capsys, "airfoil", "analyze", path, "--alpha", "3", "--json", "--out", tmp_path / "run"
    )
    from aerolab.airfoil import Airfoil

    assert out["cl"] == pytest.approx(analyze(Airfoil.from_file(path).repanel(160), 3.0).cl)
    assert 0.8 < out["cl"] < 1.0  # 2 pi (alpha - alpha_0), alpha_0 about -4 deg, times ~1.1
    assert (tmp_path / "run" / "report.html").is_file()
    assert (tmp_path / "run" / "cp.png").is_file()


@pytest.mark.skipif(not xfoil.available(), reason="xfoil is not installed")
def test_analyze_json_viscous_xfoil(capsys):
    out = run_json(
        capsys, "airfoil", "analyze", "NACA0012", "--alpha", "0", "4", "--re", "1e6", "--json"
    )
    assert out["solver"] == "xfoil" and out["converged"] == [True, True]
    assert out["cd"][0] == pytest.approx(0.0054, abs=0.0008)  # NACA 0012, Re 1e6
    assert 0.38 < out["cl"][1] < 0.48  # viscous lift below the inviscid 0.48
    assert len(out["cp"][1]) == len(out["x"])


def one_error_line(capsys, argv, needle):
    assert main([str(a) for a in argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("aerolab: error:")
    assert needle in err
    return err


def test_bad_input_exits_2_with_one_line(tmp_path, capsys):
    one_error_line(capsys, ["airfoil", "analyze", "NACA99", "--alpha", "4"], "neither")
    one_error_line(
        capsys,
        ["airfoil", "analyze", "0012", "--alpha", "4", "--re", "1e6", "--solver", "panel"],
        "--re needs --solver xfoil",
    )
    one_error_line(capsys, ["airfoil", "analyze", "0012", "--alpha", "nan"], "finite")
    one_error_line(capsys, ["airfoil", "analyze", "0012", "--alpha", "2", "--mach", "1.5"], "Mach")
    bad = tmp_path / "bad.dat"
    bad.write_text("bad foil\n1.0 0.0\n0.5 0.05\n0.0 zero\n")
    one_error_line(capsys, ["airfoil", "analyze", bad, "--alpha", "2"], "bad.dat, line 4")
    cp = tmp_path / "target.cp"
    cp.write_text("# x Cp\n1 0.2\n0.5 -0.3\n0 1\n0.5 x\n")
    one_error_line(
        capsys,
        [
            "airfoil",
            "design",
            "--start",
            "0012",
            "--target",
            cp,
            "--alpha",
            "4",
            "--out",
            tmp_path / "o",
        ],
        "target.cp, line 5",
    )
    one_error_line(
        capsys,
        [
            "airfoil",
            "design",
            "--start",
            "0012",
            "--target",
            "2412",
            "--alpha",
            "4",
            "--params",
            "spline:4",
            "--out",
            tmp_path / "o",
        ],
        "unknown parameterization",
    )
    one_error_line(
        capsys,
        [
            "airfoil",
            "design",
            "--start",
            "0012",
            "--target",
            "2412",
            "--alpha",
            "4",
            "--workers",
            "0",
            "--out",
            tmp_path / "o",
        ],
        "--workers",
    )


def test_design_writes_the_run_directory(tmp_path, capsys):
    target = TargetCp.from_airfoil(naca("2412"), 4.0)
    cp_file = target.to_file(tmp_path / "naca2412.cp")
    out_dir = tmp_path / "run"
    out = run_json(
        capsys,
        "airfoil",
        "design",
        "--start",
        "NACA0012",
        "--target",
        cp_file,
        "--alpha",
        "4",
        "--params",
        "cst:6",
        "--rms-goal",
        "0.02",
        "--out",
        out_dir,
        "--json",
    )
    for name in (
        "designed.dat",
        "cp.png",
        "shapes.png",
        "convergence.png",
        "report.html",
        "result.json",
    ):
        assert (out_dir / name).is_file(), name
    saved = json.loads((out_dir / "result.json").read_text())
    for key in ("rms_dcp", "evaluations", "wall_time", "success", "status", "message"):
        assert saved[key] == out[key]
    # the design parameters, by name, with start and final values, bounds and units
    rows = saved["run"]["parameters"]
    assert [r["name"] for r in rows[:2]] == ["cst_upper_0", "cst_upper_1"] and len(rows) == 12
    assert set(rows[0]) == {"name", "start", "final", "lower", "upper", "units"}
    page = (out_dir / "report.html").read_text()
    assert "Design parameters (cst:6)" in page and "<td>cst_lower_5</td>" in page
    assert out["rms_dcp"] <= 0.02 < out["rms_dcp_start"]
    assert out["evaluations"] > 0 and out["wall_time"] > 0 and out["method"] == "parqnm"
    from aerolab.airfoil import Airfoil

    designed = Airfoil.from_file(out_dir / "designed.dat")
    assert designed.max_thickness == pytest.approx(0.12, abs=0.01)
    # text output, QNMDIF, a closed trailing edge
    assert (
        main(
            [
                "airfoil",
                "design",
                "--start",
                "0012",
                "--target",
                "2412",
                "--alpha",
                "4",
                "--method",
                "qnmdif",
                "--closed-te",
                "--rms-goal",
                "0.03",
                "--out",
                str(tmp_path / "q"),
            ]
        )
        == 0
    )
    text = capsys.readouterr().out
    assert text.startswith("QNMDIF: rms dCp") and "report:" in text
    saved = json.loads((tmp_path / "q" / "result.json").read_text())
    assert saved["te_gap"] < 1e-12 and saved["method"] == "qnmdif"


def test_design_journal_resumes(tmp_path, capsys):
    argv = [
        "airfoil",
        "design",
        "--start",
        "0012",
        "--target",
        "2412",
        "--alpha",
        "4",
        "--params",
        "cst:4",
        "--rms-goal",
        "0.05",
        "--journal",
        tmp_path / "j.jsonl",
        "--json",
    ]
    first = run_json(capsys, *argv, "--out", tmp_path / "a")
    again = run_json(capsys, *argv, "--out", tmp_path / "b")
    assert again["rms_dcp"] == first["rms_dcp"] and again["evaluations"] == first["evaluations"]
    run = json.loads((tmp_path / "b" / "result.json").read_text())["run"]
    stats = run["optimize"]["evaluations"]
    assert stats["computed"] == 0 and stats["replayed"] > 0  # nothing solved the second time


# ----------------------------------------------------------------------------- issue 14
def strict_json(text):
    """Parse JSON, refusing the NaN and Infinity tokens that are not JSON."""

    def refuse(token):
        raise AssertionError(f"{token} in the JSON output")

    return json.loads(text, parse_constant=refuse)


def _coordinates(path, x, y, head="foil"):
    body = "\n".join(f"{a:.10f} {b:.10f}" for a, b in zip(x, y, strict=True))
    path.write_text(f"{head}\n{body}\n")
    return path


def _design(*extra, out="o"):
    return ["airfoil", "design", "--start", "0012", "--alpha", "4", "--out", out, *extra]


def test_unreadable_files_exit_2_with_one_line(tmp_path, capsys):
    body = "\n".join(f"{x:.6f} {y:.6f}" for x, y in zip(*naca("0012", 20).points.T, strict=True))
    (tmp_path / "latin.dat").write_bytes(("caf\xe9\n" + body).encode("latin-1"))
    (tmp_path / "empty.dat").write_bytes(b"")
    (tmp_path / "blank.dat").write_text("\n  \n\n")
    (tmp_path / "folder").mkdir()
    cases = {
        "latin.dat": "latin.dat, line 1: not UTF-8 text",
        "empty.dat": "empty.dat: the file is empty",
        "blank.dat": "blank.dat: the file holds only blank lines",
        "folder": "folder: is a directory",
    }
    for name, needle in cases.items():
        path = tmp_path / name
        one_error_line(capsys, ["airfoil", "analyze", path, "--alpha", "2"], needle)
        one_error_line(capsys, _design("--target", path, out=tmp_path / "o"), needle)
        one_error_line(capsys, _design("--target-airfoil", path, out=tmp_path / "o"), needle)
    missing = tmp_path / "missing.dat"
    one_error_line(capsys, ["airfoil", "analyze", missing, "--alpha", "2"], "no such file")
    one_error_line(capsys, _design("--target", missing, out=tmp_path / "o"), "no such file")
    one_error_line(
        capsys, _design("--target-airfoil", missing, out=tmp_path / "o"), "missing.dat: cannot"
    )
    assert not (tmp_path / "o").exists()  # nothing written before the inputs were checked


def test_degenerate_contours_exit_2_for_either_solver(tmp_path, capsys):
    x = 0.5 * (1 - np.cos(np.linspace(0, np.pi, 61)))
    camber = 0.02 / 0.16 * (0.8 * x - x**2)
    line = _coordinates(
        tmp_path / "line.dat", np.r_[x[::-1], x[1:]], np.r_[camber[::-1], camber[1:]]
    )
    flat = _coordinates(tmp_path / "flat.dat", np.r_[x[::-1], x[1:]], np.zeros(121))
    a = naca("0012", 80)
    (xu, yu), (xl, yl) = a.upper(), a.lower()
    k = int(np.argmin(np.abs(xu - 0.6)))
    yu[k] = np.interp(xu[k], xl, yl)
    pinch = _coordinates(tmp_path / "pinch.dat", np.r_[xu[::-1], xl[1:]], np.r_[yu[::-1], yl[1:]])
    for solver in ("panel", "xfoil"):
        for path, needle in ((line, "no thickness"), (flat, "no thickness"), (pinch, "touch")):
            argv = ["airfoil", "analyze", path, "--alpha", "2", "--solver", solver]
            one_error_line(capsys, argv, needle)


def test_numbers_out_of_range_exit_2_with_one_line(tmp_path, capsys):
    analyze_cases = [
        (["--alpha", "1e308"], "--alpha must be in [-180, 180]"),
        (["--alpha", "inf"], "--alpha must be a finite number"),
        (["--alpha", "NaN"], "--alpha must be a finite number"),
        (["--alpha", "2", "--mach", "nan"], "--mach must be a finite number"),
        (["--alpha", "2", "--mach", "-0.1"], "--mach must be in [0, 1)"),
        (["--alpha", "2", "--mach", "1"], "--mach must be in [0, 1)"),
        (["--alpha", "2", "--re", "0"], "--re must be in [1000, 1e+09]"),
        (["--alpha", "2", "--re", "inf"], "--re must be a finite number"),
        (["--alpha", "2", "--re", "1e6", "--ncrit", "0"], "--ncrit must be in (0, 20]"),
        (["--alpha", "2", "--re", "1e6", "--ncrit", "nan"], "--ncrit must be a finite"),
        (["--alpha", "2", "--panels", "5000"], "--panels must be between 10 and 2000"),
        (["--alpha", "2", "--panels", "2"], "--panels must be between 10 and 2000"),
        (["--alpha", "2", "--solver", "xfoil", "--panels", "400"], "between 10 and 360"),
        (["--alpha", *["1"] * 1001], "--alpha takes 1 to 1000 angles, got 1001"),
    ]
    for extra, needle in analyze_cases:
        one_error_line(capsys, ["airfoil", "analyze", "0012", *extra], needle)
    out = tmp_path / "o"
    design_cases = [
        (["--target", "2412", "--alpha", "1e308"], "--alpha must be in [-180, 180]"),
        (["--target", "2412", "--mach", "inf"], "--mach must be a finite number"),
        (["--target", "2412", "--maxfev", "0"], "--maxfev must be a whole number from 1"),
        (["--target", "2412", "--maxfev", "10000000"], "from 1 to 100000"),
        (["--target", "2412", "--rms-goal", "nan"], "--rms-goal must be a finite number"),
        (["--target", "2412", "--rms-goal", "-1"], "--rms-goal must be in [0, 10]"),
        (["--target", "2412", "--min-thickness", "inf"], "--min-thickness must be a finite"),
        (["--target", "2412", "--min-thickness", "0.5"], "--min-thickness must be in [0, 0.5)"),
        (["--target", "2412", "--panels", "100000"], "--panels must be between 10 and 2000"),
    ]
    for extra, needle in design_cases:
        one_error_line(capsys, _design(*extra, out=out), needle)
    one_error_line(capsys, ["airfoil", "study", "--maxfev", "0"], "--maxfev must be a whole")
    assert not out.exists()


def test_angles_outside_the_model_are_flagged_on_stderr(capsys):
    for alpha in ("90", "180", "-90", "30"):
        assert main(["airfoil", "analyze", "2412", "--alpha", alpha, "--json"]) == 0
        captured = capsys.readouterr()
        out = strict_json(captured.out)
        assert out["success"] is False and out["status"] == 5 and out["converged"] is False
        assert "the inviscid panel method does not apply" in out["message"]
        assert captured.err.count("\n") == 1 and "does not apply" in captured.err
        assert out["cl"] is not None  # the numbers are kept, for inspection
    assert main(["airfoil", "analyze", "2412", "--alpha", "4", "90"]) == 0
    captured = capsys.readouterr()
    assert captured.out.splitlines()[2].endswith("yes") and captured.out.splitlines()[3].endswith(
        "NO"
    )
    assert "not a success: 1 of 2 angles outside the model's range" in captured.out
    # within the range: no warning, the same numbers as before
    assert main(["airfoil", "analyze", "2412", "--alpha", "25", "--json"]) == 0
    captured = capsys.readouterr()
    assert strict_json(captured.out)["success"] is True and captured.err == ""


@pytest.mark.skipif(not xfoil.available(), reason="xfoil is not installed")
def test_xfoil_out_of_range_and_unconverged_points_are_null_and_flagged(capsys):
    argv = ["airfoil", "analyze", "0012", "--alpha", "4", "90", "--re", "1e6", "--json"]
    assert main(argv) == 0
    captured = capsys.readouterr()
    out = strict_json(captured.out)
    assert out["converged"] == [True, False] and out["cl"][1] is None
    assert out["success"] is False and "outside the model's range" in out["message"]
    assert "does not apply" in captured.err


def test_the_wrong_kind_of_file_exits_2_saying_which_option(tmp_path, capsys):
    coords = naca("2412", 120).to_file(tmp_path / "n2412.dat")
    err = one_error_line(
        capsys,
        _design("--target", coords, out=tmp_path / "o"),
        "looks like an airfoil coordinate file, not 'x Cp'",
    )
    assert f"use --target-airfoil {coords}" in err
    lednicer = naca("2412", 120).to_file(tmp_path / "led.dat", fmt="lednicer")
    one_error_line(capsys, _design("--target", lednicer, out=tmp_path / "o"), "Lednicer")
    cp = TargetCp.from_airfoil(naca("2412"), 4.0).to_file(tmp_path / "t.cp")
    for argv in (
        ["airfoil", "analyze", cp, "--alpha", "2"],
        _design("--target-airfoil", cp, out=tmp_path / "o"),
        ["airfoil", "design", "--start", cp, "--target", "2412", "--alpha", "4", "--out", "o"],
    ):
        one_error_line(capsys, argv, "looks like a pressure distribution (x Cp)")


def test_an_empty_out_is_refused(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)  # a run directory "" would be the current one
    needle = "--out: the run directory name is empty"
    one_error_line(capsys, ["airfoil", "analyze", "0012", "--alpha", "2", "--out", ""], needle)
    one_error_line(capsys, _design("--target", "2412", out=""), needle)
    one_error_line(capsys, _design("--target", "2412", out="  "), needle)
    one_error_line(capsys, ["airfoil", "study", "--out", ""], needle)
    assert list(tmp_path.iterdir()) == []


def test_json_is_strict(tmp_path, capsys):
    out = run_json(capsys, "airfoil", "analyze", "2412", "--alpha", "0", "90", "--json")
    assert out["status"] == 5
    assert main(["airfoil", "analyze", "2412", "--alpha", "6", "--mach", "0.9", "--json"]) == 0
    out = strict_json(capsys.readouterr().out)
    assert out["success"] is False and "Karman-Tsien" in out["message"]


def test_a_design_beyond_the_range_warns_on_stderr(tmp_path, capsys):
    argv = _design("--target", "2412", "--params", "cst:2", "--maxfev", "5", "--json")
    argv[argv.index("--alpha") + 1] = "30"
    argv[argv.index("--out") + 1] = str(tmp_path / "d")
    assert main(argv) == 0
    captured = capsys.readouterr()
    assert strict_json(captured.out)["alpha_deg"] == 30.0
    assert captured.err.count("\n") == 1 and "--alpha 30: beyond +-25 deg" in captured.err


def test_an_out_that_cannot_be_a_folder_fails_before_the_run(tmp_path, capsys):
    a_file = tmp_path / "file"
    a_file.write_text("x")
    for out in (a_file, a_file / "under"):
        one_error_line(capsys, ["airfoil", "analyze", "0012", "--alpha", "2", "--out", out], "file")
        one_error_line(capsys, _design("--target", "2412", out=out), str(a_file))
        one_error_line(capsys, ["airfoil", "study", "--out", out], str(a_file))
    assert capsys.readouterr().out == ""  # nothing printed before the error
