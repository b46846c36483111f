"""7-DoF human (right) arm as a Pinocchio model, and its fit to upper-limb markers by IK.

Shoulder frame Σ_S (all model quantities): origin at the glenohumeral (GH) joint centre,
x anterior (forward), y left, z up — the thorax axes of the ISB recommendation (Wu et al.
2005, J Biomech 38:981) re-labelled to the robot convention (x_S = X_ISB, y_S = -Z_ISB,
z_S = Y_ISB). At q = 0 the arm hangs along -z in the anatomical position (palm forward).

Joints (rad, positive direction in brackets), a serial chain:

==  ==============  =======================  =========================================
q1  shoulder flex   axis -y_S at GH          (flexion: hand forward)
q2  shoulder abd    axis -x_S                (abduction: right hand to the right, -y)
q3  humeral rot     axis +z of the humerus   (internal rotation)
q4  elbow flex      axis -y at the elbow     (flexion)
q5  pronation       axis +z of the forearm   (pronation)
q6  wrist flex      axis -y at the wrist     (palmar flexion)
q7  wrist dev       axis -x at the wrist     (radial deviation)
==  ==============  =======================  =========================================

Bodies (for muscle attachments): ``thorax`` (fixed, = Σ_S), ``humerus`` (after q3),
``ulna`` (after q4), ``radius`` (after q5), ``hand`` (after q7). Segment lengths default to
anthropometry (Winter 2009, Table 4.1: upper arm 0.186 H, forearm 0.146 H, hand 0.108 H,
H = 1.75 m) or are measured from markers (:func:`arm_from_markers`).

The hand point (end-effector of J_a) is the midpoint of the 2nd and 5th metacarpal heads.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

JOINT_NAMES = (
    "shoulder_flexion",
    "shoulder_abduction",
    "shoulder_rotation",
    "elbow_flexion",
    "pronation",
    "wrist_flexion",
    "wrist_deviation",
)
LOWER = np.radians([-60.0, -30.0, -90.0, 0.0, -90.0, -70.0, -25.0])
UPPER = np.radians([180.0, 150.0, 90.0, 150.0, 90.0, 70.0, 35.0])
BODY_JOINT = {"thorax": 0, "humerus": 3, "ulna": 4, "radius": 5, "hand": 7}


@dataclass(frozen=True, kw_only=True, slots=True)
class ArmGeometry:
    """Segment dimensions (m).

    upper_arm: GH to elbow centre. forearm: elbow to wrist centre. hand: wrist centre to the
    mid-metacarpal-head point. styloid_width: radial-ulnar styloid distance. hand_width:
    MCP2-MCP5 distance.
    """

    upper_arm: float = 0.186 * 1.75
    forearm: float = 0.146 * 1.75
    hand: float = 0.08
    styloid_width: float = 0.055
    hand_width: float = 0.07


class HumanArm:
    """Pinocchio model of the right arm in Σ_S, with point Jacobians for any body point."""

    def __init__(self, geometry: ArmGeometry | None = None) -> None:
        self.geometry = g = geometry or ArmGeometry()
        m = pin.Model()
        ey, ex, ez = np.array([0.0, -1, 0]), np.array([-1.0, 0, 0]), np.array([0.0, 0, 1])
        axes = (ey, ex, ez, ey, ez, ey, ex)
        offsets = (
            np.zeros(3),
            np.zeros(3),
            np.zeros(3),
            np.array([0.0, 0.0, -g.upper_arm]),
            np.zeros(3),
            np.array([0.0, 0.0, -g.forearm]),
            np.zeros(3),
        )
        parent = 0
        for name, ax, off in zip(JOINT_NAMES, axes, offsets, strict=True):
            parent = m.addJoint(
                parent, pin.JointModelRevoluteUnaligned(ax), pin.SE3(np.eye(3), off), name
            )
        m.lowerPositionLimit = LOWER.copy()
        m.upperPositionLimit = UPPER.copy()
        self.hand_frame = m.addFrame(
            pin.Frame(
                "hand_point",
                7,
                pin.SE3(np.eye(3), np.array([0, 0, -g.hand])),
                pin.FrameType.OP_FRAME,
            )
        )
        self.model = m
        self.data = m.createData()
        self.markers: dict[str, tuple[str, FloatArray]] = {
            "ELB": ("ulna", np.zeros(3)),
            "STYLr": ("radius", np.array([0.0, -g.styloid_width / 2, -g.forearm])),
            "STYLu": ("radius", np.array([0.0, g.styloid_width / 2, -g.forearm])),
            "INDEX": ("hand", np.array([0.0, -g.hand_width / 2, -g.hand])),
            "LASTC": ("hand", np.array([0.0, g.hand_width / 2, -g.hand])),
        }
        self._q: FloatArray | None = None

    @property
    def nq(self) -> int:
        return 7

    def update(self, q: FloatArray) -> None:
        """Forward kinematics and joint Jacobians at q (7,), rad."""
        q = np.asarray(q, dtype=float)
        pin.computeJointJacobians(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        self._q = q

    def point(self, body: str, p_local: FloatArray) -> FloatArray:
        """Position (m, Σ_S) of a point fixed in ``body`` (after :meth:`update`)."""
        j = BODY_JOINT[body]
        if j == 0:
            return np.asarray(p_local, dtype=float).copy()
        return self.data.oMi[j].act(np.asarray(p_local, dtype=float))

    def point_jacobian(self, body: str, p_local: FloatArray) -> FloatArray:
        """(3, 7) translational Jacobian dp/dq of a body point in Σ_S: J_v - [p - o_j]x J_w."""
        j = BODY_JOINT[body]
        if j == 0:
            return np.zeros((3, 7))
        J = pin.getJointJacobian(self.model, self.data, j, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        r = self.point(body, p_local) - self.data.oMi[j].translation
        return J[:3] - pin.skew(r) @ J[3:]

    def hand_position(self, q: FloatArray | None = None) -> FloatArray:
        """Hand point (m, Σ_S)."""
        if q is not None:
            self.update(q)
        return self.data.oMf[self.hand_frame].translation.copy()

    def hand_jacobian(self, q: FloatArray | None = None) -> FloatArray:
        """J_a (3, 7): translational Jacobian of the hand point in Σ_S (m/rad)."""
        if q is not None:
            self.update(q)
        return self.point_jacobian("hand", np.array([0.0, 0.0, -self.geometry.hand]))

    def marker_positions(self, q: FloatArray | None = None) -> dict[str, FloatArray]:
        """Model marker positions (m, Σ_S)."""
        if q is not None:
            self.update(q)
        return {k: self.point(b, p) for k, (b, p) in self.markers.items()}

    def fit_markers(
        self,
        targets: Mapping[str, FloatArray],
        q0: FloatArray | None = None,
        iters: int = 30,
        damping: float = 1e-2,
        tol: float = 1e-6,
    ) -> tuple[FloatArray, float]:
        """Inverse kinematics by damped least squares on marker positions.

        Minimizes sum_k |p_k(q) - m_k|^2 over the markers present in ``targets`` (finite, Σ_S,
        m) with steps dq = (J^T J + λ² I)^-1 J^T r, λ = ``damping``, clamped to joint limits.
        Returns (q, RMS marker residual in m).
        """
        names = [k for k in self.markers if k in targets and np.all(np.isfinite(targets[k]))]
        q = np.clip(np.zeros(7) if q0 is None else np.asarray(q0, float), LOWER, UPPER)
        if not names:
            return q, float("nan")
        m = np.concatenate([np.asarray(targets[k], float) for k in names])
        rms = float("nan")
        for _ in range(iters):
            self.update(q)
            p = np.concatenate([self.point(*self.markers[k]) for k in names])
            J = np.vstack([self.point_jacobian(*self.markers[k]) for k in names])
            r = m - p
            rms = float(np.sqrt(np.mean(r.reshape(-1, 3) ** 2) * 3))
            dq = np.linalg.solve(J.T @ J + damping**2 * np.eye(7), J.T @ r)
            q = np.clip(q + dq, LOWER, UPPER)
            if np.linalg.norm(dq) < tol:
                break
        self.update(q)
        return q, rms


def thorax_frame(ster: FloatArray, t1: FloatArray, xiph: FloatArray, t10: FloatArray) -> FloatArray:
    """Rotation lab <- Σ_S (3x3, columns = x_S, y_S, z_S in the lab) from thorax markers.

    ISB thorax (Wu et al. 2005) with IJ = STER, C7 ~ T1, PX = XIPH, T8 ~ T10:
    Y_ISB (up) from mid(PX, T8) to mid(IJ, C7); Z_ISB (right) normal to the plane
    (IJ, C7, mid(PX, T8)); X_ISB = Y x Z (anterior). Σ_S: x = X, y = -Z, z = Y.
    """
    up = (ster + t1) / 2 - (xiph + t10) / 2
    up /= np.linalg.norm(up)
    mid_low = (xiph + t10) / 2
    right = np.cross(t1 - ster, mid_low - ster)
    right /= np.linalg.norm(right)
    # orientation: anterior = up x right must point from C7 toward IJ
    ant = np.cross(up, right)
    if np.dot(ant, ster - t1) < 0:
        right, ant = -right, -ant
    right = np.cross(ant, up)
    return np.column_stack([ant, -right, up])


def glenohumeral_centre(acromion: FloatArray, epicondyle: FloatArray, up: FloatArray) -> FloatArray:
    """GH centre: acromion marker moved down the thorax vertical by 17 % of the
    acromion-to-lateral-epicondyle distance (Rab, Petuskey & Bagley 2002, Gait Posture 15:113)."""
    return acromion - 0.17 * np.linalg.norm(acromion - epicondyle) * up


@dataclass(frozen=True, slots=True)
class MarkerArmFit:
    """Result of fitting a marker recording: q (n, 7) rad, residual (n,) m, arm, and per frame
    the lab <- Σ_S rotation (n, 3, 3) and GH position in the lab (n, 3) m."""

    q: FloatArray
    residual: FloatArray
    arm: HumanArm
    R_lab_s: FloatArray
    gh_lab: FloatArray
    fs: float


def arm_from_markers(points_lab: Mapping[str, FloatArray], fs: float) -> MarkerArmFit:
    """Scale the arm to a marker recording and fit every frame by IK.

    points_lab: marker name -> (n, 3) positions in the lab (m; NaN when occluded); needs
    STER, T1, XIPH, T10, ACRO_tip, EPICl, EPICm, STYLr, STYLu, INDEX, LASTC (the pyomeca
    upper-limb marker set). Segment lengths are the medians over frames of: GH-elbow centre
    (mid epicondyles), elbow-wrist centre (mid styloids), wrist-mid(INDEX, LASTC).
    """
    P = {k: np.asarray(v, float) for k, v in points_lab.items()}
    n = P["STER"].shape[0]
    R = np.full((n, 3, 3), np.nan)
    gh = np.full((n, 3), np.nan)
    last_R = None
    for i in range(n):
        m = [P[k][i] for k in ("STER", "T1", "XIPH", "T10")]
        if all(np.all(np.isfinite(v)) for v in m):
            last_R = thorax_frame(*m)
        if last_R is not None:
            R[i] = last_R
            gh[i] = glenohumeral_centre(P["ACRO_tip"][i], P["EPICl"][i], last_R[:, 2])
    elb = (P["EPICl"] + P["EPICm"]) / 2
    wrc = (P["STYLr"] + P["STYLu"]) / 2
    mcp = (P["INDEX"] + P["LASTC"]) / 2
    geom = ArmGeometry(
        upper_arm=float(np.nanmedian(np.linalg.norm(elb - gh, axis=1))),
        forearm=float(np.nanmedian(np.linalg.norm(wrc - elb, axis=1))),
        hand=float(np.nanmedian(np.linalg.norm(mcp - wrc, axis=1))),
        styloid_width=float(np.nanmedian(np.linalg.norm(P["STYLr"] - P["STYLu"], axis=1))),
        hand_width=float(np.nanmedian(np.linalg.norm(P["INDEX"] - P["LASTC"], axis=1))),
    )
    arm = HumanArm(geom)
    q = np.zeros((n, 7))
    res = np.full(n, np.nan)
    qk = np.array([0.3, 0.2, 0.0, 0.8, 0.0, 0.0, 0.0])
    for i in range(n):
        if not np.all(np.isfinite(R[i])) or not np.all(np.isfinite(gh[i])):
            q[i] = qk
            continue
        Ri, gi = R[i], gh[i]

        def to_s(p: FloatArray, Ri: FloatArray = Ri, gi: FloatArray = gi) -> FloatArray:
            return Ri.T @ (p - gi)

        targets = {
            "ELB": to_s(elb[i]),
            "STYLr": to_s(P["STYLr"][i]),
            "STYLu": to_s(P["STYLu"][i]),
            "INDEX": to_s(P["INDEX"][i]),
            "LASTC": to_s(P["LASTC"][i]),
        }
        qk, res[i] = arm.fit_markers(targets, qk, iters=40 if i == 0 else 10)
        q[i] = qk
    return MarkerArmFit(q=q, residual=res, arm=arm, R_lab_s=R, gh_lab=gh, fs=fs)


def load_c3d_markers(path: str, prefix: str = "Daphnee:") -> tuple[dict[str, FloatArray], float]:
    """Marker trajectories (name without prefix -> (n, 3) m, lab) and rate (Hz) from a C3D."""
    import ezc3d

    c = ezc3d.c3d(str(path))
    labels = list(c["parameters"]["POINT"]["LABELS"]["value"])
    units = c["parameters"]["POINT"].get("UNITS", {}).get("value", ["mm"])[0]
    scale = 1e-3 if units == "mm" else 1.0
    pts = np.asarray(c["data"]["points"][:3], float) * scale
    out = {lab.removeprefix(prefix): pts[:, i].T.copy() for i, lab in enumerate(labels)}
    return out, float(c["parameters"]["POINT"]["RATE"]["value"][0])
