"""Canonical body keypoints from each source's own point names.

Every source is mapped to the same names (Z-up ground frame, metres), which the CoM model,
the support polygon and the mode-switch detector use:

``pelvis`` (mid hip joint centres), ``l_/r_hip``, ``_knee``, ``_ankle`` (joint centres),
``_heel``, ``_toe`` (foot end points), and when tracked ``neck`` (C7 level), ``head_top``,
``l_/r_shoulder``, ``_elbow``, ``_wrist`` (joint centres), ``_hand`` (3rd metacarpal),
``l_/r_asis``, ``sacrum`` (pelvis landmarks, for the pelvis frame).

Marker files (C3D, TRC), whatever their marker set: the set's landmarks
(:mod:`devices.mocap.marker_sets`: Plug-in Gait, Helen Hayes, ISB/CAST names or a lab's own map)
give the keypoints. Hip joint centres from the ASIS/sacrum pelvis frame with Bell et al. (1990):
HJC = mid-ASIS + W (−0.19 x ± 0.36 y − 0.30 z), W the inter-ASIS distance (sacrum: the sacrum
marker, else the mid posterior iliac spines); knee and ankle centres from the set's joint
centres when present (model outputs such as ``LKJC``/``LFEO``, or the midpoint of the lateral
and medial markers), else the lateral marker moved medially along the pelvis' lateral axis by
5 cm (knee) or 3.5 cm (ankle); heel and toe from the calcaneus and forefoot landmarks (a
missing heel is placed 6 cm behind the ankle, at the toe's height); shoulder centre = the
acromion 5 cm down; elbow and wrist from their landmarks.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from devices.mocap.com import pelvis_rotation
from devices.mocap.trial import FloatArray

CANONICAL = (
    "pelvis",
    "l_hip",
    "r_hip",
    "l_knee",
    "r_knee",
    "l_ankle",
    "r_ankle",
    "l_heel",
    "r_heel",
    "l_toe",
    "r_toe",
    "neck",
    "head_top",
    "l_shoulder",
    "r_shoulder",
    "l_elbow",
    "r_elbow",
    "l_wrist",
    "r_wrist",
    "l_hand",
    "r_hand",
    "l_asis",
    "r_asis",
    "sacrum",
)

Keypoints = dict[str, FloatArray]


def _mostly_tracked(x: FloatArray | None) -> bool:
    return x is not None and float(np.isnan(x[..., 0]).mean()) < 0.5


def keypoints_from_landmarks(lm: Mapping[str, FloatArray]) -> Keypoints:
    """Canonical keypoints (T, 3) from a marker set's landmarks (module doc; landmark names in
    :mod:`devices.mocap.marker_sets`, which checks the needed ones are there)."""
    lasi, rasi = lm["l_asis"], lm["r_asis"]
    sacr = lm.get("sacrum")
    if sacr is None:
        sacr = 0.5 * (lm["l_psis"] + lm["r_psis"])
    kp: Keypoints = {"l_asis": lasi, "r_asis": rasi, "sacrum": sacr}
    rot = pelvis_rotation(kp)
    assert rot is not None
    x, y, z = rot[..., 0], rot[..., 1], rot[..., 2]
    width = np.linalg.norm(lasi - rasi, axis=-1, keepdims=True)
    mid = 0.5 * (lasi + rasi)
    for s, sign in (("l", 1.0), ("r", -1.0)):
        kp[f"{s}_hip"] = mid + width * (-0.19 * x + sign * 0.36 * y - 0.30 * z)
        knee = lm.get(f"{s}_knee_centre")
        if knee is None:
            knee = lm[f"{s}_knee_lat"] - sign * 0.05 * y
        ankle = lm.get(f"{s}_ankle_centre")
        if ankle is None:
            ankle = lm[f"{s}_ankle_lat"] - sign * 0.035 * y
        kp[f"{s}_knee"], kp[f"{s}_ankle"] = knee, ankle
        toe = lm[f"{s}_toe"]
        heel = lm.get(f"{s}_heel")
        if heel is None or not _mostly_tracked(heel):
            back = toe - ankle
            back[..., 2] = 0.0
            back = back / np.linalg.norm(back, axis=-1, keepdims=True)
            heel = ankle - 0.06 * back
            heel[..., 2] = toe[..., 2]
        kp[f"{s}_heel"], kp[f"{s}_toe"] = heel, toe
        arm = [lm.get(f"{s}_{m}") for m in ("shoulder", "elbow", "wrist")]
        if all(_mostly_tracked(a) for a in arm):
            shoulder, elbow, wrist = arm
            assert shoulder is not None and elbow is not None and wrist is not None
            kp[f"{s}_shoulder"] = shoulder - np.array([0.0, 0.0, 0.05])
            kp[f"{s}_elbow"] = elbow
            kp[f"{s}_wrist"] = wrist
    kp["pelvis"] = 0.5 * (kp["l_hip"] + kp["r_hip"])
    if "c7" in lm:
        kp["neck"] = lm["c7"]
    return kp


def frames(kp: Keypoints) -> list[dict[str, FloatArray]]:
    """Split (T, 3) keypoints into per-frame dicts name -> (3,)."""
    n = len(next(iter(kp.values())))
    return [{k: v[i] for k, v in kp.items()} for i in range(n)]


def quat_to_matrix(q: FloatArray) -> FloatArray:
    """Rotation matrices (..., 3, 3) from unit quaternions (..., 4) ordered (w, x, y, z)."""
    q = np.asarray(q, dtype=float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
            np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
            np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )


# Offsets (m, segment frame) of MVN's default body model (values of an MVNX null-pose
# <points> list): heel and toe tip, palm and top of head.
MVN_OFFSETS = {
    "heel": ("Foot", np.array([-0.036, 0.0, -0.085])),
    "toe": ("Toe", np.array([0.054, 0.0, -0.013])),
    "head_top": ("Head", np.array([0.0, 0.0, 0.17])),
}


def keypoints_from_mvn(
    positions: dict[str, FloatArray], quaternions: dict[str, FloatArray] | None = None
) -> Keypoints:
    """Canonical keypoints from Xsens MVN segment origins ((…, 3) m) and orientations.

    MVN segment origins are the proximal joints: UpperLeg = hip, LowerLeg = knee, Foot =
    ankle, Toe = ball of foot, UpperArm = shoulder, ForeArm = elbow, Hand = wrist, Neck = C7/T1,
    Pelvis = mid hips. Heel, toe tip, hand (palm, 8 cm along the hand) and head top use
    ``MVN_OFFSETS`` rotated by the segment orientation (world axes when none is given).
    """
    q = quaternions or {}

    def off(seg: str, v: FloatArray) -> FloatArray:
        base = positions[seg]
        if seg in q:
            return base + quat_to_matrix(q[seg]) @ v
        return base + v

    kp: Keypoints = {"pelvis": positions["Pelvis"]}
    for s, side, sign in (("l", "Left", 1.0), ("r", "Right", -1.0)):
        kp[f"{s}_hip"] = positions[f"{side}UpperLeg"]
        kp[f"{s}_knee"] = positions[f"{side}LowerLeg"]
        kp[f"{s}_ankle"] = positions[f"{side}Foot"]
        kp[f"{s}_heel"] = off(f"{side}Foot", MVN_OFFSETS["heel"][1])
        kp[f"{s}_toe"] = off(f"{side}Toe", MVN_OFFSETS["toe"][1])
        kp[f"{s}_shoulder"] = positions[f"{side}UpperArm"]
        kp[f"{s}_elbow"] = positions[f"{side}ForeArm"]
        kp[f"{s}_wrist"] = positions[f"{side}Hand"]
        kp[f"{s}_hand"] = off(f"{side}Hand", np.array([0.0, sign * 0.08, 0.0]))
    kp["neck"] = positions["Neck"]
    kp["head_top"] = off("Head", MVN_OFFSETS["head_top"][1])
    return kp
