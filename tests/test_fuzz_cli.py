"""The command-line corpus of bad input (issue 14, part 9): one case per class of failure.

Each case runs the real command, ``python -m aerolab`` (`aerolab/__main__.py`, its ``sys.exit``
and the interpreter's exit included), in a process of its own, in a folder of its own holding the
corpus (`tests/fuzz_corpus` and the binary or large files written here), with a per-case timeout,
and checks the outcome:

- ``ERROR``: exit status 2 and exactly one non-empty line on stderr, ``aerolab: error: ...``;
- ``WARN``: a valid input outside the model's range: exit status 0, strict JSON on stdout (no NaN
  or Infinity tokens) and a warning on stderr;
- ``OK``: exit status 0 (strict JSON when ``--json`` is given).

In every case stderr holds no traceback and no Python warning, and the command ends before its
timeout (a hang is a failure). The cases run a few at a time, started together; each test waits
for its own case, so a failure names the case by its id.

Starting Python and importing numpy, scipy, matplotlib and numba costs seconds a process, more
than most cases take. So most cases are forked from a "zygote", a Python process that has
imported aerolab and waits for requests: the child changes to the case's folder, points its
stdin, stdout and stderr at /dev/null and two files, runs ``aerolab.__main__`` as
``python -m aerolab`` would and exits as the interpreter does (atexit handlers, flushing the
streams). Cases marked ``fresh`` (a reader that goes away, import-time behaviour) start a new
interpreter as a user's shell would; `test_imports_are_quiet` checks that importing aerolab
prints nothing, which a forked child could not show.
"""

from __future__ import annotations

import contextlib
import gzip
import json
import os
import re
import resource
import shutil
import signal
import subprocess
import sys
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest
import scipy.io
from conftest import SHARED

pytestmark = pytest.mark.slow

CORPUS = Path(__file__).with_name("fuzz_corpus")
ERROR, WARN, OK = "error", "warn", "ok"
#: What may not appear on stderr, whatever the outcome.
FORBIDDEN = re.compile(r"Traceback|:\d+: \w*Warning:|Exception ignored|^\s+File \"", re.M)
HAS_ROTOR_DATA = (SHARED / "rotor_data").is_dir() or bool(os.environ.get("AEROLAB_ROTOR_DATA"))
HAS_XFOIL = shutil.which("xfoil") is not None


@dataclass(frozen=True)
class Case:
    """One bad invocation: its id, the arguments after ``aerolab``, the outcomes allowed.

    ``stdout_bytes``: read this many bytes of stdout, then close it (a reader that goes away,
    as ``| head -c 10``). ``memory_gib``: address-space limit of the process. ``needs``:
    "rotor_data" or "xfoil", skipped without it. ``not_in_stderr``: words the message may not
    hold (an error that is right for the wrong reason); ``in_stderr``: words it must hold (the
    file and key it names). ``setup``: a command run first in the
    same folder, which must succeed (the journal of another problem).
    """

    id: str
    argv: tuple[str, ...]
    expect: tuple[str, ...] = (ERROR,)
    timeout: float = 60.0
    stdout_bytes: int | None = None
    memory_gib: float | None = None
    needs: str | None = None
    not_in_stderr: tuple[str, ...] = ()
    in_stderr: tuple[str, ...] = ()
    fresh: bool = False
    setup: tuple[str, ...] = ()
    note: str = ""


def case(id: str, *argv: str, **kw) -> Case:
    expect = kw.pop("expect", ERROR)
    return Case(id, tuple(argv), expect=(expect,) if isinstance(expect, str) else expect, **kw)


DESIGN = ("airfoil", "design", "--start", "NACA0012", "--target", "NACA2412", "--alpha", "4")
DESIGN_QUICK = (*DESIGN, "--params", "cst:3", "--maxfev", "10", "--panels", "60")
ANALYZE = ("airfoil", "analyze", "NACA2412", "--panels", "60")
BOX = (
    "laminate", "box", "--width", "0.1", "--height", "0.03", "--top", "[15]6", "--bottom", "[15]6",
    "--left", "[15/-15]3", "--right", "[15/-15]3", "--material", "as4-3501-6",
)  # fmt: skip
LAM = ("laminate", "analyze", "[0/±45/90]s", "--material", "as4-3501-6")
OPT = ("laminate", "optimize", "problem_ok.toml", "--maxfev", "20")
ROTOR = ("rotor", "analyze", "--condition", "hover")
FIT_C160 = ("sysid", "fit", "c160-asymmetric-stall", "--out", "out")
FIT_HFB = ("sysid", "fit", "hfb320-longitudinal", "--out", "out")
DEMO = ("demo", "--n", "2", "--latency", "0", "--no-scipy")

