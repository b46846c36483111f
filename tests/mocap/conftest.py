"""Shared fixtures of the mocap tests: one synthetic MuJoCo run per session."""

from __future__ import annotations

import pytest
from mocap_data import synthetic_config

from devices.mocap.cop import CopPipeline
from devices.mocap.synthetic import SyntheticOperator, arm_script, lean_script


@pytest.fixture(scope="session")
def lean_run():
    """(operator, frames, results) of the lean script through the pipeline (seed 0)."""
    op = SyntheticOperator(lean_script(), seed=0)
    pipe = CopPipeline(synthetic_config())
    frames = list(op.frames())
    results = [pipe.update(f.t, f.keypoints) for f in frames]
    return op, frames, results


@pytest.fixture(scope="session")
def arm_frames():
    """Frames of the mode-switch gesture script (seed 1)."""
    return list(SyntheticOperator(arm_script(), seed=1).frames())
