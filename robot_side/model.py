"""Pinocchio model of MOCA built from the same MJCF the simulator runs (``sim/models/moca.xml``).

The controller's dynamics: 10 controlled DoF, q = (base_x, base_y, base_yaw, panda_joint1..7),
base x/y/yaw in the WORLD frame (the base slides are world-aligned, yaw about world z), arm
joints in Franka's convention. The two hand finger slides are locked (open, q_f = 0) with
``pin.buildReducedModel``: the hand is one rigid body for the controller.

Whole-body Jacobian
-------------------
``MocaModel.J`` is the 6x10 Jacobian of the ``ee`` site computed directly on the full
(base + arm) kinematic tree in ``LOCAL_WORLD_ALIGNED``: rows 0:3 map v to the linear velocity
of the EE origin in world axes, rows 3:6 to the angular velocity in world axes. It is the
thesis' whole-body Jacobian J_w = (J_m, W J_r) of Eq. 2.24, with the base columns J_m
(world x, world y, and yaw: [e_z x (p_ee - p_base); e_z]) and the arm columns already in one
frame -- no hand-made W is needed.

The thesis builds the arm part from the arm's own Jacobian J_r, expressed in the base frame,
and W = diag(Rot_z(yaw), I3). That rotates the linear rows into the world but leaves the
angular rows in the base frame, so the result is mixed: correct only if the angular velocity
(and the orientation error and rotational stiffness it meets) is expressed in a base-aligned
frame. Only its z row is frame-independent (a rotation about z keeps the z component). For an
angular part in world axes, as here and in the controller's world-frame pose error, the arm
columns need Rot_z(yaw) in both blocks: W = diag(Rot_z, Rot_z).

Everything is in SI units: m, rad, kg, N, N m, s.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin

from sim import MOCA_MJCF

#: Controlled joints in q/v order (MuJoCo and Pinocchio agree on it; asserted on load).
JOINT_NAMES: tuple[str, ...] = (
    "base_x",
    "base_y",
    "base_yaw",
    *(f"panda_joint{i}" for i in range(1, 8)),
)
#: Hand joints that the controller's model locks (at their open position, 0 m).
FINGER_JOINTS: tuple[str, ...] = ("finger_left", "finger_right")
#: Franka joint velocity limits [rad/s] (franka_ros joint_limits.yaml).
ARM_VELOCITY_LIMIT = np.array([2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61])

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def _split_base_composite(full: pin.Model) -> pin.Model:
    """Rebuild ``full`` with its base composite joint replaced by a PX -> PY -> RZ chain.

    Pinocchio's MJCF parser turns the base body's three joints into one ``JointModelComposite``.
    Its kinematics, CRBA and RNEA are right, but ``computeCoriolisMatrix`` and
    ``computeJointJacobiansTimeVariation`` are not (the composite's internal motion-subspace
    derivative is missed: C v != nle - g and dJ is wrong in the base columns, checked against
    MuJoCo). Three simple joints with the same placements, inertias and frames are exactly
    equivalent and need no special case. q/v layout is unchanged: (x, y, yaw, ...).
    """
    comp = full.joints[1].extract()
    sub = [j.shortname() for j in comp.joints]
    assert sub == ["JointModelPX", "JointModelPY", "JointModelRZ"], sub
    new = pin.Model()
    new.name = full.name
    new.gravity = full.gravity
    jmap = {0: 0}
    parent = 0
    factories = (pin.JointModelPX, pin.JointModelPY, pin.JointModelRZ)
    for k, (make, name) in enumerate(zip(factories, JOINT_NAMES[:3], strict=True)):
        placement = comp.jointPlacements[k]
        if k == 0:
            placement = full.jointPlacements[1] * placement
        iq = comp.idx_q + k
        parent = new.addJoint(
            parent,
            make(),
            placement,
            name,
            full.effortLimit[iq : iq + 1],
            full.velocityLimit[iq : iq + 1],
            full.lowerPositionLimit[iq : iq + 1],
            full.upperPositionLimit[iq : iq + 1],
        )
    jmap[1] = parent
    new.appendBodyToJoint(parent, full.inertias[1], pin.SE3.Identity())
    for j in range(2, full.njoints):
        jm = full.joints[j]
        qs, vs = slice(jm.idx_q, jm.idx_q + jm.nq), slice(jm.idx_v, jm.idx_v + jm.nv)
        jmap[j] = new.addJoint(
            jmap[full.parents[j]],
            jm,
            full.jointPlacements[j],
            full.names[j],
            full.effortLimit[vs],
            full.velocityLimit[vs],
            full.lowerPositionLimit[qs],
            full.upperPositionLimit[qs],
        )
        new.appendBodyToJoint(jmap[j], full.inertias[j], pin.SE3.Identity())
    for f in list(full.frames)[1:]:
        name = JOINT_NAMES[2] + "_joint" if f.parentJoint == 1 and f.type == pin.JOINT else f.name
        frame = pin.Frame(name, jmap[f.parentJoint], f.parentFrame, f.placement, f.type, f.inertia)
        new.addFrame(frame, False)
    for attr in ("armature", "damping", "friction", "rotorInertia", "rotorGearRatio"):
        setattr(new, attr, getattr(full, attr).copy())
    for entry in full.referenceConfigurations:
        new.referenceConfigurations[entry.key()] = entry.data().copy()
    assert new.nq == full.nq and new.nv == full.nv and new.nframes == full.nframes
    return new


def _actuator_limits(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Effort and velocity limits of the 10 controlled DoF, read from the MJCF actuators.

    Base: velocity actuators -> effort = forcerange [N, N, N m], velocity = ctrlrange
    [m/s, m/s, rad/s]. Arm: motors (gear 1) -> effort = ctrlrange [N m]; velocity from
    :data:`ARM_VELOCITY_LIMIT`.
    """
    root = ET.parse(path).getroot()
    effort: dict[str, float] = {}
    vel: dict[str, float] = {}
    for act in root.iter():
        joint = act.get("joint")
        if joint not in JOINT_NAMES:
            continue
        if act.tag == "velocity":
            effort[joint] = float(act.get("forcerange", "-inf inf").split()[1])
            vel[joint] = float(act.get("ctrlrange", "-inf inf").split()[1])
        elif act.tag == "motor":
            effort[joint] = float(act.get("ctrlrange", "-inf inf").split()[1])
    eff = np.array([effort.get(n, np.inf) for n in JOINT_NAMES])
    vl = np.concatenate([[vel.get(n, np.inf) for n in JOINT_NAMES[:3]], ARM_VELOCITY_LIMIT])
    return eff, vl