CASES: list[Case] = [
    # --- files that are not UTF-8 -------------------------------------------------------------
    case("utf8-material", "laminate", "analyze", "[0/90]s", "--material", "material_latin1.toml"),
    case("utf8-problem", "laminate", "optimize", "problem_latin1.toml", "--out", "out"),
    case("utf8-rotor", *ROTOR, "--rotor", "rotor_latin1.toml"),
    case("utf8-case", "sysid", "fit", "case_latin1.toml", "--out", "out"),
    case("utf8-csv", *FIT_C160, "--data", "latin1.csv"),
    case("utf8-journal", *DESIGN_QUICK, "--journal", "journal_latin1.journal", "--out", "out"),
    case("utf8-airfoil", "airfoil", "analyze", "airfoil_latin1.dat", "--alpha", "4"),
    # --- malformed journals -------------------------------------------------------------------
    case("journal-header-list", *DESIGN_QUICK, "--journal", "journal_header_list.journal",
         "--out", "out"),
    case("journal-header-number", *DESIGN_QUICK, "--journal", "journal_header_number.journal",
         "--out", "out"),
    case("journal-record-no-x", *DESIGN_QUICK, "--journal", "journal_record_no_x.journal",
         "--out", "out"),
    case("journal-record-x-abc", *DESIGN_QUICK, "--journal", "journal_record_x_abc.journal",
         "--out", "out"),
    case("journal-record-list", *DESIGN_QUICK, "--journal", "journal_record_list.journal",
         "--out", "out"),
    case("journal-directory", *DESIGN_QUICK, "--journal", "a_folder", "--out", "out"),
    case("journal-missing-folder", *DESIGN_QUICK, "--journal", "no/such/run.journal",
         "--out", "out"),
    case("journal-other-problem", *DESIGN_QUICK[:5], "NACA4412", *DESIGN_QUICK[6:], "--journal",
         "run.journal", "--out", "out2", setup=(*DESIGN_QUICK, "--journal", "run.journal",
         "--out", "out1"), note="a NACA 2412 journal resumed for a NACA 4412 target"),
    # --- --out at a file, /dev/null, under a file, "" -----------------------------------------
    case("out-file", *ANALYZE, "--alpha", "4", "--out", "a_file.txt"),
    case("out-dev-null", *ANALYZE, "--alpha", "4", "--out", "/dev/null"),
    case("out-under-file", *ANALYZE, "--alpha", "4", "--out", "a_file.txt/run"),
    case("out-empty", *ANALYZE, "--alpha", "4", "--out", ""),
    case("out-empty-laminate", *OPT, "--out", ""),
    case("out-file-laminate", *OPT, "--out", "a_file.txt"),
    case("out-empty-demo", *DEMO, "--out", ""),
    case("out-under-file-rotor", *ROTOR, "--out", "a_file.txt/run", needs="rotor_data"),
    case("out-folder-sysid-simulate", "sysid", "simulate", "c160-asymmetric-stall",
         "--out", "a_folder"),
    # --- malformed Dask addresses -------------------------------------------------------------
    *(
        case(f"executor-{name}", *DESIGN_QUICK, "--executor", address, "--out", "out")
        for name, address in (
            ("empty-host", "tcp://"),
            ("port-abc", "tcp://localhost:abc"),
            ("open-bracket", "tcp://[::1"),
            ("bogus", "bogus"),
        )
    ),
    case("executor-demo-bogus", *DEMO, "--executor", "tcp://localhost:abc"),
    # --- layups: huge repeat counts, hangs, angles --------------------------------------------
    case("layup-hang", "laminate", "analyze", "[0_1000/45_1000]1000s", "--material",
         "as4-3501-6", "--json", timeout=30),
    case("layup-memory", "laminate", "analyze", "[0_99999999999]", "--material", "as4-3501-6"),
    case("layup-overflow", "laminate", "analyze", "[0]18446744073709551617s", "--material",
         "as4-3501-6"),
    case("layup-angle-400", "laminate", "analyze", "[0/400]s", "--material", "as4-3501-6"),
    case("layup-angle-nan", "laminate", "analyze", "[0/nan]s", "--material", "as4-3501-6"),
    case("layup-empty", "laminate", "analyze", "", "--material", "as4-3501-6"),
    case("box-layup-hang", *BOX[:7], "[15_100000]100000", *BOX[8:], timeout=30),
    # --- --ply-thickness extremes -------------------------------------------------------------
    *(
        case(f"ply-thickness-{value}", *LAM, "--ply-thickness", value)
        for value in ("1e-300", "1e300", "nan", "inf", "0", "-1e-4")
    ),
    # --- the laminate problem file's unchecked types ------------------------------------------
    *(
        case(f"problem-{name}", "laminate", "optimize", f"problem_{name}.toml", "--out", "out",
             "--maxfev", "20", timeout=60)
        for name in (
            "angles_5", "angles_400", "pairs_six", "seed_negative", "seed_float", "maxfev_0",
            "stations_huge", "ply_thickness_true", "width_nan", "tip_force_inf",
            "reference_huge",
        )
    ),  # fmt: skip
    case("laminate-seed-negative", *OPT, "--out", "out", "--seed", "-1"),
    case("laminate-maxfev-0", "laminate", "optimize", "problem_ok.toml", "--out", "out",
         "--maxfev", "0"),
    case("laminate-maxfev-huge", "laminate", "optimize", "problem_ok.toml", "--out", "out",
         "--maxfev", "1000000000000000", timeout=60),
    *(
        case(f"material-{name}", "laminate", "analyze", "[0/90]s", "--material",
             f"material_{name}.toml")
        for name in ("thickness_true", "e1_string", "nan")
    ),
    case("toml-huge-int", "laminate", "analyze", "[0/90]s", "--material",
         "material_huge_int.toml", in_stderr=("material_huge_int.toml", "E1")),
    case("toml-huge-int-study", "rotor", "optimize", "study_huge_int.toml", "--out", "out",
         in_stderr=("study_huge_int.toml", "maxiter")),
    case("toml-deep-nesting", "laminate", "optimize", "deep.toml", "--out", "out"),
    case("toml-deep-nesting-rotor", *ROTOR, "--rotor", "deep.toml"),
    case("material-missing", *LAM[:3], "--material", "missing.toml"),
    case("material-folder", *LAM[:3], "--material", "a_folder"),
    case("material-dev-null", *LAM[:3], "--material", "/dev/null"),
    # --- laminate box: non-finite section forces and sizes ------------------------------------
    case("box-forces-nan", *BOX, "--forces", "nan", "0", "0", "0", "--json"),
    case("box-forces-inf", *BOX, "--forces", "0", "inf", "0", "0", "--json"),
    case("box-width-zero", *BOX[:3], "0", *BOX[4:], "--json"),
    case("box-height-nan", *BOX[:5], "nan", *BOX[6:], "--json"),
    # --- sysid: data files, case files, options -----------------------------------------------
    case("sysid-mat-object-array", *FIT_HFB, "--data", "object_array.mat"),
    case("sysid-mat-cell-varlab", *FIT_HFB, "--data", "cell_varlab.mat"),
    case("sysid-gz", *FIT_HFB, "--data", "hfb320_1_10.asc.gz"),
    case("sysid-c160-data-mat-ignored", *FIT_C160, "--data", "object_array.mat", timeout=90,
         note="the simulated case must not fit its own simulation when given a file"),
    case("sysid-csv-blank-lines", *FIT_C160, "--data", "blank_lines.csv"),
    case("sysid-csv-nan-time", *FIT_C160, "--data", "nan_time.csv"),
    case("sysid-data-missing", *FIT_C160, "--data", "/bad"),
    case("sysid-data-folder", *FIT_C160, "--data", "a_folder"),
    case("sysid-x0-string", "sysid", "fit", "case_x0_a.toml", "--out", "out"),
    case("sysid-mass-heavy", "sysid", "fit", "case_mass_heavy.toml", "--out", "out"),
    case("sysid-mass-nan", "sysid", "fit", "case_mass_nan.toml", "--out", "out"),
    case("sysid-retime-fast", "sysid", "fit", "case_retime_fast.toml", "--out", "out"),
    case("sysid-max-iter-huge", "sysid", "fit", "case_max_iter_huge.toml", "--out", "out"),
    case("sysid-max-iter-0", *FIT_C160, "--max-iter", "0"),
    case("sysid-workers-huge", *FIT_C160, "--workers", "100000"),
    case("sysid-seed-negative", "sysid", "simulate", "c160-asymmetric-stall", "--seed", "-1",
         "--out", "sim.csv"),
    case("sysid-seed-float", "sysid", "simulate", "c160-asymmetric-stall", "--seed", "1.5",
         "--out", "sim.csv"),
    case("sysid-noise-nan", "sysid", "simulate", "c160-asymmetric-stall", "--noise-scale", "nan",
         "--out", "sim.csv"),
    case("sysid-set-nan", "sysid", "simulate", "c160-asymmetric-stall", "--set", "CL0=nan",
         "--out", "sim.csv"),
    case("sysid-set-unknown", "sysid", "simulate", "c160-asymmetric-stall", "--set", "nope=1",
         "--out", "sim.csv"),
    case("sysid-study-data-bad", "sysid", "study", "--data", "/bad", "--out", "out",
         timeout=45, note="must fail before the C-160 part runs"),
    case("sysid-unknown-case", "sysid", "fit", "no-such-case", "--out", "out"),
    # --- demo: workers, sizes -----------------------------------------------------------------
    case("demo-workers-negative", *DEMO, "--workers", "-1"),
    case("demo-workers-zero", *DEMO, "--workers", "0"),
    case("demo-workers-huge", *DEMO, "--workers", "100000"),
    case("demo-n-huge", "demo", "--n", "100000", "--latency", "0", timeout=30),
    case("demo-n-zero", "demo", "--n", "0"),
    case("demo-latency-nan", "demo", "--n", "2", "--latency", "nan"),
    case("demo-latency-huge", "demo", "--n", "2", "--latency", "1e308", timeout=30),
    # --- airfoil: degenerate contours, extremes, the wrong kind of file -----------------------
    case("airfoil-zero-thickness-cambered", "airfoil", "analyze", "zero_thickness_cambered.dat",
         "--alpha", "4", "--json"),
    case("airfoil-flat-panel", "airfoil", "analyze", "flat_zero_thickness.dat", "--alpha", "4",
         "--json"),
    case("airfoil-flat-xfoil", "airfoil", "analyze", "flat_zero_thickness.dat", "--alpha", "4",
         "--re", "1e6", "--json", needs="xfoil"),
    case("airfoil-zero-thickness-xfoil", "airfoil", "analyze", "zero_thickness_cambered.dat",
         "--alpha", "4", "--re", "1e6", "--json", needs="xfoil"),
    case("airfoil-alpha-1e308", *ANALYZE, "--alpha", "1e308"),
    case("airfoil-alpha-nan", *ANALYZE, "--alpha", "nan"),
    case("airfoil-alpha-inf", *ANALYZE, "--alpha", "inf"),
    case("airfoil-panels-huge", "airfoil", "analyze", "NACA2412", "--alpha", "4", "--panels",
         "100000"),
    case("airfoil-mach-nan", *ANALYZE, "--alpha", "4", "--mach", "nan"),
    case("airfoil-re-negative", *ANALYZE, "--alpha", "4", "--re", "-1e6", needs="xfoil"),
    case("airfoil-not-a-naca", "airfoil", "analyze", "NACA241234", "--alpha", "4"),
    case("airfoil-big-contour", "airfoil", "analyze", "contour_10001.dat", "--alpha", "4",
         "--json", expect=(ERROR, OK), memory_gib=2.5, not_in_stderr=("memory",),
         note="the self-intersection test must not be O(n^2) in memory"),
    case("design-coordinates-as-cp", *DESIGN_QUICK[:5], "naca2412_coordinates.dat",
         *DESIGN_QUICK[6:], "--out", "out"),
    case("design-workers-huge", *DESIGN_QUICK, "--workers", "100000", "--out", "out"),
    case("design-workers-negative", *DESIGN_QUICK, "--workers", "-1", "--out", "out"),
    case("design-maxfev-0", *DESIGN_QUICK, "--maxfev", "0", "--out", "out"),
    case("design-params-huge", *DESIGN[:8], "--params", "cst:100000", "--out", "out"),
    case("design-alpha-nan", *DESIGN[:7], "nan", "--out", "out"),
    case("design-rms-goal-nan", *DESIGN_QUICK, "--rms-goal", "nan", "--out", "out"),
    case("design-alpha-1000", *DESIGN, *(str(a) for a in range(1, 1000)), "--out", "out"),
    case("design-cl-min-inf", *DESIGN_QUICK, "--cl-min", "inf", "--out", "out"),
    case("design-cm-max-nan", *DESIGN_QUICK, "--cm-max", "nan", "--out", "out"),
    case("design-te-gap-negative", *DESIGN_QUICK, "--te-gap", "-0.01", "--out", "out"),
    case("design-weights-negative", *DESIGN_QUICK, "--weights", "-1", "--out", "out"),
    case("design-weights-zero", *DESIGN_QUICK, "--weights", "0", "--out", "out"),
    case("design-thickness-bound-1e308", *DESIGN_QUICK, "--max-max-thickness", "1e308",
         "--out", "out"),
    case("design-re-nan", *DESIGN_QUICK, "--re", "nan", "--out", "out", in_stderr=("--re",)),
    case("design-re-with-panel-solver", *DESIGN_QUICK, "--re", "1e6", "--solver", "panel",
         "--out", "out", in_stderr=("--re",)),
    case("design-timeout-inf", *DESIGN_QUICK, "--re", "1e6", "--timeout", "inf", "--out", "out",
         in_stderr=("--timeout",)),
    case("design-ncrit-huge", *DESIGN_QUICK, "--re", "1e6", "--ncrit", "1e9", "--out", "out",
         in_stderr=("--ncrit",)),
    case("study-workers-huge", "airfoil", "study", "--workers", "100000", "--out", "out"),
    # --- rotor --------------------------------------------------------------------------------
    case("rotor-elements-huge", *ROTOR, "--elements", "100000", "--json", timeout=30,
         needs="rotor_data"),
    case("rotor-elements-zero", *ROTOR, "--elements", "0", needs="rotor_data"),
    case("rotor-collective-nan", *ROTOR, "--collective", "nan", needs="rotor_data"),
    case("rotor-collective-1e308", *ROTOR, "--collective", "1e308", needs="rotor_data"),
    case("rotor-n-blades-2.5", *ROTOR, "--rotor", "rotor_n_blades_2.5.toml"),
    case("rotor-radius-nan", *ROTOR, "--rotor", "rotor_radius_nan.toml"),
    case("rotor-file-elements-huge", *ROTOR, "--rotor", "rotor_elements_huge.toml", timeout=30),
    case("rotor-file-missing", *ROTOR, "--rotor", "missing.toml"),
    case("rotor-study-elements-huge", "rotor", "optimize", "study_elements_huge.toml",
         "--out", "out", timeout=30),
    case("rotor-study-maxfev-bool", "rotor", "optimize", "study_maxfev_bool.toml", "--out", "out"),
    case("rotor-study-seed-float", "rotor", "optimize", "study_seed_float.toml", "--out", "out"),
    case("rotor-optimize-workers-negative", "rotor", "optimize", "--quick", "--workers", "-1",
         "--out", "out"),
    case("rotor-optimize-executor-bogus", "rotor", "optimize", "--quick", "--executor",
         "tcp://[::1", "--out", "out"),
    # --- valid input outside the model's range: a result, flagged -----------------------------
    case("airfoil-alpha-90", *ANALYZE, "--alpha", "90", "--json", expect=WARN),
    case("airfoil-alpha-minus-90", *ANALYZE, "--alpha", "-90", "--json", expect=WARN),
    case("airfoil-alpha-180", *ANALYZE, "--alpha", "180", "--json", expect=WARN),
    case("rotor-collective-90", *ROTOR, "--collective", "90", "--json", expect=WARN,
         needs="rotor_data"),
    case("rotor-collective-minus-90", *ROTOR, "--collective", "-90", "--json", expect=WARN,
         needs="rotor_data"),
    # --- valid runs: the corpus's controls (strict JSON on stdout and in result.json) ---------
    case("valid-airfoil-analyze", *ANALYZE, "--alpha", "0", "4", "--json", "--out", "out",
         expect=OK),
    case("valid-laminate-analyze", *LAM, "--json", expect=OK),
    case("valid-laminate-box", *BOX, "--forces", "1000", "10", "10", "1", "--json", expect=OK),
    case("valid-laminate-optimize", *OPT, "--out", "out", "--json", expect=OK),
    case("valid-rotor-file", *ROTOR, "--rotor", "rotor_ok.toml", "--json", "--out", "out",
         expect=OK),
    # --- a reader that goes away: --json | head -c 10 -----------------------------------------
    case("broken-pipe-airfoil", *ANALYZE, "--alpha", "0", "4", "8", "--json", stdout_bytes=10,
         expect=OK, fresh=True),
    case("broken-pipe-laminate", *LAM, "--json", stdout_bytes=10, expect=OK, fresh=True),
    case("broken-pipe-demo", *DEMO, "--json", stdout_bytes=10, expect=OK, fresh=True),
    # --- a few of the above in a fresh interpreter, as a shell starts them --------------------
    case("fresh-utf8-material", "laminate", "analyze", "[0/90]s", "--material",
         "material_latin1.toml", fresh=True),
    case("fresh-layup-hang", "laminate", "analyze", "[0_1000/45_1000]1000s", "--material",
         "as4-3501-6", timeout=30, fresh=True),
    case("fresh-demo-workers-negative", *DEMO, "--workers", "-1", fresh=True),
    case("fresh-airfoil-alpha-90", *ANALYZE, "--alpha", "90", "--json", expect=WARN, fresh=True),
]  # fmt: skip


