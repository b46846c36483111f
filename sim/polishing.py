"""Collaborative polishing (thesis §4.1.2, Figs. 4.9–4.11): the worker's push on the polisher
and the polisher's contact force on the wooden surface. MuJoCo and NumPy only.

The scene (``sim/scenes/polishing.xml``) has a free body ``polisher`` (graspable: the robot
holds it through the ``grasp_polisher`` weld), a static ``polish_surface`` and the site
``polish_surface_face`` on the surface's face, whose z axis points out of the surface (towards
the robot). :class:`PolishingWorker` is the simulated worker's hand on the polisher: a force
commanded per step, applied at the site ``polisher_push`` on the pad's axis (``xfrc_applied`` of
the polisher, with the lever arm from its centre of mass refreshed before every step), and the
contact force read from the contact list right after every ``mj_step2``
(:class:`sim.world.ContactWatch` on the polisher's and the surface's collision geoms).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

import mujoco
import numpy as np

if TYPE_CHECKING:  # sim.world imports this module
    from sim.world import ContactWatch

POLISHER_BODY = "polisher"
PUSH_SITE = "polisher_push"
PAD_SITE = "polisher_pad"
SURFACE_BODY = "polish_surface"
FACE_SITE = "polish_surface_face"


def _collision_geoms(m: mujoco.MjModel, body: int) -> np.ndarray:
    ids = [
        g
        for g in range(m.ngeom)
        if int(m.geom_bodyid[g]) == body and (m.geom_contype[g] or m.geom_conaffinity[g])
    ]
    return np.array(ids, dtype=np.int64)


class PolishingWorker:
    """The worker's push on the polisher and the polisher–surface contact force.

    Commands: :meth:`set_force` (world vector, N) or :meth:`push` (N into the surface, along
    -z of ``polish_surface_face``: world +x in the scene, whose surface faces -x), kept until
    changed. Readings: :meth:`contact_force` (the polisher's force on the surface, world, N, in
    the last step) and :meth:`normal_force` (its component into the surface, > 0 when
    pressing), :meth:`applied_force` (the worker's force now).
    """

    def __init__(
        self,
        m: mujoco.MjModel,
        d: mujoco.MjData,
        watch_contacts: Callable[[np.ndarray, np.ndarray], ContactWatch],
    ) -> None:
        self.model, self.data = m, d

        def nid(obj: mujoco.mjtObj, name: str) -> int:
            i = int(mujoco.mj_name2id(m, obj, name))
            if i < 0:
                raise KeyError(f"polishing scene needs {name!r}")
            return i

        self.body = nid(mujoco.mjtObj.mjOBJ_BODY, POLISHER_BODY)
        self.surface = nid(mujoco.mjtObj.mjOBJ_BODY, SURFACE_BODY)
        self.push_site = nid(mujoco.mjtObj.mjOBJ_SITE, PUSH_SITE)
        self.pad_site = nid(mujoco.mjtObj.mjOBJ_SITE, PAD_SITE)
        self.face_site = nid(mujoco.mjtObj.mjOBJ_SITE, FACE_SITE)
        tool, surf = _collision_geoms(m, self.body), _collision_geoms(m, self.surface)
        if not (tool.size and surf.size):
            raise ValueError("polisher and surface need collision geoms")
        #: the polisher's geoms (A) against the surface's (B), updated after every mj_step2
        self.watch = watch_contacts(tool, surf)
        self.mass = float(m.body_subtreemass[self.body])
        self._f = np.zeros(3)
        self._xfrc = d.xfrc_applied[self.body]
        self._c = np.empty(3)

    @classmethod
    def from_model(
        cls,
        m: mujoco.MjModel,
        d: mujoco.MjData,
        watch_contacts: Callable[[np.ndarray, np.ndarray], ContactWatch],
    ) -> PolishingWorker | None:
        if mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, POLISHER_BODY) < 0:
            return None
        return cls(m, d, watch_contacts)

    # ------------------------------------------------------------- hooks
    def reset(self) -> None:
        self._f[:] = 0.0
        self._xfrc[:] = 0.0

    def before_step(self) -> None:
        """Apply the worker's force at ``polisher_push`` (force and moment about the CoM)."""
        d = self.data
        x = self._xfrc
        x[:3] = self._f
        r = d.site_xpos[self.push_site] - d.xipos[self.body]
        mujoco.mju_cross(self._c, r, self._f)
        x[3:] = self._c

    def after_step2(self) -> None:
        return None  # the ContactWatch is updated by SimWorld.step

    # ---------------------------------------------------------- commands
    def set_force(self, force_world: np.ndarray) -> None:
        """The worker's force on the polisher [N], world frame, from the next step on.
        NaN/Inf raise ValueError and keep the previous force."""
        f = np.asarray(force_world, dtype=float)
        if f.shape != (3,) or not np.all(np.isfinite(f)):
            raise ValueError("worker force must be 3 finite values (N, world)")
        self._f[:] = f

    def push(self, newtons: float) -> None:
        """Push the polisher into the surface with ``newtons`` along the surface's inward
        normal (a negative value pulls it away)."""
        if not np.isfinite(newtons):
            raise ValueError("worker push must be finite")
        self.set_force(-newtons * self.normal())

    # ---------------------------------------------------------- readings
    def normal(self) -> np.ndarray:
        """Unit outward normal of the surface (world): z of ``polish_surface_face``."""
        return self.data.site_xmat[self.face_site].reshape(3, 3)[:, 2].copy()

    def applied_force(self) -> np.ndarray:
        return self._f.copy()

    def contact_force(self) -> np.ndarray:
        """(3,) the polisher's contact force on the surface in the last step [N], world."""
        return -self.watch.force

    def normal_force(self) -> float:
        """The contact force into the surface [N] (> 0 when the pad presses on it)."""
        return float(-self.contact_force() @ self.normal())

    def pad_position(self) -> np.ndarray:
        """World position of the pad face's centre (site ``polisher_pad``)."""
        return self.data.site_xpos[self.pad_site].copy()

    def gap(self) -> float:
        """Distance [m] from the pad face's centre to the surface plane (< 0: pressed in)."""
        d = self.data
        return float((d.site_xpos[self.pad_site] - d.site_xpos[self.face_site]) @ self.normal())