class MocaModel:
    """Rigid-body dynamics of MOCA's 10 controlled DoF (Pinocchio, from the MuJoCo MJCF).

    Call :meth:`update` once per control tick; it refreshes these attributes (``M``, ``C``, ``g``,
    ``nle`` in place, the others are rebound; either way they are only valid until the next
    call, so read them after ``update`` and copy what you keep):

    - ``M``   (10, 10) joint-space inertia matrix, full symmetric [kg, kg m, kg m^2]
    - ``C``   (10, 10) Coriolis/centrifugal matrix with C v = Coriolis forces,
      Mdot - 2C skew-symmetric (``pin.computeCoriolisMatrix``)
    - ``g``   (10,) generalized gravity forces [N, N m] (tau = g holds the robot still)
    - ``nle`` (10,) C v + g (equals MuJoCo's ``qfrc_bias``)
    - ``J``   (6, 10) EE Jacobian, LOCAL_WORLD_ALIGNED: [v_ee_world; omega_world] = J v
    - ``dJ``  (6, 10) time derivative of ``J`` (same frame), so a_ee = J vdot + dJ v
    - ``ee_pos`` (3,) EE site position in world [m]; ``ee_rot`` (3, 3) EE orientation in
      world; ``oMee`` the same as a ``pin.SE3``.

    Index helpers: ``BASE = slice(0, 3)`` (base x, y [m], yaw [rad], world frame),
    ``ARM = slice(3, 10)`` (panda_joint1..7 [rad]).
    """

    nv: int = 10
    BASE: slice = slice(0, 3)
    ARM: slice = slice(3, 10)

    def __init__(self, model: pin.Model, path: Path, ee_frame: str = "ee") -> None:
        """Wrap a reduced (10-DoF) Pinocchio model; use :meth:`from_mjcf` to build one."""
        self._check_order(model)
        self.path: Path = path
        self.model: pin.Model = model
        self.data: pin.Data = model.createData()
        if not model.existFrame(ee_frame):
            raise ValueError(f"frame {ee_frame!r} not in the model")
        self.ee_frame_id: int = model.getFrameId(ee_frame)
        self.lower: np.ndarray = model.lowerPositionLimit.copy()
        self.upper: np.ndarray = model.upperPositionLimit.copy()
        self.effort_limit, self.velocity_limit = _actuator_limits(path)
        self.total_mass: float = float(sum(model.inertias[i].mass for i in range(model.njoints)))

        n = self.nv
        # M, C, g are views of Pinocchio's buffers (fixed memory, refreshed in place by update)
        self.M: np.ndarray = self.data.M
        self.C: np.ndarray = self.data.C
        self.g: np.ndarray = self.data.g
        self.nle: np.ndarray = np.zeros(n)
        self.J: np.ndarray = np.zeros((6, n))
        self.dJ: np.ndarray = np.zeros((6, n))
        self.oMee: pin.SE3 = pin.SE3.Identity()
        self.ee_pos: np.ndarray = self.oMee.translation
        self.ee_rot: np.ndarray = self.oMee.rotation
        # crba fills the upper triangle only; flat (Fortran-order) indices to mirror it
        assert self.M.flags.f_contiguous and self.M.shape == (n, n)
        self._M_flat = self.M.reshape(-1, order="F")
        assert np.shares_memory(self._M_flat, self.data.M)
        il, jl = np.tril_indices(n, -1)
        self._lower = il + n * jl
        self._upper = jl + n * il

    @staticmethod
    def _check_order(model: pin.Model) -> None:
        """Assert q/v = (base_x, base_y, base_yaw, panda_joint1..7), one DoF each (nq = nv = 10)."""
        assert model.nq == 10 and model.nv == 10, (model.nq, model.nv)
        assert list(model.names)[1:] == list(JOINT_NAMES), list(model.names)
        kinds = ["JointModelPX", "JointModelPY"] + ["JointModelRZ"] * 8
        for i, kind in enumerate(kinds):
            j = model.joints[i + 1]
            assert j.shortname() == kind, (i, j.shortname())
            assert j.idx_q == i and j.idx_v == i and j.nq == 1 and j.nv == 1, (i, j)

    @classmethod
    def from_mjcf(cls, path: str | Path | None = None, ee_frame: str = "ee") -> MocaModel:
        """Build from MOCA's MJCF (default :data:`sim.MOCA_MJCF`), locking the finger joints.

        The fingers are locked at q_f = 0 (open), the position MuJoCo's ``home`` keyframe uses.
        """
        path = Path(path) if path is not None else MOCA_MJCF
        full = _split_base_composite(pin.buildModelFromMJCF(str(path)))
        lock = [full.getJointId(n) for n in FINGER_JOINTS if full.existJointName(n)]
        q_ref = pin.neutral(full)
        reduced = pin.buildReducedModel(full, lock, q_ref) if lock else full
        return cls(reduced, path, ee_frame)

    def update(self, q: np.ndarray, v: np.ndarray) -> None:
        """Compute M, C, g, nle, J, dJ and the EE pose at (q [m, rad], v [m/s, rad/s]).

        One call per control tick: crba (M) + computeCoriolisMatrix (C, and the joint
        Jacobians and their time variation as a by-product) + computeGeneralizedGravity (g),
        nle = C v + g, then the EE frame placement, Jacobian and its derivative.
        """
        model, data, fid = self.model, self.data, self.ee_frame_id
        pin.crba(model, data, q)
        pin.computeCoriolisMatrix(model, data, q, v)
        pin.computeGeneralizedGravity(model, data, q)
        Mf = self._M_flat
        Mf[self._lower] = Mf[self._upper]
        np.dot(self.C, v, out=self.nle)
        self.nle += self.g
        self.oMee = oMee = pin.updateFramePlacement(model, data, fid)
        self.ee_pos = oMee.translation
        self.ee_rot = oMee.rotation
        self.J = pin.getFrameJacobian(model, data, fid, _LWA)
        self.dJ = pin.getFrameJacobianTimeVariation(model, data, fid, _LWA)
