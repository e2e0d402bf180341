"""The real XFOIL (Drela) as a subprocess: viscous or inviscid analysis, one or many angles.

Every run gets its own temporary directory; XFOIL reads a command script on stdin (no shell), with
graphics off and a timeout. Debian's build traps floating-point exceptions and dies on its first
solve, so it runs with ``LD_PRELOAD`` of a tiny library that makes ``_gfortran_set_fpe`` a no-op:
``install.sh`` builds it as ``.venv/lib/aerolab-xfoil-nofpe.so``; otherwise it is built with gcc
on first use into the user's cache directory.

A point XFOIL does not converge comes back with ``converged=False`` and NaN coefficients, and its
result with ``status`` `Status.NOT_CONVERGED`; XFOIL's own words on it (``VISCAL:  Convergence
failed``, the boundary-layer march's ``MRCHDU`` lines ...) are kept per point in ``reasons``.
A polar line whose CL or CM is not a finite number (XFOIL prints NaN on a degenerate contour) is
not a converged point.

Progress is watched point by point: after each angle the command script holds a marker (an
unknown command, which XFOIL answers with a line of its own), so the output splits into one piece
per point and the points finished before a kill are known. With ``point_timeout`` a point that
runs longer than that is killed (the whole process group), flagged ``converged=False`` with the
reason "timed out after X s", and the points after it run on in a fresh process: one hung point
loses only itself. Without it the process as a whole has ``timeout`` seconds; a timed-out or
crashed process then flags the points it had not finished (``status`` `Status.FAILED`).

Only a missing executable raises (`XfoilNotFound`), and inputs out of range
(`InputError`: see `MAX_NODES`, `RE_RANGE`, `NCRIT_MAX`).
"""

from __future__ import annotations

import dataclasses
import hashlib
import os
import re as regex
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from aerolab.airfoil.geometry import Airfoil
from aerolab.airfoil.naca import parse
from aerolab.errors import EvaluationError, InputError
from aerolab.optimize import executors
from aerolab.optimize.executors import ExecutorLike
from aerolab.results import Result, Status
from aerolab.serialize import to_jsonable

#: Most contour nodes XFOIL holds (Debian's 6.99 build: its paneling stops at 364 nodes, and it
#: fails on a loaded contour of more than 365).
MAX_NODES = 364
#: Reynolds numbers XFOIL is run at: below 1e3 the boundary layer is no thin layer (Prandtl's
#: approximation needs Re >> 1); above 1e9 (a ship's keel reaches 1e8) its turbulence closure
#: has no calibration.
RE_RANGE = (1e3, 1e9)
#: Largest e^N amplification factor: 9 is a standard wind tunnel, 11-14 a quiet sailplane's
#: flight; the e^N method has no data beyond about 14, and past 20 no transition ever occurs.
NCRIT_MAX = 20.0
NOFPE_NAME = "aerolab-xfoil-nofpe.so"
NOFPE_SOURCE = """/* aerolab: Debian's XFOIL calls _gfortran_set_fpe at start-up and then traps
   the first floating-point exception of a solve; this no-op replaces it through LD_PRELOAD. */
void _gfortran_set_fpe(int flags) { (void)flags; }
"""


class XfoilNotFound(EvaluationError):
    """The xfoil executable (or the compiler for its no-op FPE library) is missing."""


def executable() -> str | None:
    """Path of the xfoil executable: ``$AEROLAB_XFOIL`` or ``xfoil`` on PATH; None if absent."""
    env = os.environ.get("AEROLAB_XFOIL")
    if env:
        return env if Path(env).exists() else None
    return shutil.which("xfoil")


def _require_executable() -> str:
    """The XFOIL executable; `XfoilNotFound` when there is none."""
    exe = executable()
    if exe is None:
        raise XfoilNotFound("xfoil is not installed (Debian package 'xfoil'; see install.sh)")
    return exe


