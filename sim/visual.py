"""Visual description of a MuJoCo world for viewers: geoms as primitive shapes per body.

Returns plain data (no viewer import): each :class:`GeomShape` is attached to a body and posed
in that body's frame; body poses come from :func:`body_poses`.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np


@dataclass(frozen=True, slots=True)
class GeomShape:
    body: str
    name: str
    kind: str  # box | sphere | capsule | cylinder | ellipsoid | plane
    size: tuple[
        float, ...
    ]  # box/ellipsoid: half sizes; sphere: (r,); capsule/cylinder: (r, half-length)
    pos: tuple[float, float, float]  # in the body frame (m)
    quat_xyzw: tuple[float, float, float, float]
    rgba: tuple[float, float, float, float]


_KINDS = {
    mujoco.mjtGeom.mjGEOM_PLANE: "plane",
    mujoco.mjtGeom.mjGEOM_SPHERE: "sphere",
    mujoco.mjtGeom.mjGEOM_CAPSULE: "capsule",
    mujoco.mjtGeom.mjGEOM_ELLIPSOID: "ellipsoid",
    mujoco.mjtGeom.mjGEOM_CYLINDER: "cylinder",
    mujoco.mjtGeom.mjGEOM_BOX: "box",
}


def _rgba(c: np.ndarray) -> tuple[float, float, float, float]:
    return (float(c[0]), float(c[1]), float(c[2]), float(c[3]))


def body_name(model: mujoco.MjModel, i: int) -> str:
    n = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, i)
    return n if n else f"body{i}"


def geom_shapes(model: mujoco.MjModel) -> list[GeomShape]:
    """Every visible primitive geom (group < 3) of the model, in its body's frame."""
    out: list[GeomShape] = []
    for g in range(model.ngeom):
        kind = _KINDS.get(int(model.geom_type[g]))
        if kind is None or model.geom_group[g] >= 3 or model.geom_rgba[g, 3] <= 0.0:
            continue
        b = int(model.geom_bodyid[g])
        w, x, y, z = model.geom_quat[g]
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or f"geom{g}"
        size = model.geom_size[g]
        if kind in ("box", "ellipsoid", "plane"):
            sz: tuple[float, ...] = (float(size[0]), float(size[1]), float(size[2]))
        elif kind == "sphere":
            sz = (float(size[0]),)
        else:
            sz = (float(size[0]), float(size[1]))
        out.append(
            GeomShape(
                body_name(model, b),
                name,
                kind,
                sz,
                (
                    float(model.geom_pos[g][0]),
                    float(model.geom_pos[g][1]),
                    float(model.geom_pos[g][2]),
                ),
                (float(x), float(y), float(z), float(w)),
                _rgba(model.geom_rgba[g]),
            )
        )
    return out


def moving_bodies(model: mujoco.MjModel) -> list[int]:
    """Bodies that can move (a joint in their kinematic chain) and carry visible geoms."""
    with_geoms = {int(model.geom_bodyid[g]) for g in range(model.ngeom)}
    out = []
    for b in range(1, model.nbody):
        root = b
        moving = False
        while root != 0:
            if model.body_jntnum[root] > 0:
                moving = True
                break
            root = int(model.body_parentid[root])
        if moving and b in with_geoms:
            out.append(b)
    return out


def body_poses(data: mujoco.MjData, bodies: list[int]) -> tuple[np.ndarray, np.ndarray]:
    """World positions (n, 3) and quaternions (n, 4) xyzw of ``bodies``."""
    pos = data.xpos[bodies].copy()
    wxyz = data.xquat[bodies]
    quat = np.concatenate([wxyz[:, 1:], wxyz[:, :1]], axis=1)
    return pos, quat
