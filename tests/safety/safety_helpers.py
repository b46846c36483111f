"""Shared helpers of the safety tests: a robot core driven through the real validation and the
safety supervisor, in process (no bus), on the simulation clock."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from hitl import messages as m
from hitl.commands import (
    BaseWrenchCommand,
    Command,
    Mode,
    ModeCommand,
    PoseCommand,
    StiffnessCommand,
)
from hitl.validation import CommandIntake, IntakeLimits, encode_command
from robot_side.core import RobotConfig, RobotCore, rot_to_quat, rot_z
from robot_side.safety import SafetyConfig, SafetySupervisor

A_LIN = 1.0  # m/s², the default base acceleration limit (LimitsConfig.base_accel[0])
ACTUATOR_SETTLE = 0.025
"""s for the simulated base's velocity actuator to follow a command that has reached 0 to
within 1 mm/s: 5 time constants of m_eff/kv ≈ 5 ms (sim/models/moca.xml)."""
STOPPED = 1e-3  # m/s: "the base has stopped"


@dataclass
class Rig:
    """RobotCore + CommandIntake (robot clock, stale after the timeout) + SafetySupervisor."""

    core: RobotCore
    intake: CommandIntake
    safety: SafetySupervisor
    seq: dict[tuple[str, str], int] = field(default_factory=dict)

    @classmethod
    def make(cls, scene: str = "empty", safety: SafetyConfig | None = None, **kw) -> Rig:
        core = RobotCore(RobotConfig(scene=scene, **kw))
        intake = CommandIntake(
            limits=IntakeLimits(stale_after=core.cfg.command_timeout), clock=lambda: core.time
        )
        return cls(core, intake, SafetySupervisor(core, safety, intake))

    def send(self, command: Command, source: str = "operator") -> bool:
        """Encode ``command`` as on the wire and take it through intake and supervisor;
        returns whether the intake accepted it."""
        stream, msg = encode_command(command)
        k = (stream, source)
        self.seq[k] = self.seq.get(k, 0) + 1
        cmd = self.intake.accept(stream, m.encode(msg), m.encode_attachment(self.seq[k], source))
        if cmd is None:
            return False
        self.safety.take(cmd, source)
        return True

    def tick(self, n: int = 1) -> None:
        for _ in range(n):
            self.safety.step()
            self.core.tick()

    def ee_in_base(self) -> np.ndarray:
        s = self.core.snapshot()
        return rot_z(s.q[2]).T @ (s.ee_pos - np.array([s.q[0], s.q[1], 0.0]))


class Teleop:
    """An operator script: manipulation, EE target moving with the base at ``v`` m/s along
    world x (base driven by a direct base torque D v), stiffness ``k``; 100 Hz."""

    def __init__(self, rig: Rig, v: float = 0.25, k: float = 1500.0, source: str = "operator"):
        s = rig.core.snapshot()
        self.rig, self.v, self.source = rig, v, source
        self.p0, self.q0, self.t0 = s.ee_pos.copy(), rot_to_quat(s.ee_rot), s.t
        self.K = np.diag([k, k, k, 50.0, 50.0, 50.0])

    def commands(self, t: float) -> list[Command]:
        p = self.p0 + np.array([self.v * (t - self.t0), 0.0, 0.0])
        return [
            PoseCommand(p, self.q0, t),
            BaseWrenchCommand(np.array([104.0 * self.v, 0.0]), 0.0, t),
            StiffnessCommand(self.K, t),
        ]

    def start(self) -> None:
        self.rig.send(ModeCommand(Mode.MANIPULATION, "test", self.rig.core.time), self.source)

    def run(self, seconds: float) -> None:
        """Publish every 10 ms of robot time for ``seconds``, ticking the robot."""
        rig = self.rig
        for k in range(int(round(seconds * 1000))):
            if k % 10 == 0:
                for c in self.commands(rig.core.time):
                    rig.send(c, self.source)
            rig.tick()
