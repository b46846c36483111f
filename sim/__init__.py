"""MuJoCo world of MOCA (Panda on an omnidirectional base): MJCF, scenes, stepping, sensing.

``sim`` imports only MuJoCo and NumPy. The robot file :data:`MOCA_MJCF` is standalone
(one top body, loadable by Pinocchio); scenes are composed around it with ``mujoco.MjSpec``.
"""

from pathlib import Path

SIM_DIR: Path = Path(__file__).resolve().parent
#: Path of the standalone MOCA robot MJCF (also read by ``robot_side.model``).
MOCA_MJCF: Path = SIM_DIR / "models" / "moca.xml"
#: Folder of the scene MJCF files (floor, tables, objects; no robot).
SCENES_DIR: Path = SIM_DIR / "scenes"

from sim.world import (  # noqa: E402
    SCENES,
    SimWorld,
    base_to_world_velocity,
    build_model,
    build_spec,
    compile_spec,
)

__all__ = [
    "MOCA_MJCF",
    "SCENES",
    "SCENES_DIR",
    "SIM_DIR",
    "SimWorld",
    "base_to_world_velocity",
    "build_model",
    "build_spec",
    "compile_spec",
]
