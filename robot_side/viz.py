"""Rerun view of the robot side: MOCA's geometry and pose, EE target vs actual, F_ext arrow,
commanded and rendered stiffness ellipsoids at the EE, the base's external torque τ_v^ext as
an arrow at the base (its force part; 0.01 m per N, world frame), and time series, among them
the priority weights η and the active preset (``plots/priority``)."""

from __future__ import annotations

from typing import Any

import numpy as np
import rerun as rr

from hitl.feedback import RerunSink, stiffness_ellipsoid
from robot_side.core import RobotSnapshot
from sim.visual import body_name, body_poses, geom_shapes, moving_bodies

MODE_INDEX = {"idle": 0, "locomotion": 1, "manipulation": 2, "hold": 3}
PRIORITY_INDEX = {"balanced": 0, "arm": 1, "base": 2, "pallet_jack": 3, "custom": 4}
"""The number ``plots/priority/preset`` plots for each priority (hitl.commands presets)."""
ETA_NAMES = ("eta_base_x", "eta_base_y", "eta_base_yaw", "eta_arm")


def _rgba(c: tuple[float, float, float, float]) -> list[int]:
    return [int(255 * x) for x in c]


class RobotViz:
    """Logs robot snapshots into a RerunSink (geometry once, state every ``every``-th call)."""

    def __init__(self, sink: RerunSink, world: Any, shape_every: int = 5) -> None:
        self.sink = sink
        self.world = world
        self.shape_every = shape_every
        self._n = 0
        m = world.model
        self._bodies = moving_bodies(m)
        self._paths = {b: f"world/bodies/{body_name(m, b)}" for b in range(m.nbody)}
        if not sink.enabled:
            return
        import mujoco

        data0 = mujoco.MjData(m)
        mujoco.mj_forward(m, data0)
        for i, sh in enumerate(geom_shapes(m)):
            bid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, sh.body)
            base = self._paths.get(bid, "world/bodies/world")
            path = f"{base}/{sh.name or i}"
            col = _rgba(sh.rgba)
            if bid not in self._bodies and bid > 0:
                # static body: bake its world pose into the shape's pose
                pos, quat = body_poses(data0, [bid])
                sink.log_static(base, rr.Transform3D(translation=pos[0], quaternion=quat[0]))
            if sh.kind == "box":
                arch: Any = rr.Boxes3D(
                    half_sizes=[sh.size],
                    centers=[sh.pos],
                    quaternions=[sh.quat_xyzw],
                    colors=[col],
                    fill_mode="solid",
                )
            elif sh.kind == "plane":
                hs = [sh.size[0] or 5.0, sh.size[1] or 5.0, 0.001]
                arch = rr.Boxes3D(
                    half_sizes=[hs], centers=[sh.pos], colors=[col], fill_mode="solid"
                )
            elif sh.kind in ("sphere", "ellipsoid"):
                hs = [sh.size[0]] * 3 if sh.kind == "sphere" else list(sh.size)
                arch = rr.Ellipsoids3D(
                    half_sizes=[hs],
                    centers=[sh.pos],
                    quaternions=[sh.quat_xyzw],
                    colors=[col],
                    fill_mode="solid",
                )
            elif sh.kind == "capsule":
                # Rerun capsules start at the origin along +z: shift by -half-length along the axis
                from scipy.spatial.transform import Rotation

                R = Rotation.from_quat(sh.quat_xyzw)
                start = np.asarray(sh.pos) - R.apply([0.0, 0.0, sh.size[1]])
                arch = rr.Capsules3D(
                    lengths=[2 * sh.size[1]],
                    radii=[sh.size[0]],
                    translations=[start],
                    quaternions=[sh.quat_xyzw],
                    colors=[col],
                )
            else:  # cylinder
                arch = rr.Cylinders3D(
                    lengths=[2 * sh.size[1]],
                    radii=[sh.size[0]],
                    centers=[sh.pos],
                    quaternions=[sh.quat_xyzw],
                    colors=[col],
                    fill_mode="solid",
                )
            sink.log_static(path, arch)

    def log(self, s: RobotSnapshot, extra: dict[str, float] | None = None) -> None:
        sink = self.sink
        if not sink.enabled:
            return
        t = s.t
        pos, quat = body_poses(self.world.data, self._bodies)
        for i, b in enumerate(self._bodies):
            sink.transform(self._paths[b], t, pos[i], quat[i])
        f = s.wrench
        for i, ax in enumerate("xyz"):
            sink.scalar(f"plots/force/{ax}", t, f[i])
            sink.scalar(f"plots/stiffness/commanded_k{ax}", t, s.k_commanded[i, i])
            sink.scalar(f"plots/stiffness/rendered_k{ax}", t, s.k_rendered[i, i])
        for i, ax in enumerate(("vx", "vy", "wz")):
            sink.scalar(f"plots/base_velocity/{ax}", t, s.base_velocity_cmd[i])
        sink.scalar("plots/tracking/ee_error", t, float(np.linalg.norm(s.ee_pos - s.ee_target_pos)))
        sink.scalar("plots/status/mode", t, MODE_INDEX.get(s.mode.value, -1))
        for name, eta in zip(ETA_NAMES, s.eta, strict=True):
            sink.scalar(f"plots/priority/{name}", t, eta)
        sink.scalar("plots/priority/preset", t, PRIORITY_INDEX.get(s.priority, -1))
        for i, ax in enumerate(("x", "y", "yaw")):
            sink.scalar(f"plots/base_external/{ax}", t, s.tau_ext[i])
        for k, val in (extra or {}).items():
            sink.scalar(f"plots/status/{k}", t, val)
        if self._n % self.shape_every == 0:
            sink.log(
                "world/ee/actual", t, rr.Points3D([s.ee_pos], radii=0.015, colors=[[30, 120, 255]])
            )
            sink.log(
                "world/ee/target",
                t,
                rr.Points3D([s.ee_target_pos], radii=0.015, colors=[[255, 140, 0]]),
            )
            sink.log(
                "world/ee/f_ext",
                t,
                rr.Arrows3D(vectors=[f[:3] * 0.01], origins=[s.ee_pos], colors=[[220, 30, 30]]),
            )
            # τ_v^ext (base frame) as a world-frame arrow from the base's top plate
            c, sn = np.cos(s.base_pose[2]), np.sin(s.base_pose[2])
            te = s.tau_ext
            fw = [c * te[0] - sn * te[1], sn * te[0] + c * te[1], 0.0]
            sink.log(
                "world/base/tau_ext",
                t,
                rr.Arrows3D(
                    vectors=[np.array(fw) * 0.01],
                    origins=[[s.base_pose[0], s.base_pose[1], 0.45]],
                    colors=[[160, 60, 220]],
                ),
            )
            for name, kmat, col in (
                ("stiffness_commanded", s.k_commanded, [255, 140, 0, 60]),
                ("stiffness_rendered", s.k_rendered, [30, 200, 120, 90]),
            ):
                hs, q_ell = stiffness_ellipsoid(kmat[:3, :3])
                sink.log(
                    f"world/ee/{name}",
                    t,
                    rr.Ellipsoids3D(
                        half_sizes=[hs],
                        centers=[s.ee_pos],
                        quaternions=[q_ell],
                        colors=[col],
                        fill_mode="majorwireframe",
                    ),
                )
        self._n += 1
        sink.end_frame()
