"""Synthetic operator: an articulated standing body in MuJoCo (``assets/operator.xml``).

Two box feet on the floor, legs (hip pitch/roll, knee, ankle pitch/roll), pelvis (free root),
torso (lumbar pitch/roll) with head, arms (shoulder flexion/abduction, elbow); every hinge is
held by a position servo. Segment masses follow Dempster (via Winter 2009), not de Leva, and
the capsules' CoMs are at their mid-length: the estimator's segment model is *not* the ground
truth's.

A script of :class:`Phase` targets (smoothly ramped, cosine) drives the posture:
``lean`` (rad, whole-body pitch about the ankles beyond the quiet-stance ``neutral_lean``,
+ forward: ankle pitch = −(neutral_lean + lean)),
``shift`` (rad, lateral weight shift, + left: hip roll = −shift, ankle roll = +shift),
``trunk`` (rad, lumbar pitch, + forward), ``r_arm``/``l_arm`` (rad, shoulder flexion,
+ forward/up). A seeded sway (sum of two sinusoids per axis, 0.1–0.6 Hz, ~3 mrad) is added
to lean and shift; everything is deterministic given the seed.

Ground truth: the physical CoP is the normal-force-weighted mean of the foot–floor contact
points, p = Σ f_n,i p_i / Σ f_n,i (exact for a horizontal floor), from ``mj_contactForce``;
the true CoM is MuJoCo's subtree CoM. Frames (80 Hz by default) carry the sites as canonical
keypoints (m, Z-up ground frame).
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

from devices.mocap.keypoints import CANONICAL
from devices.mocap.trial import FloatArray

MODEL_PATH = Path(__file__).parent / "assets" / "operator.xml"
SITES = CANONICAL[: CANONICAL.index("r_hand") + 1]
"""The operator model's keypoint sites: the canonical keypoints from the pelvis to the hands
(devices/mocap/keypoints.py; the model has no pelvis landmarks)."""
FOOT_HALF_WIDTH = 0.045
"""Half width (m) of the model's foot boxes; heel/toe sites are at the boxes' ends."""


@dataclass(frozen=True, slots=True)
class Phase:
    """Hold ``targets`` for ``duration`` s, reached by a cosine ramp over the first ``ramp`` s."""

    duration: float
    ramp: float = 1.0
    lean: float = 0.0
    shift: float = 0.0
    trunk: float = 0.0
    r_arm: float = 0.0
    l_arm: float = 0.0
    name: str = ""


def lean_script() -> list[Phase]:
    """Stand, lean forward, back, left and right (quasi-static: 1.5–1.6 s ramps, 2 s holds).

    Each lean takes the physical CoP out of the default dead-zone (50 % of the support
    polygon's area) and keeps it 1 cm or more inside the feet (measured over the holds, seed 0):
    forward 0.12 rad puts it 14 mm (at least 11 mm) past the dead-zone's front edge; back
    −0.08 rad 19 mm (15) past its back edge; a lateral shift of ±0.14 rad (nearly all the
    weight on one foot) 6–8 mm (3) past its side. Larger leans tip the model over (0.15 rad
    forward, 0.16 rad sideways).
    """
    return [
        Phase(2.0, 0.5, name="stand"),
        Phase(3.5, 1.5, lean=0.12, name="forward"),
        Phase(3.0, 1.5, name="stand"),
        Phase(3.5, 1.5, lean=-0.08, name="back"),
        Phase(3.0, 1.5, name="stand"),
        Phase(3.6, 1.6, shift=0.14, name="left"),
        Phase(3.0, 1.5, name="stand"),
        Phase(3.6, 1.6, shift=-0.14, name="right"),
        Phase(3.0, 1.5, name="stand"),
    ]


def arm_script() -> list[Phase]:
    """Mode-switch gestures: right arm up, right down alone, right up, left up, both down."""
    return [
        Phase(1.5, 0.5, name="stand"),
        Phase(2.0, 0.8, r_arm=1.4, name="right up"),
        Phase(2.0, 0.8, name="right down alone"),
        Phase(2.0, 0.8, r_arm=1.4, name="right up again"),
        Phase(2.0, 0.8, r_arm=1.4, l_arm=1.4, name="left up too"),
        Phase(2.5, 0.8, name="both down"),
    ]


@dataclass(slots=True)
class SyntheticFrame:
    """t s; keypoints name -> (3,) m; cop (2,) m physical CoP; com (3,) m true CoM;
    normal_force N (total); phase name."""

    t: float
    keypoints: dict[str, FloatArray]
    cop: FloatArray
    com: FloatArray
    normal_force: float
    phase: str


@dataclass
class SyntheticOperator:
    """The MuJoCo operator (module doc). Iterate ``frames()`` for the scripted run."""

    script: list[Phase] = field(default_factory=lean_script)
    seed: int = 0
    rate: float = 80.0
    sway_amplitude: float = 0.003
    settle: float = 0.5
    neutral_lean: float = 0.045
    """rad: quiet-stance forward lean, so the CoP sits ~4.5 cm in front of the ankles."""

    def __post_init__(self) -> None:
        self.model = mujoco.MjModel.from_xml_path(str(MODEL_PATH))
        self.data = mujoco.MjData(self.model)
        rng = np.random.default_rng(self.seed)
        self._sway = [(rng.uniform(0.1, 0.6, 2), rng.uniform(0, 2 * math.pi, 2)) for _ in range(2)]
        self._site = {n: self.model.site(n).id for n in SITES}
        self._act = {self.model.actuator(i).name: i for i in range(self.model.nu)}
        self._feet = {self.model.geom("l_foot").id, self.model.geom("r_foot").id}
        self._floor = self.model.geom("floor").id
        self._pelvis = self.model.body("pelvis").id
        self.duration = self.settle + sum(p.duration for p in self.script)

    def _targets(self, t: float) -> tuple[Phase, dict[str, float]]:
        keys = ("lean", "shift", "trunk", "r_arm", "l_arm")
        prev = {k: 0.0 for k in keys}
        t_rel = t - self.settle
        start = 0.0
        phase = self.script[0]
        for phase in self.script:
            if t_rel < start + phase.duration or phase is self.script[-1]:
                s = 1.0 if phase.ramp <= 0 else min(1.0, max(0.0, (t_rel - start) / phase.ramp))
                w = 0.5 - 0.5 * math.cos(math.pi * s)
                return phase, {k: prev[k] + w * (getattr(phase, k) - prev[k]) for k in keys}
            prev = {k: getattr(phase, k) for k in keys}
            start += phase.duration
        return phase, prev

    def _apply(self, t: float) -> str:
        phase, g = self._targets(t)
        sway = []
        for freqs, phases in self._sway:
            sway.append(self.sway_amplitude * 0.5 * sum(np.sin(2 * np.pi * freqs * t + phases)))
        lean = self.neutral_lean + g["lean"] + sway[0]
        shift = g["shift"] + sway[1]
        ctrl = self.data.ctrl
        a = self._act
        for s in ("l", "r"):
            ctrl[a[f"{s}_ankle_pitch"]] = -lean
            ctrl[a[f"{s}_hip_pitch"]] = 0.0
            ctrl[a[f"{s}_knee"]] = 0.0
            ctrl[a[f"{s}_hip_roll"]] = -shift
            ctrl[a[f"{s}_ankle_roll"]] = shift
            ctrl[a[f"{s}_shoulder_flex"]] = g[f"{s}_arm"]
            ctrl[a[f"{s}_shoulder_abd"]] = 0.05
            ctrl[a[f"{s}_elbow"]] = 0.1
        ctrl[a["lumbar_pitch"]] = g["trunk"]
        ctrl[a["lumbar_roll"]] = 0.0
        return phase.name

    def physical_cop(self) -> tuple[FloatArray, float]:
        """CoP (2,) m from the foot–floor contact normal forces, and their sum (N)."""
        f6 = np.zeros(6)
        total = 0.0
        acc = np.zeros(2)
        for i in range(self.data.ncon):
            c = self.data.contact[i]
            if not (
                {int(c.geom1), int(c.geom2)} & self._feet and self._floor in (c.geom1, c.geom2)
            ):
                continue
            mujoco.mj_contactForce(self.model, self.data, i, f6)
            fn = float(f6[0])
            total += fn
            acc += fn * c.pos[:2]
        return (acc / total if total > 0 else np.full(2, np.nan)), total

    def frames(self) -> Iterator[SyntheticFrame]:
        """Run the script, yielding a frame every 1/rate s (after the settle time)."""
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        n_sub = max(1, round(1.0 / (self.rate * m.opt.timestep)))
        n_frames = int(self.duration * self.rate)
        name = ""
        for _ in range(n_frames):
            for _ in range(n_sub):
                name = self._apply(d.time)
                mujoco.mj_step(m, d)
            if d.time < self.settle:
                continue
            cop, fn = self.physical_cop()
            kp = {n: d.site_xpos[i].copy() for n, i in self._site.items()}
            yield SyntheticFrame(
                t=d.time - self.settle,
                keypoints=kp,
                cop=cop,
                com=d.subtree_com[self._pelvis].copy(),
                normal_force=fn,
                phase=name,
            )