def write_generated(folder: Path) -> None:
    """The corpus files that are binary or large, written into ``folder``."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "a_folder").mkdir()
    (folder / "a_file.txt").write_text("not a folder\n")
    # a .mat whose data array is an object array (cells), and SIDPAC-like labels in cells
    cells = np.empty((20, 3), dtype=object)
    cells[:] = "x"
    scipy.io.savemat(folder / "object_array.mat", {"data": cells})
    varlab = np.empty(2, dtype=object)
    varlab[:] = [np.array([1.0, 2.0]), "alpha (deg)"]
    fdata = np.column_stack([np.arange(20) * 0.1, np.zeros(20)])
    scipy.io.savemat(folder / "cell_varlab.mat", {"fdata": fdata, "varlab": varlab})
    # a TOML file nested deeper than a recursive parser goes
    (folder / "deep.toml").write_text("a = " + "[" * 5000 + "]" * 5000 + "\n")
    # a gzip file cut short: zlib fails half-way through
    body = "".join(
        f"{0.1 * i:.1f} " + " ".join("0.0" for _ in range(19)) + "\n" for i in range(500)
    )
    (folder / "hfb320_1_10.asc.gz").write_bytes(gzip.compress(body.encode())[:-200])
    # a 10,001-point contour: a NACA 0012 with its points packed densely
    n = 5000
    x = 0.5 * (1 - np.cos(np.linspace(0, np.pi, n + 1)))
    t = 5 * 0.12 * (0.2969 * np.sqrt(x) - 0.126 * x - 0.3516 * x**2 + 0.2843 * x**3 - 0.1036 * x**4)
    lines = ["dense NACA 0012"]
    lines += [f"{u:.10f} {v:.10f}" for u, v in zip(x[::-1], t[::-1], strict=True)]
    lines += [f"{u:.10f} {-v:.10f}" for u, v in zip(x[1:], t[1:], strict=True)]
    (folder / "contour_10001.dat").write_text("\n".join(lines) + "\n")


@dataclass
class Outcome:
    returncode: int | None
    stdout: str
    stderr: str
    timed_out: bool
    argv: list[str] = field(default_factory=list)
    result_json: dict[str, str] = field(default_factory=dict)

    def describe(self) -> str:
        status = "timed out" if self.timed_out else f"exit {self.returncode}"
        return f"aerolab {' '.join(map(repr, self.argv))}: {status}\nstderr:\n{self.stderr[-3000:]}"


def _environment() -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYTHONWARNINGS")}
    env.update(OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", AEROLAB_NUM_THREADS="1")
    env.update(MPLBACKEND="Agg", PYTHONPATH=os.pathsep.join(sys.path))
    env.pop("DISPLAY", None)
    return env


def _limit(memory_gib: float | None) -> None:
    if memory_gib is not None:
        size = int(memory_gib * 2**30)
        resource.setrlimit(resource.RLIMIT_AS, (size, size))


def run_fresh(c: Case, folder: Path) -> Outcome:
    """Run one case in a new interpreter in ``folder`` and return what it did."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "aerolab", *c.argv],
        cwd=folder,
        env=_environment(),
        stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        start_new_session=True,
        preexec_fn=None if c.memory_gib is None else (lambda: _limit(c.memory_gib)),
    )
    timed_out = False
    try:
        if c.stdout_bytes is not None:
            out = proc.stdout.read(c.stdout_bytes)  # type: ignore[union-attr]
            proc.stdout.close()  # type: ignore[union-attr]
            proc.stdout = None  # the reader is gone, as `| head -c N`
            err = proc.communicate(timeout=c.timeout)[1]
        else:
            out, err = proc.communicate(timeout=c.timeout)
    except subprocess.TimeoutExpired:
        timed_out = True
        os.killpg(proc.pid, signal.SIGKILL)
        out, err = proc.communicate()
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    return Outcome(
        proc.returncode,
        (out or b"").decode("utf-8", "replace"),
        (err or b"").decode("utf-8", "replace"),
        timed_out,
        list(c.argv),
    )


