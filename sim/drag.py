"""Viscous regions: velocity-dependent drag on probe points (thesis §3.3.2's materials).

A material the tool stirs through (seeds, soil, expanded clay) is modelled as a box region of
the world in which a probe point (a site on the tool, e.g. the tip of the stick) feels the
linear drag

    f = −c s(depth) (v_probe − v_region)          (N, world frame)

with c the material's coefficient (N s/m) and s a ramp from 0 at the region's boundary to 1
at ``margin`` (m) inside it (so entering a material is not a force step; margin 0: a step).
depth is the distance from the probe to the nearest face of the box. v_region is the region
site's own velocity (zero for a static or mocap container). The force acts at the probe point
of the probe's body, through ``mj_applyFT`` into ``qfrc_applied`` (the same physics as
``xfrc_applied`` at that point, without touching the rows other code writes). Each step the
field removes its previous contribution before adding the new one, so it composes with other
writers of ``qfrc_applied`` that add.

A scene declares its regions and probes in ``<custom>``:

.. code-block:: xml

    <text name="drag_probes" data="stick_tip"/>          <!-- probe sites -->
    <numeric name="drag_soil" data="456 0.01"/>           <!-- c [N s/m], margin [m] -->
    ...
    <site name="drag_soil" type="box" size="hx hy hz" .../>   <!-- the region, any body -->

Every numeric whose name starts with ``drag_`` (other than ``drag_probes``) is a region; the
box site of the same name is its shape. Overlapping regions add.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

F = NDArray[np.float64]

#: Prefix of a drag region's numeric (coefficient, margin) and box site.
DRAG_PREFIX = "drag_"
#: Name of the custom text listing the probe sites.
PROBES_TEXT = "drag_probes"


@dataclass(slots=True)
class DragRegion:
    """One viscous region: the box site ``site`` (id), coefficient ``c`` (N s/m, ≥ 0) and
    boundary ramp ``margin`` (m, ≥ 0)."""

    name: str
    site: int
    c: float
    margin: float


class DragField:
    """The drag regions and probes of a model, applied before every physics step."""

    def __init__(self, model: mujoco.MjModel, regions: list[DragRegion], probes: list[int]):
        self.regions = {r.name: r for r in regions}
        self.probes = probes
        self._probe_body = [int(model.site_bodyid[p]) for p in probes]
        self._last = np.zeros(model.nv)
        self._now = np.zeros(model.nv)
        self._vel = np.zeros(6)
        self._vreg = np.zeros(6)
        self._zero3 = np.zeros(3)
        self.forces = np.zeros((len(probes), 3))
        """Drag force (N, world) on each probe in the last step."""
        self.inside: list[str | None] = [None] * len(probes)
        """The (first) region each probe was in during the last step, or None."""

    @classmethod
    def from_model(cls, model: mujoco.MjModel) -> DragField | None:
        """The field a model declares (see the module doc), or None if it declares none."""
        regions: list[DragRegion] = []
        for i in range(model.nnumeric):
            name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_NUMERIC, i) or ""
            if not name.startswith(DRAG_PREFIX) or name == PROBES_TEXT:
                continue
            adr, size = int(model.numeric_adr[i]), int(model.numeric_size[i])
            data = model.numeric_data[adr : adr + size]
            if size not in (1, 2):
                raise ValueError(f"drag region {name!r}: data must be 'c [margin]'")
            c = float(data[0])
            margin = float(data[1]) if size == 2 else 0.0
            if not (np.isfinite(c) and c >= 0 and np.isfinite(margin) and margin >= 0):
                raise ValueError(f"drag region {name!r}: c and margin must be finite and >= 0")
            s = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, name)
            if s < 0 or model.site_type[s] != mujoco.mjtGeom.mjGEOM_BOX:
                raise ValueError(f"drag region {name!r}: needs a box site of the same name")
            regions.append(DragRegion(name[len(DRAG_PREFIX) :], s, c, margin))
        probes: list[int] = []
        for i in range(model.ntext):
            if mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_TEXT, i) != PROBES_TEXT:
                continue
            adr, size = int(model.text_adr[i]), int(model.text_size[i])
            names = bytes(model.text_data[adr : adr + size]).decode().strip("\x00").split()
            for n in names:
                s = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, n)
                if s < 0:
                    raise ValueError(f"drag probe {n!r} is not a site of the model")
                probes.append(s)
        if not regions:
            return None
        if not probes:
            raise ValueError("drag regions are declared but no probes (custom text drag_probes)")
        return cls(model, regions, probes)

    # ------------------------------------------------------------- coefficients
    def coefficient(self, region: str) -> float:
        """c of ``region`` (N s/m)."""
        return self._region(region).c

    def set_coefficient(self, region: str, c: float) -> None:
        """Change a material's coefficient (N s/m, ≥ 0), e.g. "watering" the soil."""
        if not (np.isfinite(c) and c >= 0):
            raise ValueError("drag coefficient must be finite and >= 0")
        self._region(region).c = float(c)

    def _region(self, name: str) -> DragRegion:
        try:
            return self.regions[name]
        except KeyError:
            raise KeyError(f"no drag region {name!r} (have {sorted(self.regions)})") from None

    # ---------------------------------------------------------------- geometry
    @staticmethod
    def depth(model: mujoco.MjModel, data: mujoco.MjData, site: int, point: F) -> float:
        """Signed distance (m) from ``point`` (world) into the box site: > 0 inside (to the
        nearest face), < 0 outside (the largest per-axis excess)."""
        local = data.site_xmat[site].reshape(3, 3).T @ (point - data.site_xpos[site])
        return float(np.min(model.site_size[site] - np.abs(local)))

    def ramp(self, region: DragRegion, depth: float) -> float:
        """s(depth) ∈ [0, 1]."""
        if depth < 0.0:
            return 0.0
        if region.margin <= 0.0:
            return 1.0
        return min(1.0, depth / region.margin)

    # ----------------------------------------------------------------- stepping
    def forget(self) -> None:
        """Drop the record of the last contribution (after ``mj_resetData`` cleared
        ``qfrc_applied``)."""
        self._last[:] = 0.0
        self.forces[:] = 0.0
        self.inside = [None] * len(self.probes)

    def apply(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """Replace last step's drag in ``qfrc_applied`` by this step's (velocities must be
        current, as they are between ``mj_step1`` and ``mj_step2``)."""
        now = self._now
        now[:] = 0.0
        for k, (site, body) in enumerate(zip(self.probes, self._probe_body, strict=True)):
            f = self.forces[k]
            f[:] = 0.0
            self.inside[k] = None
            p = data.site_xpos[site]
            for r in self.regions.values():
                s = self.ramp(r, self.depth(model, data, r.site, p))
                if s <= 0.0 or r.c <= 0.0:
                    continue
                if self.inside[k] is None:
                    self.inside[k] = r.name
                mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_SITE, site, self._vel, 0)
                mujoco.mj_objectVelocity(
                    model, data, mujoco.mjtObj.mjOBJ_SITE, r.site, self._vreg, 0
                )
                # the region's velocity at p: v_site + ω × (p − x_site)
                vr = self._vreg[3:] + np.cross(self._vreg[:3], p - data.site_xpos[r.site])
                f -= r.c * s * (self._vel[3:] - vr)
            if np.any(f):
                mujoco.mj_applyFT(model, data, f, self._zero3, p, body, now)
        data.qfrc_applied += now - self._last
        self._last[:] = now
