"""BVH reader: hierarchy + motion parsed here, forward kinematics, Y-up → Z-up, metres.

BVH: each joint has an OFFSET from its parent (file units) and CHANNELS (positions for the
root, Euler rotations in degrees in the listed order, applied intrinsically: the local rotation
is R = R_c1 R_c2 R_c3 for channels c1 c2 c3). Global: T_j = T_parent · Trans(offset +
position channels) · R_j. End Sites are reported as ``<parent>_end``.

Ground frame: BVH is Y-up; points are mapped to Z-up by a +90° rotation about x,
(x, y, z)_Y-up → (x, −z, y)_Z-up (right-handed preserved); ``scale`` converts file units to
metres (1.0 for the CMU "scaled" files, whose unit is 1 m; 0.01 for cm files; CMU's original
0.056444 m per inch/ASF unit).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from devices.mocap.trial import FloatArray, MocapFileError, MocapTrial

Y_UP_TO_Z_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])


@dataclass
class _Joint:
    name: str
    parent: int
    offset: FloatArray
    channels: list[str] = field(default_factory=list)
    channel_start: int = 0


def _axis_rot(axis: str, deg: FloatArray) -> FloatArray:
    a = np.radians(deg)
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    if axis == "X":
        m = [[o, z, z], [z, c, -s], [z, s, c]]
    elif axis == "Y":
        m = [[c, z, s], [z, o, z], [-s, z, c]]
    else:
        m = [[c, -s, z], [s, c, z], [z, z, o]]
    return np.moveaxis(np.array(m), [0, 1], [-2, -1])


class _BvhSyntaxError(ValueError):
    """Where the text stops being BVH (the caller adds the file name)."""


def parse_bvh(text: str) -> tuple[list[_Joint], FloatArray, float]:
    """Joints (hierarchy order), motion (T, n_channels) and frame time (s).

    Raises ValueError (one line: what is wrong) when the text is not a BVH file."""
    tokens = text.split()
    if not tokens or tokens[0] != "HIERARCHY":
        raise _BvhSyntaxError("it does not start with HIERARCHY")
    i = 0
    joints: list[_Joint] = []
    stack: list[int] = []
    n_channels = 0
    pending: _Joint | None = None

    def need(k: int, what: str) -> None:
        if i + k >= len(tokens):
            raise _BvhSyntaxError(f"it ends inside {what}")

    try:
        while i < len(tokens):
            tok = tokens[i]
            if tok in ("ROOT", "JOINT"):
                need(1, tok)
                pending = _Joint(tokens[i + 1], stack[-1] if stack else -1, np.zeros(3))
                i += 2
            elif tok == "End":
                if not stack:
                    raise _BvhSyntaxError("an End Site lies outside any joint")
                parent = stack[-1]
                pending = _Joint(joints[parent].name + "_end", parent, np.zeros(3))
                i += 2
            elif tok == "{":
                if pending is None:
                    raise _BvhSyntaxError("a '{' opens no joint")
                joints.append(pending)
                stack.append(len(joints) - 1)
                pending = None
                i += 1
            elif tok == "}":
                if not stack:
                    raise _BvhSyntaxError("a '}' closes no joint")
                stack.pop()
                i += 1
            elif tok == "OFFSET":
                need(3, "an OFFSET")
                if pending is None and not stack:
                    raise _BvhSyntaxError("an OFFSET lies outside any joint")
                target = pending if pending is not None else joints[stack[-1]]
                target.offset = np.array([float(t) for t in tokens[i + 1 : i + 4]])
                i += 4
            elif tok == "CHANNELS":
                need(1, "CHANNELS")
                if not stack:
                    raise _BvhSyntaxError("CHANNELS lie outside any joint")
                n = int(tokens[i + 1])
                j = joints[stack[-1]]
                j.channels = tokens[i + 2 : i + 2 + n]
                bad = [c for c in j.channels if c[1:] not in ("position", "rotation")]
                if len(j.channels) != n or bad:
                    raise _BvhSyntaxError(f"joint {j.name} has malformed CHANNELS")
                j.channel_start = n_channels
                n_channels += n
                i += 2 + n
            elif tok == "MOTION":
                break
            else:
                i += 1
        if not joints or stack:
            raise _BvhSyntaxError("its HIERARCHY is empty or unclosed")
        if tokens[i + 1 : i + 2] != ["Frames:"] or tokens[i + 3 : i + 5] != ["Frame", "Time:"]:
            raise _BvhSyntaxError("MOTION is not followed by 'Frames: N' and 'Frame Time: dt'")
        n_frames = int(tokens[i + 2])
        frame_time = float(tokens[i + 5])
    except IndexError:
        raise _BvhSyntaxError("it ends before the MOTION section") from None
    if n_frames <= 0 or not frame_time > 0:
        raise _BvhSyntaxError(f"Frames {n_frames} and Frame Time {frame_time} must be > 0")
    values = tokens[i + 6 :]
    if len(values) != n_frames * n_channels:
        raise _BvhSyntaxError(
            f"it has {len(values)} motion values, {n_frames} frames x {n_channels} channels "
            "expected (truncated?)"
        )
    return joints, np.array(values, dtype=float).reshape(n_frames, n_channels), frame_time


def forward_kinematics(
    joints: list[_Joint], motion: FloatArray
) -> tuple[dict[str, FloatArray], dict[str, FloatArray]]:
    """Global positions (T, 3) and rotations (T, 3, 3) of every joint, file frame and units."""
    n = len(motion)
    pos: list[FloatArray] = []
    rot: list[FloatArray] = []
    for j in joints:
        local_t = np.tile(j.offset, (n, 1))
        local_r = np.tile(np.eye(3), (n, 1, 1))
        for k, ch in enumerate(j.channels):
            v = motion[:, j.channel_start + k]
            if ch.endswith("position"):
                local_t[:, "XYZ".index(ch[0])] += v
            else:
                local_r = local_r @ _axis_rot(ch[0], v)
        if j.parent < 0:
            pos.append(local_t)
            rot.append(local_r)
        else:
            pr, pp = rot[j.parent], pos[j.parent]
            pos.append(pp + np.einsum("tij,tj->ti", pr, local_t))
            rot.append(pr @ local_r)
    return {j.name: p for j, p in zip(joints, pos, strict=True)}, {
        j.name: r for j, r in zip(joints, rot, strict=True)
    }


def read_bvh(path: str | Path, scale: float = 1.0) -> MocapTrial:
    """Read a BVH file into a MocapTrial of joint positions (m, Z-up ground frame).

    Raises :class:`MocapFileError` (one line) when the file is not BVH."""
    p = Path(path)
    try:
        joints, motion, frame_time = parse_bvh(p.read_text(encoding="utf-8"))
    except UnicodeDecodeError:
        raise MocapFileError(f"{p}: not a BVH file (binary, not text)") from None
    except ValueError as e:  # a syntax error, or a number that is not one
        raise MocapFileError(f"{p}: not a BVH file: {e}") from None
    positions, _ = forward_kinematics(joints, motion)
    points = {k: (v @ Y_UP_TO_Z_UP.T) * scale for k, v in positions.items()}
    rate = 1.0 / frame_time
    return MocapTrial(
        time=np.arange(len(motion), dtype=np.float64) * frame_time,
        points=points,
        rate=rate,
        source=str(path),
    )


def keypoints_from_cmu_bvh(trial: MocapTrial) -> dict[str, FloatArray]:
    """Canonical keypoints from the CMU/cgspeed skeleton's joints (Hips, LeftHip, …).

    Joint positions are joint centres. The heel (absent) is the ankle moved 6 cm back along
    the horizontal ankle→toe direction, at the toe-end's height; ``toe`` is the toe End Site.
    ``hand`` is the LFingers/RFingers joint (finger base); ``head_top`` the Head End Site.
    """
    need = [f"{side}{j}" for side in ("Left", "Right") for j in ("Hip", "Knee", "Ankle")]
    need += [f"{side}{j}" for side in ("Left", "Right") for j in ("Toe_end", "Shoulder")]
    need += [f"{side}{j}" for side in ("Left", "Right") for j in ("Elbow", "Wrist")]
    need += ["LFingers", "RFingers", "Neck", "Head_end"]
    absent = [j for j in need if j not in trial.points]
    if absent:
        raise MocapFileError(
            f"{trial.source}: the BVH skeleton lacks {', '.join(absent[:6])}"
            f"{' …' if len(absent) > 6 else ''} (the CMU/cgspeed joint names are expected)"
        )
    p = trial.points
    kp: dict[str, FloatArray] = {}
    for s, side, c in (("l", "Left", "L"), ("r", "Right", "R")):
        kp[f"{s}_hip"] = p[f"{side}Hip"]
        kp[f"{s}_knee"] = p[f"{side}Knee"]
        kp[f"{s}_ankle"] = p[f"{side}Ankle"]
        toe = p[f"{side}Toe_end"]
        fwd = toe - p[f"{side}Ankle"]
        fwd[:, 2] = 0.0
        fwd /= np.linalg.norm(fwd, axis=1, keepdims=True)
        heel = p[f"{side}Ankle"] - 0.06 * fwd
        heel[:, 2] = toe[:, 2]
        kp[f"{s}_heel"], kp[f"{s}_toe"] = heel, toe
        kp[f"{s}_shoulder"] = p[f"{side}Shoulder"]
        kp[f"{s}_elbow"] = p[f"{side}Elbow"]
        kp[f"{s}_wrist"] = p[f"{side}Wrist"]
        kp[f"{s}_hand"] = p[f"{c}Fingers"]
    kp["pelvis"] = 0.5 * (kp["l_hip"] + kp["r_hip"])
    kp["neck"] = p["Neck"]
    kp["head_top"] = p["Head_end"]
    return kp
