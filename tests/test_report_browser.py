"""Every study's ``report.html`` opened in a real browser: its images decode and its links resolve.

Each test writes a run directory through the command line (in-process, with small budgets) and
opens its ``report.html`` in headless Chromium (Debian's ``chromium``; ``./install.sh --test``
installs it, and the tests skip without it). The page is driven through the DevTools protocol over
``--remote-debugging-pipe``: Chromium reads NUL-terminated JSON commands from file descriptor 3
and writes replies and events to descriptor 4, so two ``os.pipe``s are the whole client (no
websocket, no port, nothing outside the standard library). For each page the test

- navigates to the ``file://`` URL and waits for the ``load`` event, which fires only after
  every ``<img>`` has loaded or failed;
- evaluates a script in the page that lists each image's ``src``, ``complete`` and
  ``naturalWidth`` (0 when the file is missing or is not a decodable image) and each link's
  resolved ``href``;
- records the ``Network.loadingFailed`` events (any resource the page asked for and did not get);
- saves a full-page screenshot as ``<study>.png`` in the test's ``tmp_path``.

It then asserts that every image has ``naturalWidth > 0``, that every link is a ``file://`` URL
of an existing file inside the run directory (or an ``http(s)``/``#`` link, which is not
followed), and that nothing failed to load. Checking in the browser rather than parsing the HTML
catches what a parser cannot: a PNG that is written but does not decode, a relative path the
browser resolves elsewhere, a page that does not load at all.
"""

from __future__ import annotations

import base64
import fcntl
import json
import os
import select
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any
from urllib.parse import unquote, urlparse

import pytest

from aerolab.cli import main
from aerolab.composites.config import EXAMPLE_CONFIG

CHROMIUM = next(
    (p for p in map(shutil.which, ("chromium", "chromium-browser", "google-chrome")) if p), None
)
# Starts the browser (argv[3:]) with file descriptors argv[1] and argv[2] as its 3 and 4.
FDS_3_AND_4 = (
    "import os, sys; r, w = map(int, sys.argv[1:3]); os.dup2(r, 3); os.dup2(w, 4);"
    " os.closerange(5, os.sysconf('SC_OPEN_MAX')); os.execv(sys.argv[3], sys.argv[3:])"
)
TIMEOUT = 60.0  # seconds for one DevTools reply

# Run in the page once it has loaded: what became of each image and where each link points.
PAGE_CHECK = """(() => ({
  title: document.title,
  images: Array.from(document.images, (img) => ({
    src: img.getAttribute("src"), url: img.currentSrc || img.src,
    complete: img.complete, naturalWidth: img.naturalWidth, naturalHeight: img.naturalHeight,
  })),
  links: Array.from(document.querySelectorAll("a[href]"), (a) => ({
    href: a.getAttribute("href"), url: a.href,
  })),
}))()"""


