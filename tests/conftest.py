"""Shared fixtures: reference data location, free ports, the dask command line, a recording
thread pool."""

from __future__ import annotations

import shutil
import socket
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

SHARED = Path(__file__).resolve().parents[2] / "shared"


@pytest.fixture
def shared_dir() -> Path:
    """The ../shared folder beside the checkout; tests that need it skip when it is absent."""
    if not SHARED.is_dir():
        pytest.skip("../shared reference data not present")
    return SHARED


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def dask_command() -> str:
    """The `dask` command line of this environment."""
    local = Path(sys.executable).with_name("dask")
    found = str(local) if local.exists() else shutil.which("dask")
    if found is None:
        pytest.fail("the dask command line is not installed (pip install 'dask[distributed]')")
    return found


class RecordingThreads(ThreadPoolExecutor):
    """A thread pool that records the number of points of every vectorized call submitted."""

    def __init__(self, workers):
        super().__init__(workers)
        self.sizes = []

    def submit(self, fn, /, *args, **kwargs):
        self.sizes.append(len(args[1]))
        return super().submit(fn, *args, **kwargs)