def _run(
    exe: str, lib: Path, cmds: list[str], work: Path, timeout: float
) -> subprocess.CompletedProcess:
    """Run XFOIL on the command script ``cmds`` in the folder ``work``: no graphics (no
    ``DISPLAY``), its floating-point trap disabled by ``LD_PRELOAD`` of ``lib``. Raises
    `subprocess.TimeoutExpired` after ``timeout`` seconds."""
    env = dict(os.environ)
    env["LD_PRELOAD"] = " ".join(v for v in (str(lib), env.get("LD_PRELOAD", "")) if v)
    env.pop("DISPLAY", None)
    return subprocess.run(
        [exe],
        input="\n".join(cmds) + "\n",
        cwd=work,
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def available() -> bool:
    """Whether XFOIL can be run (the executable exists)."""
    return executable() is not None


def _cache_dir() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "aerolab"


def nofpe_library() -> Path:
    """The LD_PRELOAD library that disables XFOIL's floating-point trap, building it if needed.

    Looks at ``$AEROLAB_XFOIL_NOFPE``, then ``<sys.prefix>/lib/aerolab-xfoil-nofpe.so`` (built by
    ``install.sh``), then the cache directory; builds into the cache with gcc when none exists.
    """
    env = os.environ.get("AEROLAB_XFOIL_NOFPE")
    if env:
        if not Path(env).is_file():
            raise XfoilNotFound(f"AEROLAB_XFOIL_NOFPE={env} does not exist")
        return Path(env)
    installed = Path(sys.prefix) / "lib" / NOFPE_NAME
    if installed.is_file():
        return installed
    digest = hashlib.sha1(NOFPE_SOURCE.encode()).hexdigest()[:10]
    cached = _cache_dir() / f"xfoil-nofpe-{digest}.so"
    if cached.is_file():
        return cached
    cc = shutil.which("gcc") or shutil.which("cc")
    if cc is None:
        raise XfoilNotFound(
            "cannot build the XFOIL no-op FPE library: no gcc; run ./install.sh or set "
            "AEROLAB_XFOIL_NOFPE"
        )
    cached.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="aerolab-nofpe-") as tmp:
        src = Path(tmp) / "nofpe.c"
        src.write_text(NOFPE_SOURCE)
        out = Path(tmp) / "nofpe.so"
        proc = subprocess.run(
            [cc, "-shared", "-fPIC", "-O2", "-o", str(out), str(src)],
            capture_output=True,
            text=True,
            timeout=120,
        )
        if proc.returncode != 0:
            raise XfoilNotFound(
                f"building the XFOIL no-op FPE library failed: {proc.stderr.strip()}"
            )
        tmp_target = cached.with_suffix(f".{os.getpid()}.tmp")
        shutil.copy(out, tmp_target)
        os.replace(tmp_target, cached)
    return cached


@dataclass(frozen=True, eq=False)
class XfoilResult(Result):
    """XFOIL's answer for one airfoil at one or more angles.

    Attributes
    ----------
    name : str
    alpha_deg : ndarray (m,)
        The angles asked for.
    cl, cd, cdp, cm : ndarray (m,)
        Coefficients (cd, cdp NaN for inviscid runs); NaN where a point did not converge.
    xtr_top, xtr_bottom : ndarray (m,)
        Transition locations (x/c), NaN when inviscid or not converged.
    converged : ndarray of bool (m,)
    re : float or None
        Reynolds number (None: inviscid).
    mach, ncrit : float
    x : ndarray (N,) or None
        XFOIL's node x coordinates (of the Cp distributions).
    cp : tuple of ndarray or None
        Cp at the nodes for each angle (None entries where not converged); None unless asked.
    message : str
        What happened: every point converged, how many did not, or why points are missing
        (timeout, crash).
    reasons : tuple of str
        Per point: "converged", or why not, in XFOIL's words where it gave any (e.g.
        "VISCAL:  Convergence failed"), "timed out after X s", or the crash.
    status : Status
        `Status.SUCCESS` when every point converged, `Status.NOT_CONVERGED` when some did not,
        `Status.FAILED` when the process crashed or timed out first.
    """

    name: str
    alpha_deg: np.ndarray
    cl: np.ndarray
    cd: np.ndarray
    cdp: np.ndarray
    cm: np.ndarray
    xtr_top: np.ndarray
    xtr_bottom: np.ndarray
    converged: np.ndarray
    re: float | None
    mach: float
    ncrit: float
    x: np.ndarray | None = None
    y: np.ndarray | None = None
    cp: tuple[np.ndarray | None, ...] | None = None
    message: str = ""
    status: Status = Status.SUCCESS
    reasons: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "status", Status(self.status))

    @property
    def success(self) -> bool:
        """Whether every point converged."""
        return self.status == Status.SUCCESS

    @property
    def all_converged(self) -> bool:
        return bool(np.all(self.converged))

    def to_dict(self) -> dict[str, Any]:
        """Plain values for JSON (NaN as null; ``cd`` and ``cdp`` null for an inviscid run), with
        the contract's ``success`` and ``status``."""
        return to_jsonable(
            {
                "name": self.name,
                "solver": "xfoil",
                "alpha_deg": np.asarray(self.alpha_deg, dtype=float),
                "re": self.re,
                "mach": self.mach,
                "ncrit": self.ncrit,
                "cl": np.asarray(self.cl, dtype=float),
                "cd": np.asarray(self.cd, dtype=float) if self.re else None,
                "cdp": np.asarray(self.cdp, dtype=float) if self.re else None,
                "cm": np.asarray(self.cm, dtype=float),
                "xtr_top": np.asarray(self.xtr_top, dtype=float),
                "xtr_bottom": np.asarray(self.xtr_bottom, dtype=float),
                "converged": np.asarray(self.converged, dtype=bool),
                "x": self.x,
                "cp": self.cp,
                "message": self.message,
                "reasons": list(self.reasons),
                "success": self.success,
                "status": self.status,
            }
        )