class Chromium:
    """Headless Chromium driven through the DevTools protocol on a pair of pipes.

    Parameters
    ----------
    executable
        The browser command.
    profile
        An empty folder for the browser's profile (``--user-data-dir``).
    """

    def __init__(self, executable: str, profile: Path) -> None:
        to_browser_r, self._to_browser = os.pipe()
        self._from_browser, from_browser_w = os.pipe()
        # fds 3 and 4 of the browser are the protocol's: ours move to 10 and above first, so
        # that FDS_3_AND_4's dup2 calls cannot clobber one another
        r = fcntl.fcntl(to_browser_r, fcntl.F_DUPFD_CLOEXEC, 10)
        w = fcntl.fcntl(from_browser_w, fcntl.F_DUPFD_CLOEXEC, 10)
        os.close(to_browser_r)
        os.close(from_browser_w)
        args = [
            executable,
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-dev-shm-usage",
            "--no-first-run",
            "--no-default-browser-check",
            "--disable-extensions",
            "--hide-scrollbars",
            "--remote-debugging-pipe",
            f"--user-data-dir={profile}",
            "--window-size=1200,900",
            "about:blank",
        ]
        self._log = (profile / "chromium.log").open("wb")  # a pipe nobody reads could fill up
        self._process = subprocess.Popen(
            [sys.executable, "-c", FDS_3_AND_4, str(r), str(w), *args],
            pass_fds=(r, w),
            stdin=subprocess.DEVNULL,
            stdout=subprocess.DEVNULL,
            stderr=self._log,
            start_new_session=True,  # its own process group: the launcher script, the browser
        )
        os.close(r)
        os.close(w)
        self._buffer = b""
        self._next_id = 0
        self.events: list[dict[str, Any]] = []

    def close(self) -> None:
        """Ask the browser to quit, then make sure it has."""
        try:
            self.send("Browser.close", timeout=10)
        except (OSError, RuntimeError, TimeoutError):
            pass
        try:
            self._process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            os.killpg(self._process.pid, signal.SIGKILL)
            self._process.wait()
        self._log.close()
        os.close(self._to_browser)
        os.close(self._from_browser)

    def _read_message(self, deadline: float) -> dict[str, Any]:
        while b"\0" not in self._buffer:
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError("no reply from chromium")
            ready, _, _ = select.select([self._from_browser], [], [], left)
            if ready:
                chunk = os.read(self._from_browser, 1 << 20)
                if not chunk:
                    log = Path(self._log.name).read_bytes().decode(errors="replace")
                    raise RuntimeError(f"chromium closed the DevTools pipe:\n{log[-2000:]}")
                self._buffer += chunk
        message, self._buffer = self._buffer.split(b"\0", 1)
        return json.loads(message)

    def send(
        self,
        method: str,
        params: dict[str, Any] | None = None,
        session: str | None = None,
        timeout: float = TIMEOUT,
    ) -> dict[str, Any]:
        """Send one command and return its result; events that arrive meanwhile are kept."""
        self._next_id += 1
        message: dict[str, Any] = {"id": self._next_id, "method": method, "params": params or {}}
        if session is not None:
            message["sessionId"] = session
        os.write(self._to_browser, json.dumps(message).encode() + b"\0")
        deadline = time.monotonic() + timeout
        while True:
            reply = self._read_message(deadline)
            if reply.get("id") == self._next_id:
                if "error" in reply:
                    raise RuntimeError(f"{method}: {reply['error']}")
                return reply["result"]
            self.events.append(reply)

    def wait_for(self, method: str, session: str, timeout: float = TIMEOUT) -> dict[str, Any]:
        """The next event ``method`` of ``session`` (one already received counts)."""
        deadline = time.monotonic() + timeout
        while True:
            for i, event in enumerate(self.events):
                if event.get("method") == method and event.get("sessionId") == session:
                    return self.events.pop(i)["params"]
            self.events.append(self._read_message(deadline))

    def open(self, page: Path, screenshot: Path) -> dict[str, Any]:
        """Load ``page`` in a new tab, save a full-page screenshot and return `PAGE_CHECK`'s
        findings with the URLs of the requests that failed (``failed``)."""
        target = self.send("Target.createTarget", {"url": "about:blank"})["targetId"]
        session = self.send("Target.attachToTarget", {"targetId": target, "flatten": True})[
            "sessionId"
        ]
        try:
            self.events.clear()
            self.send("Page.enable", session=session)
            self.send("Network.enable", session=session)
            url = page.resolve().as_uri()
            navigation = self.send("Page.navigate", {"url": url}, session=session)
            if navigation.get("errorText"):
                raise RuntimeError(f"cannot open {url}: {navigation['errorText']}")
            self.wait_for("Page.loadEventFired", session)
            found = self.send(
                "Runtime.evaluate",
                {"expression": PAGE_CHECK, "returnByValue": True},
                session=session,
            )
            if "exceptionDetails" in found:
                raise RuntimeError(f"page check failed: {found['exceptionDetails']}")
            size = self.send("Page.getLayoutMetrics", session=session)["cssContentSize"]
            clip = {"x": 0, "y": 0, "width": size["width"], "height": size["height"], "scale": 1}
            shot = self.send(
                "Page.captureScreenshot",
                {"format": "png", "captureBeyondViewport": True, "clip": clip},
                session=session,
            )
            screenshot.write_bytes(base64.b64decode(shot["data"]))
            requests = {
                e["params"]["requestId"]: e["params"]["request"]["url"]
                for e in self.events
                if e.get("method") == "Network.requestWillBeSent"
            }
            result = found["result"]["value"]
            result["failed"] = [
                (requests.get(e["params"]["requestId"], "?"), e["params"]["errorText"])
                for e in self.events
                if e.get("method") == "Network.loadingFailed"
            ]
            return result
        finally:
            self.send("Target.closeTarget", {"targetId": target})


@pytest.fixture(scope="module")
def browser(tmp_path_factory) -> Iterator[Chromium]:
    """One headless Chromium for the module's pages."""
    if CHROMIUM is None:
        pytest.skip("chromium is not installed (./install.sh --test installs it)")
    chromium = Chromium(CHROMIUM, tmp_path_factory.mktemp("chromium-profile"))
    try:
        yield chromium
    finally:
        chromium.close()


def check_report(browser: Chromium, run: Path, screenshot: Path) -> dict[str, Any]:
    """Open ``run/report.html``; assert its images decoded and its links point at files of
    ``run``."""
    report = run / "report.html"
    assert report.is_file(), f"no report in {run}"
    found = browser.open(report, screenshot)
    assert screenshot.stat().st_size > 1000
    assert found["images"], "the report shows no figure"
    broken = [img for img in found["images"] if not (img["complete"] and img["naturalWidth"] > 0)]
    assert broken == [], f"images that did not load: {broken}"
    assert found["failed"] == [], f"requests that failed: {found['failed']}"
    root = run.resolve()
    for link in found["links"]:
        url = urlparse(link["url"])
        if url.scheme in ("http", "https") or link["href"].startswith("#"):
            continue
        assert url.scheme == "file", link
        target = Path(unquote(url.path))
        assert target.is_file(), f"link {link['href']!r} points at a missing {target}"
        assert target.resolve().is_relative_to(root), f"link {link['href']!r} leaves {run}"
    assert any(link["href"] == "result.json" for link in found["links"])
    return found


