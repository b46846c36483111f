"""Paths of the mocap test data and the synthetic operator's pipeline config."""

from __future__ import annotations

from pathlib import Path

from devices.mocap.cop import CopConfig
from devices.mocap.synthetic import FOOT_HALF_WIDTH

DATA = Path(__file__).resolve().parents[1] / "data" / "mocap"
WALK = DATA / "kineticstoolkit_walk" / "walk.c3d"
PIG = DATA / "c3d_org_sample03" / "gait-pig.c3d"
RAW = DATA / "c3d_org_sample03" / "gait-raw.c3d"
BVH = DATA / "cmu_bvh" / "scaled_131_01.bvh"


def synthetic_config() -> CopConfig:
    """Footprints of the MuJoCo model: toe point at the tip, 4.5 cm half width."""
    return CopConfig(toe_extension=0.0, foot_half_width=FOOT_HALF_WIDTH)