def _write_airfoil(airfoil: Airfoil, path: Path) -> None:
    name = " ".join(airfoil.name.split()) or "airfoil"
    lines = [name[:60]] + [
        f"{x: .10f} {y: .10f}" for x, y in zip(airfoil.x, airfoil.y, strict=True)
    ]
    path.write_text("\n".join(lines) + "\n")


def _read_polar(path: Path) -> np.ndarray:
    """Rows of alpha CL CD CDp CM Top_Xtr Bot_Xtr from an XFOIL polar file."""
    rows = []
    if not path.exists():
        return np.zeros((0, 7))
    started = False
    for line in path.read_text(errors="replace").splitlines():
        if line.strip().startswith("------"):
            started = True
            continue
        if not started:
            continue
        parts = line.split()
        try:
            rows.append([float(v) for v in parts[:7]])
        except ValueError:
            continue
    return np.array(rows).reshape(-1, 7)


def _read_rows(path: Path) -> list[list[float]]:
    """Rows of numbers of an XFOIL output file (other lines skipped); [] if it is missing."""
    if not path.exists():
        return []
    data = []
    for line in path.read_text(errors="replace").splitlines():
        parts = line.split()
        if not parts or parts[0].startswith("#"):
            continue
        try:
            data.append([float(v) for v in parts])
        except ValueError:
            continue
    return data


def _read_cp(path: Path) -> tuple[np.ndarray, np.ndarray] | None:
    data = [row for row in _read_rows(path) if len(row) >= 2]
    if not data:
        return None
    arr = np.array([row[:3] if len(row) >= 3 else row[:2] for row in data])
    x = arr[:, 0]
    cp = arr[:, -1]
    return x, cp


def _read_nodes(path: Path) -> tuple[np.ndarray, np.ndarray] | tuple[None, None]:
    """The x, y nodes of a PSAV file; (None, None) when it is missing or holds none."""
    rows = [row[:2] for row in _read_rows(path) if len(row) >= 2]
    if not rows:
        return None, None
    pts = np.array(rows)
    return pts[:, 0], pts[:, 1]


def _check_inputs(
    alpha: np.ndarray, re: float | None, mach: float, ncrit: float, xtr, n_panels: int
) -> None:
    if alpha.size == 0 or not np.all(np.isfinite(alpha)):
        raise InputError("XFOIL: angles of attack must be finite and at least one")
    if re is not None and not (np.isfinite(re) and RE_RANGE[0] <= re <= RE_RANGE[1]):
        raise InputError(
            f"XFOIL: Reynolds number must be from {RE_RANGE[0]:g} to {RE_RANGE[1]:g}, got {re}"
        )
    if not 0 <= mach < 1:
        raise InputError(f"XFOIL: Mach number must be in [0, 1), got {mach}")
    if not 0 < ncrit <= NCRIT_MAX:
        raise InputError(f"XFOIL: Ncrit must be in (0, {NCRIT_MAX:g}], got {ncrit}")
    if not all(0 <= v <= 1 for v in xtr):
        raise InputError(f"XFOIL: forced transition x/c must be in [0, 1], got {xtr}")
    if not 0 <= n_panels <= MAX_NODES:
        raise InputError(f"XFOIL: at most {MAX_NODES} nodes (n_panels), got {n_panels}")


#: The marker after every point of a command script: no XFOIL command, so XFOIL answers it with
#: "ZZPT command not recognized", a line that closes the point's piece of output.
MARKER = "ZZPT"
MARKER_REPLY = "ZZPT command not recognized"
#: Seconds the first point of a process gets on top of ``point_timeout`` (start-up, loading and
#: paneling: milliseconds alone, seconds on a loaded machine).
STARTUP_S = 5.0
#: Seconds for a whole process when no ``point_timeout`` is given (`run_many`'s default).
DEFAULT_TIMEOUT = 60.0
#: XFOIL's lines that say why a point did not converge (kept in ``reasons``): those with such
#: words ("VISCAL:  Convergence failed", "MRCHDU: Convergence failed at ...") or a WARNING,
#: from the routine's name on.
_TAGGED = regex.compile(r"\b[A-Z][A-Z0-9]{2,}:\s")
_WORDS = regex.compile(r"converge|fail|invalid|too large|singular|halted", regex.IGNORECASE)
#: Most kinds of message a reason names (the rest are counted).
MAX_KINDS = 4


