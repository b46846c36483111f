"""Shared fixtures: the real recordings copied into tests/data/emg (see SOURCE.md there)."""

from __future__ import annotations

import pytest
from _emg_data import C3D


@pytest.fixture(scope="session")
def arm_fit():
    from devices.emg.arm_model import arm_from_markers, load_c3d_markers

    pts, fs = load_c3d_markers(str(C3D))
    return arm_from_markers(pts, fs)
