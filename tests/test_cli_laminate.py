"""``aerolab laminate``: analyze, box and optimize from the command line."""

import json

import numpy as np
import pytest

from aerolab.cli import main
from aerolab.composites.boxbeam import BoxSection
from aerolab.composites.config import EXAMPLE_CONFIG, problem_from_config
from aerolab.composites.laminate import Laminate
from aerolab.composites.materials import AS4_3501_6


def run_json(capsys, *argv):
    assert main(list(argv)) == 0
    return json.loads(capsys.readouterr().out)


def test_analyze_json(capsys):
    out = run_json(
        capsys, "laminate", "analyze", "[0/±45/90]s", "--material", "as4-3501-6", "--json"
    )
    lam = Laminate.from_string("[0/±45/90]s", AS4_3501_6)
    assert out["plies_deg"] == [0, 45, -45, 90, 90, -45, 45, 0]
    np.testing.assert_allclose(out["A"], lam.A)
    np.testing.assert_allclose(out["D"], lam.D)
    assert np.abs(np.array(out["B"])).max() < 1e-6
    assert out["symmetric"] and out["balanced"]
    assert out["engineering_constants"]["Ex"] == pytest.approx(lam.engineering_constants().Ex)


def test_analyze_material_file_and_thickness(tmp_path, capsys):
    path = tmp_path / "ply.toml"
    path.write_text(
        "E1 = 140e9\nE2 = 10e9\nG12 = 5e9\nnu12 = 0.3\nthickness = 0.2e-3\n"
        "Xt = 1.5e9\nXc = 1.2e9\nYt = 5e7\nYc = 2e8\nS = 7e7\n"
    )
    out = run_json(
        capsys,
        "laminate",
        "analyze",
        "0/90",
        "--material",
        str(path),
        "--ply-thickness",
        "1e-3",
        "--json",
    )
    assert out["thickness"] == pytest.approx(2e-3)
    assert out["A"][0][0] == pytest.approx((140e9 + 10e9) / (1 - 0.3**2 * 10 / 140) * 1e-3)
    assert main(["laminate", "analyze", "[0/90]s", "--material", "as4-3501-6"]) == 0
    assert "symmetric: yes" in capsys.readouterr().out


def test_box_json(capsys):
    out = run_json(
        capsys,
        "laminate",
        "box",
        "--width",
        "0.1",
        "--height",
        "0.03",
        "--top",
        "[15]6",
        "--bottom",
        "[15]6",
        "--left",
        "[15/-15]3",
        "--right",
        "[15/-15]3",
        "--material",
        "as4-3501-6",
        "--json",
        "--forces",
        "1000",
        "50",
        "20",
        "10",
    )
    sec = BoxSection(
        0.1,
        0.03,
        Laminate((15.0,) * 6, AS4_3501_6),
        Laminate((15.0,) * 6, AS4_3501_6),
        Laminate((15.0, -15.0) * 3, AS4_3501_6),
        Laminate((15.0, -15.0) * 3, AS4_3501_6),
    )
    k = sec.stiffness
    assert out["EA"] == pytest.approx(k.EA) and out["GJ"] == pytest.approx(k.GJ)
    assert out["EI_flap"] == pytest.approx(k.EI_flap) and out["EI_lag"] == pytest.approx(k.EI_lag)
    np.testing.assert_allclose(out["K"], k.K)
    assert set(out["strength_ratio"]) == {"top", "bottom", "left", "right"}
    assert all(r > 1 for r in out["strength_ratio"].values())


@pytest.mark.parametrize(
    "argv,needle",
    [
        (["laminate", "analyze", "[0/4x]", "--material", "as4-3501-6"], "cannot read ply"),
        (["laminate", "analyze", "[0]", "--material", "unobtainium"], "unknown material"),
        (
            ["laminate", "analyze", "[0]", "--material", "as4-3501-6", "--ply-thickness", "-1"],
            "ply-thickness",
        ),
        (
            [
                "laminate",
                "box",
                "--width",
                "-1",
                "--height",
                "0.03",
                "--top",
                "0",
                "--bottom",
                "0",
                "--left",
                "0",
                "--right",
                "0",
                "--material",
                "as4-3501-6",
            ],
            "width",
        ),
    ],
)
def test_user_errors_exit_2_with_one_line(argv, needle, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert needle in err and err.count("\n") == 1 and "Traceback" not in err


def test_optimize_writes_a_run_directory(tmp_path, capsys):
    cfg = tmp_path / "problem.toml"
    cfg.write_text(EXAMPLE_CONFIG)
    out = tmp_path / "run"
    assert (
        main(
            ["laminate", "optimize", str(cfg), "--out", str(out), "--maxfev", "150", "--seed", "3"]
        )
        == 0
    )
    text = capsys.readouterr().out
    assert "| θ1 | Outer ply, 0 |" in text and "| θ12 | Midplane, -45 |" in text
    data = json.loads((out / "result.json").read_text())
    assert data["anneal"]["nfev"] <= 150
    assert data["optimum"]["objective"] <= data["reference"]["objective"]
    assert len(data["optimum"]["horizontal"]) == 24
    assert (out / "report.html").exists() and (out / "tip_displacements.png").exists()
    assert (out / "table2.md").read_text().count("\n") == 14


def test_optimize_config_errors(tmp_path, capsys):
    cfg = tmp_path / "bad.toml"
    cfg.write_text(EXAMPLE_CONFIG.replace("[loads]", "[loadz]"))
    assert main(["laminate", "optimize", str(cfg), "--out", str(tmp_path / "r")]) == 2
    assert "unknown section" in capsys.readouterr().err
    cfg.write_text(
        EXAMPLE_CONFIG.replace(
            'reference_vertical = "[0_4/+-15_2/+-45_2]s"', 'reference_vertical = "[0/90]s"'
        )
    )
    assert main(["laminate", "optimize", str(cfg), "--out", str(tmp_path / "r")]) == 2
    assert "reference_vertical" in capsys.readouterr().err
    assert main(["laminate", "optimize", str(tmp_path / "missing.toml"), "--out", "x"]) == 2


def test_problem_from_config_matches_the_example():
    import tomllib

    prob = problem_from_config(tomllib.loads(EXAMPLE_CONFIG))
    assert prob.space.same_sign and prob.space.n_pairs == 6
    assert prob.safety_factor == 1.5 and prob.tip_force == (40e3, 150.0, 60.0)
    assert prob.reference[0][0] == (0.0, 0.0) and prob.reference[0][5] == (45.0, -45.0)