# -- the zygote ---------------------------------------------------------------------------------

#: What the zygote imports before it forks: everything a subcommand may import.
PRELOAD = (
    "aerolab.cli",
    "aerolab.studies.airfoil_analysis",
    "aerolab.studies.airfoil_design",
    "aerolab.studies.box_stacking",
    "aerolab.studies.engine_demo",
    "aerolab.studies.flight_case",
    "aerolab.studies.proprotor",
    "aerolab.studies.rotor_analysis",
    "aerolab.studies.stall_identification",
    "matplotlib.backends.backend_agg",
)


def _child(request: dict) -> None:
    """In the forked child: run ``python -m aerolab ARGV`` as the interpreter would, then exit."""
    import atexit
    import runpy
    import traceback

    code = 1
    try:
        os.setsid()
        os.chdir(request["cwd"])
        for fd, path, flags in (
            (0, os.devnull, os.O_RDONLY),
            (1, request["stdout"], os.O_WRONLY | os.O_CREAT | os.O_TRUNC),
            (2, request["stderr"], os.O_WRONLY | os.O_CREAT | os.O_TRUNC),
        ):
            opened = os.open(path, flags, 0o644)
            os.dup2(opened, fd)
            os.close(opened)
        _limit(request.get("memory_gib"))
        sys.argv = ["aerolab", *request["argv"]]
        try:
            runpy.run_module("aerolab", run_name="__main__", alter_sys=True)
            code = 0
        except SystemExit as exc:
            if exc.code is None or isinstance(exc.code, int):
                code = exc.code or 0
            else:
                print(exc.code, file=sys.stderr)
                code = 1
        except BaseException:
            traceback.print_exc()
            code = 1
        try:
            atexit._run_exitfuncs()
        except BaseException:
            traceback.print_exc()
        for stream in (sys.stdout, sys.stderr):
            try:
                stream.flush()
            except BrokenPipeError:
                code = 120
    finally:
        os._exit(code)