@dataclass
class _Watched:
    """One watched XFOIL process: its output split at the markers and how it ended."""

    pieces: list[str]  # the output of each finished point, in order
    tail: str  # output after the last marker (the point running when it ended)
    returncode: int | None  # None: killed
    killed: str  # "" (ended by itself), "point" or "total"


def _watch(
    exe: str,
    lib: Path,
    cmds: list[str],
    work: Path,
    total: float | None,
    point: float | None,
) -> _Watched:
    """Run XFOIL on ``cmds`` in ``work`` (as `_run`), reading its output as it comes.

    The process group is killed when a point (the time since the previous marker; the first
    point gets `STARTUP_S` more) runs past ``point`` seconds, or the whole past ``total``.
    """
    env = dict(os.environ)
    env["LD_PRELOAD"] = " ".join(v for v in (str(lib), env.get("LD_PRELOAD", "")) if v)
    env["GFORTRAN_UNBUFFERED_PRECONNECTED"] = "y"  # output as it is written, for the markers
    env.pop("DISPLAY", None)
    proc = subprocess.Popen(
        [exe],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        cwd=work,
        env=env,
        text=True,
        errors="replace",
        start_new_session=True,  # a kill takes the whole group (a wrapper script's xfoil too)
    )
    lock = threading.Lock()
    pieces: list[str] = []
    current: list[str] = []
    start = time.monotonic()
    last = [start + STARTUP_S]  # when the running point started (its clock)

    def feed() -> None:
        try:
            assert proc.stdin is not None
            proc.stdin.write("\n".join(cmds) + "\n")
            proc.stdin.close()
        except OSError:  # the process ended or was killed before reading everything
            pass

    def read() -> None:
        assert proc.stdout is not None
        for line in proc.stdout:
            with lock:
                current.append(line)
                if MARKER_REPLY in line:
                    pieces.append("".join(current))
                    current.clear()
                    last[0] = time.monotonic()

    threads = [threading.Thread(target=f, daemon=True) for f in (feed, read)]
    for t in threads:
        t.start()
    killed = ""
    while proc.poll() is None:
        now = time.monotonic()
        with lock:
            since = now - last[0]
        if point is not None and since > point:
            killed = "point"
        elif total is not None and now - start > total:
            killed = "total"
        if killed:
            try:
                os.killpg(proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            break
        try:  # returns as soon as XFOIL ends; otherwise look at the clocks again
            proc.wait(timeout=0.02)
        except subprocess.TimeoutExpired:
            pass
    proc.wait()
    for t in threads:
        t.join(timeout=5.0)
    for pipe in (proc.stdin, proc.stdout):  # both threads are done with them
        if pipe is not None:
            try:
                pipe.close()
            except OSError:
                pass
    with lock:
        return _Watched(list(pieces), "".join(current), None if killed else proc.returncode, killed)


def _xfoil_words(text: str) -> str:
    """XFOIL's own words in a point's output on why it did not converge.

    The distinct messages (numbers aside), the verdict ``VISCAL`` first, each as its first line
    with how many more like it, at most `MAX_KINDS` kinds; "NaN in XFOIL's solution" when
    its output holds a NaN."""
    kinds: dict[str, list[str]] = {}
    nan = False
    for raw in text.splitlines():
        line = " ".join("".join(c for c in raw if c.isprintable()).split())
        if not line or MARKER_REPLY in line:
            continue
        nan = nan or "NaN" in line
        if not (_WORDS.search(line) or "WARNING" in line):
            continue
        tag = _TAGGED.search(line)
        line = line[tag.start() :] if tag is not None else line  # no prompt before the words
        kind = regex.sub(r"[-+]?(\d[\d.]*(?:[Ee][-+]?\d+)?|NaN)", "#", line)
        kinds.setdefault(kind, []).append(line)
    order = sorted(kinds.values(), key=lambda lines: not lines[0].startswith("VISCAL"))
    parts = []
    for lines in order[:MAX_KINDS]:
        more = len(lines) - 1
        parts.append(lines[0] + (f" (and {more} more such line{'s' * (more > 1)})" if more else ""))
    if len(order) > MAX_KINDS:
        parts.append(f"{len(order) - MAX_KINDS} more kinds of message")
    if nan:
        parts.append("NaN in XFOIL's solution")
    return "; ".join(parts)


def _script(
    todo: list[tuple[int, int]],
    attempt: int,
    alpha: np.ndarray,
    re_: float | None,
    mach: float,
    ncrit: float,
    xtr: tuple[float, float],
    iterations: int,
    repanel: bool,
    n_panels: int,
    cp: bool,
) -> list[str]:
    """The command script for the points ``todo`` (airfoil, angle index), in order.

    Files of a later attempt (a fresh process after a timeout) get their own names, so XFOIL
    never meets an existing file (it would ask before overwriting or appending)."""
    suffix = "" if attempt == 0 else f"_r{attempt}"
    cmds = ["PLOP", "G F", ""]
    first = True
    for k in dict.fromkeys(k for k, _ in todo):
        cmds += [f"LOAD a{k}.dat"]
        if repanel and first and n_panels:
            # PPAR needs a loaded airfoil (before one, XFOIL refuses it and keeps 160)
            cmds += ["PPAR", f"N {int(n_panels)}", "", ""]
        if repanel:
            cmds += ["PANE"]
        if cp:
            cmds += [f"PSAV n{k}{suffix}.dat"]
        cmds += ["OPER"]
        if re_ is not None:
            # VISC toggles: switch viscous mode on once; later airfoils only set Re
            cmds += [f"VISC {float(re_):.6g}" if first else f"RE {float(re_):.6g}"]
            cmds += [f"ITER {int(iterations)}"]
            cmds += ["VPAR", f"N {float(ncrit):g}", f"XTR {xtr[0]:g} {xtr[1]:g}", ""]
        if mach:
            cmds += [f"MACH {float(mach):g}"]
        cmds += ["PACC", f"p{k}{suffix}.txt", ""]
        for kk, j in todo:
            if kk != k:
                continue
            cmds += [f"ALFA {alpha[j]:.4f}"]
            if cp:
                cmds += [f"CPWR c{k}_{j}.txt"]
            cmds += [MARKER]
        cmds += ["PACC", "PDEL 0", ""]  # XFOIL stores at most 12 polars: drop them
        first = False
    return cmds + ["QUIT"]


def run_many(
    airfoils: Sequence[Airfoil],
    alpha_deg: float | Sequence[float],
    re: float | None = None,
    mach: float = 0.0,
    ncrit: float = 9.0,
    xtr: tuple[float, float] = (1.0, 1.0),
    iterations: int = 100,
    repanel: bool | None = None,
    n_panels: int = 160,
    cp: bool = False,
    timeout: float | None = None,
    point_timeout: float | None = None,
    retry: bool = False,
) -> list[XfoilResult]:
    """Analyze several airfoils in ONE XFOIL process, each at the same angles.

    Parameters
    ----------
    airfoils : sequence of Airfoil
    alpha_deg : float or sequence
        Angles in degrees, run in the order given (a viscous sweep converges best in small steps).
    re : float, optional
        Reynolds number for a viscous run; None for inviscid.
    mach : float
        Mach number (XFOIL's Karman-Tsien correction).
    ncrit : float
        e^N amplification factor for free transition.
    xtr : (float, float)
        Forced transition x/c on the top and bottom surfaces (1: free transition).
    iterations : int
        Viscous Newton iterations per point.
    repanel : bool, optional
        Let XFOIL repanel each airfoil (PANE) with ``n_panels`` nodes (its curvature-based paneling,
        which its boundary layer converges best on); otherwise XFOIL solves on the airfoil's own
        nodes. Default: repanel for viscous runs, not for inviscid ones.
    cp : bool
        Also return the Cp distribution of every converged point.
    timeout : float, optional
        Seconds for the whole call. Default: `DEFAULT_TIMEOUT` without ``point_timeout``, no
        limit with it (every point is bounded then).
    point_timeout : float, optional
        Seconds one point (one angle of one airfoil) may take; the first point of a process gets
        `STARTUP_S` more. A point past it is killed and flagged (reason "timed out after X s"),
        and the points after it run on in a fresh XFOIL process. A process that crashes is
        treated alike: the point it died on is flagged with the crash, the rest run on.
    retry : bool
        Viscous only: run each point XFOIL did not converge on (not one timed out or lost to a
        crash) again, its boundary layer first converged at a neighbouring angle (`RETRY_FROM`,
        each in turn, in one fresh process per angle), keeping the first that converges.

    Returns
    -------
    list of XfoilResult
    """
    exe = _require_executable()
    alpha = np.atleast_1d(np.asarray(alpha_deg, dtype=float))
    _check_inputs(alpha, re, float(mach), float(ncrit), xtr, int(n_panels))
    for name, value in (("timeout", timeout), ("point_timeout", point_timeout)):
        if value is not None and not (np.isfinite(value) and value > 0):
            raise InputError(f"XFOIL: {name} must be a positive number of seconds, got {value}")
    foils = list(airfoils)
    if repanel is None:
        repanel = re is not None
    for a in foils:
        if a.n_points > MAX_NODES + 1:
            raise InputError(
                f"XFOIL: airfoil {a.name!r} has {a.n_points} nodes, XFOIL holds at most "
                f"{MAX_NODES + 1}; repanel it first"
            )
    if timeout is None and point_timeout is None:
        timeout = DEFAULT_TIMEOUT
    lib = nofpe_library()
    m = alpha.size
    with tempfile.TemporaryDirectory(prefix="aerolab-xfoil-") as tmp:
        work = Path(tmp)
        for k, a in enumerate(foils):
            _write_airfoil(a, work / f"a{k}.dat")
        todo = [(k, j) for k in range(len(foils)) for j in range(m)]
        runs: list[list[tuple[int, int]]] = []  # the points each attempt ran, in order
        pieces: dict[tuple[int, int], str] = {}  # each point's output
        lost: dict[tuple[int, int], str] = {}  # points the process lost, and how
        message = ""
        t0 = time.monotonic()
        while todo:
            left = None if timeout is None else timeout - (time.monotonic() - t0)
            if left is not None and left <= 0:
                for p in todo:
                    lost[p] = f"xfoil timed out after {timeout:g} s"
                message = f"xfoil timed out after {timeout:g} s"
                break
            cmds = _script(
                todo, len(runs), alpha, re, float(mach), float(ncrit), xtr, iterations,
                bool(repanel), int(n_panels), cp,
            )  # fmt: skip
            watched = _watch(exe, lib, cmds, work, left, point_timeout)
            runs.append(todo)
            done = len(watched.pieces)
            pieces.update(zip(todo, watched.pieces, strict=False))
            rest = todo[done:]
            if not rest:
                break
            pieces[rest[0]] = watched.tail
            if watched.killed == "point":
                lost[rest[0]] = f"timed out after {point_timeout:g} s"
            elif watched.killed == "total":
                message = f"xfoil timed out after {timeout:g} s"
                for p in rest:
                    lost[p] = message
                break
            else:
                text = " ".join(watched.tail.split()[-12:])
                crash = f"xfoil exited with status {watched.returncode}: {text}"
                if point_timeout is None:
                    message = crash
                    for p in rest:
                        lost[p] = crash
                    break
                lost[rest[0]] = crash
            todo = rest[1:]  # a fresh process for the points after the one lost
        results = [
            _collect(
                work,
                k,
                a,
                alpha,
                re,
                float(mach),
                float(ncrit),
                cp,
                message,
                runs=runs,
                pieces=pieces,
                lost=lost,
            )  # fmt: skip
            for k, a in enumerate(foils)
        ]
    if retry and re is not None:
        opts = {
            "re": re, "mach": mach, "ncrit": ncrit, "xtr": xtr, "iterations": iterations,
            "repanel": repanel, "n_panels": n_panels, "cp": cp, "timeout": timeout,
            "point_timeout": point_timeout,
        }  # fmt: skip
        results = _retried(foils, alpha, results, set(lost), opts)
    return results


#: Offsets [deg] of the angles a failed viscous point is retried from (`run_many`'s
#: ``retry``): XFOIL's Newton iteration of the boundary layer can stall (its rms residual
#: constant from the 5th iteration on, e.g. a transition point between two nodes) from the
#: initial boundary layer of one angle and converge from a layer converged at another; the
#: converged point is the same (NACA 2412 at 3 deg, Re 1e6: identical Cp direct and from 0 or 4
#: deg). Measured on 171 designs of a viscous design at 3 deg that failed: from alpha - 3 deg 74
#: converged, from alpha + 1 deg 70, from either 116; run again alike, none; with 200
#: iterations instead of 100, 2.
RETRY_FROM = (-3.0, 1.0)


def _retried(
    foils: list[Airfoil],
    alpha: np.ndarray,
    results: list[XfoilResult],
    lost: set[tuple[int, int]],
    opts: dict[str, Any],
) -> list[XfoilResult]:
    """``results`` with their failed points (those not in ``lost``) run again from the angles
    of `RETRY_FROM`: for each, one `run_many` of the airfoils that failed at an angle, at
    ``[angle + offset, angle]``."""
    results = list(results)
    for offset in RETRY_FROM:
        for j, a in enumerate(alpha):
            ks = [k for k, r in enumerate(results) if not r.converged[j] and (k, j) not in lost]
            if not ks:
                continue
            got = run_many([foils[k] for k in ks], [a + offset, a], **opts)
            for k, g in zip(ks, got, strict=True):
                if g.converged[1]:
                    results[k] = _with_point(results[k], j, g, 1)
    return results


def _with_point(res: XfoilResult, j: int, other: XfoilResult, i: int) -> XfoilResult:
    """``res`` with its point ``j`` replaced by point ``i`` of ``other`` (converged), its
    status and message anew."""
    arrays = {
        name: np.array(getattr(res, name), copy=True)
        for name in ("cl", "cd", "cdp", "cm", "xtr_top", "xtr_bottom", "converged")
    }
    for name, values in arrays.items():
        values[j] = getattr(other, name)[i]
    reasons = list(res.reasons) or [""] * res.converged.size
    reasons[j] = "converged"
    cp = res.cp
    if cp is not None and other.cp is not None:
        cp = tuple(other.cp[i] if jj == j else c for jj, c in enumerate(cp))
    x = res.x if res.x is not None else other.x
    y = res.y if res.y is not None else other.y
    conv = arrays["converged"]
    m = conv.size
    status, message = res.status, res.message
    if conv.all():
        status = Status.SUCCESS
        message = "converged" if m == 1 else f"all {m} points converged"
    elif status == Status.NOT_CONVERGED:
        message = f"{int((~conv).sum())} of {m} points did not converge"
    return dataclasses.replace(
        res, **arrays, cp=cp, x=x, y=y, reasons=tuple(reasons), status=status, message=message
    )


def _collect(
    work,
    k,
    airfoil,
    alpha,
    re,
    mach,
    ncrit,
    want_cp,
    message,
    runs: list[list[tuple[int, int]]] | None = None,
    pieces: dict[tuple[int, int], str] | None = None,
    lost: dict[tuple[int, int], str] | None = None,
) -> XfoilResult:
    """The result of airfoil ``k`` from the files in ``work``: ``runs`` are the points of each
    attempt (attempt 0 wrote ``p{k}.txt``, attempt a ``p{k}_r{a}.txt``), ``pieces`` each point's
    output, ``lost`` the points a process lost with the reason."""
    m = alpha.size
    runs = [[(k, j) for j in range(m)]] if runs is None else runs
    pieces = pieces or {}
    lost = lost or {}
    out = np.full((m, 7), np.nan)
    conv = np.zeros(m, dtype=bool)
    why = [""] * m
    for attempt, ran in enumerate(runs):
        suffix = "" if attempt == 0 else f"_r{attempt}"
        mine = [j for kk, j in ran if kk == k]
        pos = 0  # polar lines come in the order the points ran (converged ones only)
        for row in _read_polar(work / f"p{k}{suffix}.txt"):
            hit = next(
                (i for i in range(pos, len(mine)) if abs(alpha[mine[i]] - row[0]) < 6e-4), None
            )
            if hit is None:
                continue
            pos = hit + 1
            j = mine[hit]
            if re is not None and not row[2] > 0:  # a viscous point without drag: not a result
                why[j] = "XFOIL gave no drag (no boundary-layer solution)"
                continue
            if not (np.isfinite(row[1]) and np.isfinite(row[4])):  # NaN: a degenerate contour
                why[j] = "XFOIL printed NaN for CL or CM (a degenerate contour)"
                continue
            out[j] = row
            conv[j] = True
    reasons = []
    for j in range(m):
        if conv[j]:
            reasons.append("converged")
            continue
        words = _xfoil_words(pieces.get((k, j), ""))
        said = [v for v in (lost.get((k, j), ""), why[j], words) if v]
        reasons.append("; ".join(said) if said else "XFOIL gave no polar point")
    cps = None
    x = y = None
    if want_cp:
        for attempt in range(len(runs)):
            suffix = "" if attempt == 0 else f"_r{attempt}"
            x, y = _read_nodes(work / f"n{k}{suffix}.dat")
            if x is not None:
                break
        cps = []
        for j in range(m):
            got = _read_cp(work / f"c{k}_{j}.txt") if conv[j] else None
            if got is not None and x is None:
                x = got[0]
            cps.append(None if got is None else got[1])
        cps = tuple(cps)
    timed = sum("timed out" in lost.get((k, j), "") for j in range(m))
    if conv.all():
        status = Status.SUCCESS
        message = "converged" if m == 1 else f"all {m} points converged"
    elif message:  # the process crashed or timed out
        status = Status.FAILED
    else:
        bad = int((~conv).sum())
        message = f"{bad} of {m} points did not converge"
        if any((k, j) in lost for j in range(m)):
            status = Status.FAILED
            extra = f"{timed} timed out after the per-point limit" if timed else ""
            crashed = sum((k, j) in lost for j in range(m)) - timed
            extra += (", " if extra and crashed else "") + (
                f"{crashed} lost to a crash" if crashed else ""
            )
            message += f" ({extra})"
        else:
            status = Status.NOT_CONVERGED
    if re is None:
        out[:, 2] = np.nan
        out[:, 3] = np.nan
        out[:, 5:] = np.nan
    return XfoilResult(
        name=airfoil.name,
        alpha_deg=alpha.copy(),
        cl=out[:, 1],
        cd=out[:, 2],
        cdp=out[:, 3],
        cm=out[:, 4],
        xtr_top=out[:, 5],
        xtr_bottom=out[:, 6],
        converged=conv,
        re=None if re is None else float(re),
        mach=mach,
        ncrit=ncrit,
        x=x,
        y=y,
        cp=cps,
        message=message,
        status=status,
        reasons=tuple(reasons),
    )


def run(airfoil: Airfoil, alpha_deg: float | Sequence[float], **kwargs) -> XfoilResult:
    """Analyze one airfoil in its own XFOIL process (arguments as `run_many`)."""
    return run_many([airfoil], alpha_deg, **kwargs)[0]


@dataclass(frozen=True)
class _RunOne:
    alpha_deg: tuple[float, ...]
    kwargs: tuple

    def __call__(self, airfoil: Airfoil) -> XfoilResult:
        return run(airfoil, list(self.alpha_deg), **dict(self.kwargs))


def sweep(
    airfoils: Sequence[Airfoil],
    alpha_deg: float | Sequence[float],
    executor: ExecutorLike = None,
    **kwargs: Any,
) -> list[XfoilResult]:
    """Analyze many airfoils, one XFOIL process each, optionally in parallel.

    Parameters
    ----------
    airfoils : sequence of Airfoil
    alpha_deg : float or sequence
    executor : None, int, str or Executor
        None: one after another; an int: that many threads (each only waits on its own XFOIL
        process, so threads, not the worker processes an int means elsewhere); otherwise as
        `aerolab.optimize.executors.resolve` (any `concurrent.futures.Executor`, a Dask
        scheduler address or client).
    **kwargs
        As `run_many` (``re``, ``mach``, ``ncrit``, ``xtr``, ``iterations``, ``timeout`` ...).

    Returns
    -------
    list of XfoilResult, in input order; failed points are flagged, never dropped.
    """
    _require_executable()
    nofpe_library()
    task = _RunOne(
        tuple(np.atleast_1d(np.asarray(alpha_deg, dtype=float)).tolist()),
        tuple(sorted(kwargs.items())),
    )
    foils = list(airfoils)
    if isinstance(executor, int) and not isinstance(executor, bool):
        with ThreadPoolExecutor(max(executor, 1)) as threads:
            return list(threads.map(task, foils))
    with executors.resolved(executor) as pool:
        if pool is None:
            return [task(a) for a in foils]
        return list(pool.map(task, foils))


def paneled(source: Airfoil | str, n_panels: int = 160, timeout: float = 30.0) -> Airfoil:
    """XFOIL's own paneling of an airfoil, or of a NACA section generated by XFOIL itself.

    Parameters
    ----------
    source : Airfoil or str
        An airfoil to repanel (LOAD, PANE), or a NACA designation such as "2412" or "NACA 23012"
        for XFOIL's NACA generator (which panels automatically).
    n_panels : int
        XFOIL's node count (its PPAR N).

    Returns
    -------
    Airfoil
        The nodes XFOIL solves on, in its order (Selig).
    """
    exe = _require_executable()
    lib = nofpe_library()
    with tempfile.TemporaryDirectory(prefix="aerolab-xfoil-") as tmp:
        work = Path(tmp)
        if not 0 < int(n_panels) <= MAX_NODES:
            raise InputError(f"XFOIL: at most {MAX_NODES} nodes, got {n_panels}")
        cmds = ["PLOP", "G F", ""]
        if isinstance(source, str):
            digits, name = parse(source)
            cmds += [f"NACA {digits}"]
        else:
            name = source.name
            if source.n_points > MAX_NODES + 1:
                raise InputError(
                    f"XFOIL: airfoil {name!r} has {source.n_points} nodes, XFOIL holds at most "
                    f"{MAX_NODES + 1}; repanel it first"
                )
            _write_airfoil(source, work / "a.dat")
            cmds += ["LOAD a.dat"]
        # PPAR once an airfoil is loaded (before, XFOIL refuses it and keeps its 160 nodes)
        cmds += ["PPAR", f"N {int(n_panels)}", "", "", "PANE", "PSAV n.dat", "QUIT"]
        try:
            _run(exe, lib, cmds, work, timeout)
        except subprocess.TimeoutExpired:
            raise EvaluationError(f"xfoil timed out after {timeout:g} s while paneling") from None
        x, y = _read_nodes(work / "n.dat")
        if x is None or y is None:
            raise EvaluationError(f"xfoil did not panel {name!r}")
    return Airfoil(x, y, name)
