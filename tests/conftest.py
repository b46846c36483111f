"""Shared fixtures: compiled kernels warmed once, loopback endpoints, process helpers."""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


@pytest.fixture(scope="session", autouse=True)
def _warm_kernels() -> None:
    """Compile (or load from cache) the controller kernels before any subprocess needs them."""
    from robot_side.core import RobotConfig, RobotCore

    RobotCore(RobotConfig(scene="empty")).tick()


@pytest.fixture()
def endpoint() -> str:
    from hitl.bus import free_endpoint

    return free_endpoint()


class Proc:
    """A child process running ``python -m hitl.cli ...`` with its output captured."""

    def __init__(self, *args: str) -> None:
        self.args = args
        self.p = subprocess.Popen(
            [sys.executable, "-m", "hitl.cli", *args],
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            cwd=ROOT,
        )

    def wait(self, timeout: float = 120.0) -> tuple[int, str]:
        out, _ = self.p.communicate(timeout=timeout)
        return self.p.returncode, out

    def kill(self) -> None:
        if self.p.poll() is None:
            self.p.kill()
            self.p.communicate()


@pytest.fixture()
def spawn() -> Iterator[type[Proc]]:
    procs: list[Proc] = []

    class _P(Proc):
        def __init__(self, *args: str) -> None:
            super().__init__(*args)
            procs.append(self)

    yield _P
    for p in procs:
        p.kill()