def zygote_main() -> None:
    """Import aerolab, then serve requests (one JSON line each on stdin, one reply on stdout):
    fork a child per request, wait for it (killing its process group at the timeout)."""
    import importlib
    import time

    for name in PRELOAD:
        importlib.import_module(name)
    sys.stdout.write("ready\n")
    sys.stdout.flush()
    for line in sys.stdin:
        request = json.loads(line)
        sys.stdout.flush()
        sys.stderr.flush()
        pid = os.fork()
        if pid == 0:
            _child(request)
        deadline = time.monotonic() + request["timeout"]
        timed_out = False
        while True:
            done, status = os.waitpid(pid, os.WNOHANG)
            if done:
                break
            if time.monotonic() > deadline:
                timed_out = True
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(pid, signal.SIGKILL)
                _, status = os.waitpid(pid, 0)
                break
            time.sleep(0.02)
        with contextlib.suppress(ProcessLookupError):
            os.killpg(pid, signal.SIGKILL)  # what the case left running in its group
        reply = {"returncode": os.waitstatus_to_exitcode(status), "timed_out": timed_out}
        sys.stdout.write(json.dumps(reply) + "\n")
        sys.stdout.flush()


class Zygote:
    """A zygote process and the pipe to it; `run` is one case at a time."""

    def __init__(self, log: Path) -> None:
        self.log = log
        self.proc = subprocess.Popen(
            [sys.executable, "-c", "import test_fuzz_cli; test_fuzz_cli.zygote_main()"],
            cwd=Path(__file__).parent,
            env=_environment(),
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=log.open("wb"),
            text=True,
        )
        ready = self.proc.stdout.readline()  # type: ignore[union-attr]
        if ready.strip() != "ready":
            raise RuntimeError(f"the zygote did not start:\n{log.read_text()}")

    def run(self, c: Case, folder: Path) -> Outcome:
        out, err = folder.with_suffix(".stdout"), folder.with_suffix(".stderr")
        request = {
            "argv": list(c.argv),
            "cwd": str(folder),
            "stdout": str(out),
            "stderr": str(err),
            "timeout": c.timeout,
            "memory_gib": c.memory_gib,
        }
        self.proc.stdin.write(json.dumps(request) + "\n")  # type: ignore[union-attr]
        self.proc.stdin.flush()  # type: ignore[union-attr]
        line = self.proc.stdout.readline()  # type: ignore[union-attr]
        if not line:
            raise RuntimeError(f"the zygote died:\n{self.log.read_text()[-3000:]}")
        reply = json.loads(line)
        return Outcome(
            reply["returncode"],
            out.read_text(errors="replace"),
            err.read_text(errors="replace"),
            reply["timed_out"],
            list(c.argv),
        )

    def close(self) -> None:
        self.proc.stdin.close()  # type: ignore[union-attr]
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()


