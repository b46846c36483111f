"""A recording as a Rerun file, through Rerun's own MCAP importer (``rerun mcap convert``).

This converts what was recorded (the operator's inputs and the robot's state, every field
decoded from its ``ros2msg`` schema). For the robot's *response* to a replay, with the live
view's 3-D scene and blueprint, use ``hitl replay SESSION.mcap --save OUT.rrd`` instead.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path


def rerun_cli() -> str:
    """The ``rerun`` executable shipped with rerun-sdk (next to this Python, else on PATH)."""
    here = Path(sys.executable).parent / "rerun"
    if here.is_file():
        return str(here)
    found = shutil.which("rerun")
    if found is None:
        raise FileNotFoundError("the rerun CLI is not installed (pip install rerun-sdk)")
    return found


def mcap_to_rrd(mcap: str | Path, rrd: str | Path, *, timeout: float = 600.0) -> Path:
    """Convert ``mcap`` to ``rrd`` (timelines: the messages' log and publish times, and the
    ROS 2 header stamps). Raises RuntimeError with Rerun's message if it fails."""
    src, out = Path(mcap), Path(rrd)
    if not src.is_file():
        raise FileNotFoundError(f"session file not found: {src}")
    out.parent.mkdir(parents=True, exist_ok=True)
    p = subprocess.run(
        [rerun_cli(), "mcap", "convert", str(src), "-o", str(out)],
        capture_output=True,
        text=True,
        timeout=timeout,
    )
    if p.returncode != 0:
        raise RuntimeError(f"rerun mcap convert failed: {p.stderr.strip()[-2000:]}")
    return out
