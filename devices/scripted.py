"""The spine's synthetic operator: a scripted EE path, base motion and stiffness profile.

The default script is the 20 s demo scenario (times from the first poll):

* 0–1 s: switch to manipulation, hold;
* 1–9 s: the EE target moves 1 m forward (+x world, minimum-jerk) and the base is driven with
  it: a direct base virtual torque τ = D_adm · v_path(t) (Eq. 2.17 in steady state) so the
  base drives 1 m while the arm keeps its posture;
* 9–14 s: the EE target reaches a point on the table (``reach`` offset from the start pose);
* 14–20 s: the stiffness along x goes from soft (200 N/m) to stiff (2000 N/m); y, z 800 N/m.

Targets are relative to the robot's EE pose when the script starts, which the operator sees
in the robot's feedback (:meth:`observe`). With each pose goes the target's twist, the
analytic derivative of the path (the feed-forward ẋ_d of Eq. 2.19).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from devices.base import Device, DeviceOutput
from hitl.commands import (
    BaseWrenchCommand,
    Mode,
    ModeCommand,
    PoseCommand,
    StiffnessCommand,
    TwistCommand,
)
from hitl.profiles import min_jerk
from hitl.streams import command_types

__all__ = ["DemoScript", "ScriptedOperator", "min_jerk"]


@dataclass(kw_only=True)
class DemoScript:
    """Parameters of the scripted scenario (m, s, N/m)."""

    drive: float = 1.0
    drive_start: float = 1.0
    drive_end: float = 9.0
    reach: tuple[float, float, float] = (0.30, 0.0, -0.13)
    reach_start: float = 9.0
    reach_end: float = 14.0
    k_start: float = 14.0
    k_end: float = 20.0
    k_soft: float = 200.0
    k_stiff: float = 2000.0
    k_lateral: float = 800.0
    k_rot: float = 50.0
    base_damping: float = 104.0  # D_adm x (N s/m): base torque = D v for the path velocity
    duration: float = 20.0
    extra: dict[str, float] = field(default_factory=dict)


class ScriptedOperator(Device):
    """Synthetic source of the spine: publishes pose, twist, base_wrench, stiffness and mode."""

    name = "scripted"
    output_streams = command_types("pose", "twist", "base_wrench", "stiffness", "mode")

    def __init__(
        self,
        script: DemoScript | None = None,
        ee_start: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> None:
        super().__init__()
        self.script = script or DemoScript()
        self._p0: np.ndarray | None = None
        self._q0: np.ndarray | None = None
        if ee_start is not None:
            self._p0, self._q0 = np.asarray(ee_start[0], float), np.asarray(ee_start[1], float)
        self._t0: float | None = None
        self._mode_sent = False
        self._done = False

    def observe(self, ee_pos: np.ndarray, ee_quat: np.ndarray) -> None:
        if self._p0 is None:
            self._p0, self._q0 = ee_pos.copy(), ee_quat.copy()

    @property
    def finished(self) -> bool:
        return self._done

    def target(self, tau: float) -> tuple[np.ndarray, float]:
        """(EE target position, base path velocity along x) at script time tau (s)."""
        p, _, v_base = self.target_motion(tau)
        return p, v_base

    def target_motion(self, tau: float) -> tuple[np.ndarray, np.ndarray, float]:
        """(EE target position (m), its velocity (m/s), base path velocity along x (m/s)) at
        script time tau (s), world frame."""
        sc = self.script
        assert self._p0 is not None
        dur = sc.drive_end - sc.drive_start
        dur_r = sc.reach_end - sc.reach_start
        s_d, v_d = min_jerk((tau - sc.drive_start) / dur)
        s_r, v_r = min_jerk((tau - sc.reach_start) / dur_r)
        reach = np.asarray(sc.reach)
        p = self._p0 + np.array([sc.drive * s_d, 0.0, 0.0]) + s_r * reach
        v = np.array([sc.drive * v_d / dur, 0.0, 0.0]) + (v_r / dur_r) * reach
        return p, v, sc.drive * v_d / dur

    def stiffness(self, tau: float) -> np.ndarray:
        sc = self.script
        s, _ = min_jerk((tau - sc.k_start) / (sc.k_end - sc.k_start))
        kx = sc.k_soft + s * (sc.k_stiff - sc.k_soft)
        return np.diag([kx, sc.k_lateral, sc.k_lateral, sc.k_rot, sc.k_rot, sc.k_rot])

    def poll(self, t: float) -> list[DeviceOutput]:
        if self._p0 is None or self._q0 is None:
            return []  # waiting for the robot's first feedback
        if self._t0 is None:
            self._t0 = t
        tau = t - self._t0
        out: list[DeviceOutput] = []
        if not self._mode_sent:
            out.append(DeviceOutput("mode", ModeCommand(Mode.MANIPULATION, "script start")))
            self._mode_sent = True
        p, v, v_base = self.target_motion(tau)
        out.append(DeviceOutput("pose", PoseCommand(p, self._q0.copy())))
        out.append(DeviceOutput("twist", TwistCommand(v, np.zeros(3))))
        out.append(
            DeviceOutput(
                "base_wrench", BaseWrenchCommand(np.array([self.script.base_damping * v_base, 0.0]))
            )
        )
        out.append(DeviceOutput("stiffness", StiffnessCommand(self.stiffness(tau))))
        if tau >= self.script.duration:
            self._done = True
        return out