def _refuse_constant(token: str) -> float:
    raise ValueError(f"non-finite token {token} in JSON output")


def strict_json(text: str) -> object:
    """``text`` parsed as strict JSON (NaN and Infinity refused)."""
    return json.loads(text, parse_constant=_refuse_constant)


SLOTS = max(2, min(4, (os.cpu_count() or 2) + 1))


@pytest.fixture(scope="module")
def corpus(tmp_path_factory) -> Path:
    """A folder with the generated corpus files, copied beside `tests/fuzz_corpus` per case."""
    root = tmp_path_factory.mktemp("fuzz-cli")
    write_generated(root / "generated")
    return root


@pytest.fixture(scope="module")
def zygote_log(corpus) -> Path:
    return corpus / "zygote-0.log"


@pytest.fixture(scope="module")
def corpus_runs(corpus, request) -> dict[str, Future]:
    """Start every selected case at once, `SLOTS` at a time in the background (zygote cases on
    one zygote per slot); each test waits for its own."""
    import queue

    selected = {
        item.callspec.params["c"].id
        for item in request.session.items
        if hasattr(item, "callspec") and isinstance(item.callspec.params.get("c"), Case)
    }

    zygotes: queue.Queue[Zygote] = queue.Queue()
    with ThreadPoolExecutor(SLOTS) as starter:
        for z in starter.map(Zygote, [corpus / f"zygote-{i}.log" for i in range(SLOTS)]):
            zygotes.put(z)

    def launch(c: Case, folder: Path) -> Outcome:
        if c.fresh:
            return run_fresh(c, folder)
        z = zygotes.get()
        try:
            return z.run(c, folder)
        finally:
            zygotes.put(z)

    def run(c: Case, folder: Path) -> Outcome:
        if c.setup:
            first = launch(Case(f"{c.id}-setup", c.setup, timeout=c.timeout), folder)
            if first.returncode != 0 or first.timed_out:
                first.stderr = (
                    f"(the setup command failed: exit {first.returncode})\n{first.stderr}"
                )
                first.returncode = None  # fails every expectation
                return first
        outcome = launch(c, folder)
        outcome.result_json = {
            str(p.relative_to(folder)): p.read_text(errors="replace")
            for p in folder.glob("*/result.json")
        }
        return outcome

    pool = ThreadPoolExecutor(max_workers=SLOTS)
    futures: dict[str, Future] = {}
    for c in sorted(CASES, key=lambda c: c.fresh):
        if c.id not in selected:
            continue
        if (c.needs == "rotor_data" and not HAS_ROTOR_DATA) or (
            c.needs == "xfoil" and not HAS_XFOIL
        ):
            continue
        folder = corpus / c.id
        shutil.copytree(CORPUS, folder)
        shutil.copytree(corpus / "generated", folder, dirs_exist_ok=True)
        futures[c.id] = pool.submit(run, c, folder)
    yield futures
    for f in futures.values():
        f.cancel()
    pool.shutdown(wait=True)
    while not zygotes.empty():
        zygotes.get().close()


