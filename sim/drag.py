"""Viscous regions: velocity-dependent drag on probe points (thesis §3.3.2's materials).

A material the tool stirs through (seeds, soil, expanded clay) is modelled as a box region of
the world in which a probe point (a site on the tool, e.g. the tip of the stick) feels the
linear drag

    f = −c s(depth) v_probe          (N, world frame)

with c the material's coefficient (N s/m) and s a ramp from 0 at the region's boundary to 1
at ``margin`` (m) inside it (so entering a material is not a force step; margin 0: a step).
depth is the distance from the probe to the nearest face of the box. The region is assumed
at rest during a run (a static or mocap container, placed before the run).

The drag is rendered by three velocity actuators per probe (site transmission, zero control,
force −k_v × the site's velocity along one of its axes; :func:`add_drag_actuators` adds them
to the spec, :func:`sim.world.build_spec` calls it). Before every step the field sets their
k_v to Σ_regions c s. Along three orthonormal axes this is the isotropic −c s v, and MuJoCo's
``implicitfast`` integrator takes the velocity derivative of actuator forces into account, so
the drag is integrated implicitly: a tool tip with little effective mass (a stick at the end
of the wrist: tens of grams) in a stiff material (c Δt / m ≫ 2) stays stable, where an
explicit force (``xfrc_applied``) at the same point diverges.

A scene declares its regions and probes in ``<custom>``:

.. code-block:: xml

    <text name="drag_probes" data="stick_tip"/>          <!-- probe sites -->
    <numeric name="drag_soil" data="455 0.01"/>           <!-- c [N s/m], margin [m] -->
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
#: The probe's three drag actuators are named drag_<probe site>_x, _y, _z.
AXES = ("x", "y", "z")


def probe_names(texts: list[tuple[str, str]]) -> list[str]:
    """The probe sites listed in the ``drag_probes`` text among (name, data) pairs."""
    for name, data in texts:
        if name == PROBES_TEXT:
            return data.split()
    return []


def add_drag_actuators(spec: mujoco.MjSpec) -> None:
    """Add the drag actuators of every probe the spec's ``drag_probes`` text lists: three
    velocity-type actuators on the probe site, along its x, y, z axes, gain 0 (set per step
    by :class:`DragField`), no control."""
    for site in probe_names([(t.name, t.data) for t in spec.texts]):
        if spec.site(site) is None:
            raise ValueError(f"drag probe {site!r} is not a site of the scene")
        for i, axis in enumerate(AXES):
            gear = [0.0] * 6
            gear[i] = 1.0
            spec.add_actuator(
                name=f"drag_{site}_{axis}",
                trntype=mujoco.mjtTrn.mjTRN_SITE,
                target=site,
                gear=gear,
                gaintype=mujoco.mjtGain.mjGAIN_FIXED,
                gainprm=[0.0] * 10,
                biastype=mujoco.mjtBias.mjBIAS_AFFINE,
                biasprm=[0.0] * 10,
            )


@dataclass(slots=True)
class DragRegion:
    """One viscous region: the box site ``site`` (id), coefficient ``c`` (N s/m, ≥ 0) and
    boundary ramp ``margin`` (m, ≥ 0)."""

    name: str
    site: int
    c: float
    margin: float


class DragField:
    """The drag regions and probes of a model, set before every physics step."""

    def __init__(self, model: mujoco.MjModel, regions: list[DragRegion], probes: list[int]):
        self.regions = {r.name: r for r in regions}
        self.probes = probes
        self._act: list[list[int]] = []
        for p in probes:
            name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_SITE, p)
            ids = [
                mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, f"drag_{name}_{a}")
                for a in AXES
            ]
            if min(ids) < 0:
                raise ValueError(
                    f"drag probe {name!r} has no drag actuators: build the model with "
                    "sim.world.build_spec or call sim.drag.add_drag_actuators(spec)"
                )
            self._act.append(ids)
        self._vel = np.zeros(6)
        self.kv = np.zeros(len(probes))
        """The damping (N s/m) each probe's actuators render in the current step."""
        self.forces = np.zeros((len(probes), 3))
        """Drag force (N, world) on each probe in the current step (−k_v v)."""
        self.inside: list[str | None] = [None] * len(probes)
        """The (first) region each probe is in during the current step, or None."""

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
        """Clear the per-step record (e.g. after a reset)."""
        self.forces[:] = 0.0
        self.kv[:] = 0.0
        self.inside = [None] * len(self.probes)

    def apply(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """Set this step's drag from the current positions (velocities must be current, as
        they are between ``mj_step1`` and ``mj_step2``, for :attr:`forces`)."""
        for k, site in enumerate(self.probes):
            p = data.site_xpos[site]
            kv = 0.0
            self.inside[k] = None
            for r in self.regions.values():
                if r.c <= 0.0:
                    continue
                s = self.ramp(r, self.depth(model, data, r.site, p))
                if s > 0.0:
                    kv += r.c * s
                    if self.inside[k] is None:
                        self.inside[k] = r.name
            self.kv[k] = kv
            for a in self._act[k]:
                model.actuator_biasprm[a, 2] = -kv
                data.ctrl[a] = 0.0
            f = self.forces[k]
            if kv > 0.0:
                mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_SITE, site, self._vel, 0)
                np.multiply(self._vel[3:], -kv, out=f)
            else:
                f[:] = 0.0