def run_cli(*argv: object) -> None:
    assert main([str(a) for a in argv]) == 0


def test_demo_report(browser, tmp_path):
    run_cli("demo", "--n", "2", "--latency", "0", "--no-scipy", "--out", tmp_path / "run")
    found = check_report(browser, tmp_path / "run", tmp_path / "demo.png")
    assert [img["src"] for img in found["images"]] == ["convergence.png"]


def test_airfoil_design_report(browser, tmp_path):
    run_cli(
        "airfoil",
        "design",
        "--start",
        "NACA0012",
        "--target",
        "2412",
        "--alpha",
        "4",
        "--params",
        "cst:4",
        "--maxfev",
        "60",
        "--out",
        tmp_path / "run",
    )
    found = check_report(browser, tmp_path / "run", tmp_path / "airfoil_design.png")
    assert len(found["images"]) == 3


def test_airfoil_multipoint_design_report(browser, tmp_path):
    run_cli(
        "airfoil",
        "design",
        "--start",
        "NACA0012",
        "--target",
        "2412",
        "--alpha",
        "2",
        "6",
        "--params",
        "cst:4",
        "--cl-max",
        "0.9",
        "--maxfev",
        "60",
        "--out",
        tmp_path / "run",
    )
    found = check_report(browser, tmp_path / "run", tmp_path / "airfoil_multipoint.png")
    names = [Path(unquote(urlparse(img["src"]).path)).name for img in found["images"]]
    assert names == ["cp.png", "cp_alpha2.png", "cp_alpha6.png", "shapes.png", "convergence.png"]


def test_airfoil_study_report(browser, tmp_path):
    run_cli("airfoil", "study", "--maxfev", "60", "--out", tmp_path / "run")
    check_report(browser, tmp_path / "run", tmp_path / "airfoil_study.png")


def test_sysid_fit_report(browser, shared_dir, tmp_path):
    data = shared_dir / "sysid_data"
    if not data.is_dir():
        pytest.skip("../shared/sysid_data not present")
    run_cli("sysid", "fit", "hfb320-longitudinal", "--data", data, "--out", tmp_path / "run")
    check_report(browser, tmp_path / "run", tmp_path / "sysid_fit.png")


@pytest.fixture
def rotor_data(shared_dir, monkeypatch) -> Path:
    data = shared_dir / "rotor_data"
    if not data.is_dir():
        pytest.skip("../shared/rotor_data not present")
    monkeypatch.setenv("AEROLAB_ROTOR_DATA", str(data))
    return data


def test_rotor_analyze_report(browser, rotor_data, tmp_path):
    run_cli("rotor", "analyze", "--condition", "hover", "--out", tmp_path / "run")
    check_report(browser, tmp_path / "run", tmp_path / "rotor_analyze.png")


@pytest.mark.slow
def test_rotor_optimize_report(browser, rotor_data, tmp_path):
    run_cli("rotor", "optimize", "--quick", "--out", tmp_path / "run")
    found = check_report(browser, tmp_path / "run", tmp_path / "rotor_optimize.png")
    assert len(found["images"]) >= 4


def test_laminate_optimize_report(browser, tmp_path):
    problem = tmp_path / "problem.toml"
    problem.write_text(EXAMPLE_CONFIG)
    run_cli("laminate", "optimize", problem, "--maxfev", "300", "--out", tmp_path / "run")
    check_report(browser, tmp_path / "run", tmp_path / "laminate_optimize.png")


GIF_1X1 = "R0lGODlhAQABAIAAAAAAAP///yH5BAEAAAAALAAAAAABAAEAAAIBRAA7"


def test_a_broken_report_is_caught(browser, tmp_path):
    """The checks fail on a missing image, an image that does not decode and a dangling link."""
    run = tmp_path / "run"
    run.mkdir()
    (run / "result.json").write_text("{}")
    (run / "bad.png").write_bytes(b"not a png")
    (run / "report.html").write_text(
        "<!doctype html><title>t</title><img src='missing.png'><img src='bad.png'>"
        "<a href='result.json'>r</a><a href='gone.txt'>g</a>"
    )
    found = browser.open(run / "report.html", tmp_path / "broken.png")
    assert [(img["src"], img["naturalWidth"]) for img in found["images"]] == [
        ("missing.png", 0),
        ("bad.png", 0),
    ]
    assert any(url.endswith("/missing.png") for url, _ in found["failed"])
    with pytest.raises(AssertionError, match="images that did not load"):
        check_report(browser, run, tmp_path / "broken.png")
    (run / "report.html").write_text(
        "<!doctype html><title>t</title><a href='result.json'>r</a><a href='gone.txt'>g</a>"
        f"<img src='data:image/gif;base64,{GIF_1X1}' alt=''>"
    )
    with pytest.raises(AssertionError, match="gone.txt"):
        check_report(browser, run, tmp_path / "broken.png")