def check(c: Case, r: Outcome) -> None:
    """Assert that ``r`` is one of the outcomes ``c`` allows."""
    info = r.describe()
    assert not r.timed_out, f"hang: {info}"
    assert not FORBIDDEN.search(r.stderr), f"traceback or Python warning on stderr: {info}"
    for word in c.not_in_stderr:
        assert word not in r.stderr.lower(), f"{word!r} in the message: {info}"
    for word in c.in_stderr:
        assert word in r.stderr, f"the message does not name {word!r}: {info}"
    lines = [line for line in r.stderr.splitlines() if line.strip()]
    failures = []
    for expect in c.expect:
        if expect == ERROR:
            if r.returncode != 2:
                failures.append(f"expected exit 2, got {r.returncode}")
            elif len(lines) != 1 or not lines[0].startswith("aerolab: error: "):
                failures.append(f"expected one line 'aerolab: error: ...', got {len(lines)}")
            else:
                return
        elif expect in (WARN, OK):
            if r.returncode != 0 and not (c.stdout_bytes is not None and r.returncode == 141):
                failures.append(f"expected exit 0, got {r.returncode}")
                continue
            if expect == WARN and not lines:
                failures.append("expected a warning on stderr, got none")
                continue
            try:
                if "--json" in c.argv and c.stdout_bytes is None:
                    strict_json(r.stdout)
                for text in r.result_json.values():
                    strict_json(text)
            except ValueError as exc:
                failures.append(f"stdout or a result.json is not strict JSON ({exc})")
                continue
            return
    pytest.fail(f"{'; '.join(failures)}\n{info}")


@pytest.mark.parametrize("c", CASES, ids=[c.id for c in CASES])
def test_cli_case(c: Case, corpus_runs):
    if c.id not in corpus_runs:
        pytest.skip(f"needs {c.needs}")
    check(c, corpus_runs[c.id].result())


def test_imports_are_quiet(corpus_runs, zygote_log):
    """Importing aerolab (and starting the zygote) printed nothing: no warning at import time."""
    assert zygote_log.read_text() == ""


def test_case_ids_are_unique():
    ids = [c.id for c in CASES]
    assert len(ids) == len(set(ids))
