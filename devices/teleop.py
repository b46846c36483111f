"""The thesis' loco-manipulation interface as one operator device (§4.2.1, Fig. 4.18).

It composes a motion-capture device (CoP locomotion, the arm-gesture mode switch, the right
hand's displacement in the shoulder frame), an optional EMG device (tele-impedance stiffness)
and the manipulation-mode motion planner:

* at start it requests ``locomotion`` (the operator stands with the arms at the sides);
* in locomotion it forwards the CoP virtual torques (``base_wrench``) and nothing else: the
  robot's arm is held by its own decoupled soft impedance;
* on the switch to manipulation (right hand out of the mode-switch cylinder) it starts the
  :class:`~devices.emg.planner.HandMotionPlanner` from the hand position and the robot's EE
  pose at that moment (the operator's feedback), then sends EE targets (``pose``) and, with an
  EMG device, the tele-impedance stiffness (``stiffness``);
* on the switch back it stops the planner and returns to locomotion.

The shoulder frame Σ_S (x forward, y left, z up, the operator's heading) is mapped to the world
by the robot base's yaw at the switch, so "forward" for the operator is the robot's forward.
The tele-impedance stiffness is expressed in the same frame, continuously: at every poll the
EMG device's stiffness frame is set to the rotation the planner uses (the base yaw at the
switch while in manipulation, the current base yaw otherwise), so after a locomotion phase
that turned the base the stiffness ellipsoid turns with the operator's "forward" too.
"""

from __future__ import annotations

import numpy as np

from devices.base import Device, DeviceOutput
from devices.emg.device import EmgDevice
from devices.emg.planner import HandMotionPlanner
from devices.emg.stiffness import rotation_z
from hitl.commands import Mode, ModeCommand
from hitl.streams import command_types


class TeleopOperator(Device):
    """Mocap (+ EMG) + motion planner. ``observe`` receives the robot's EE pose feedback."""

    name = "teleop"
    output_streams = command_types("base_wrench", "mode", "pose", "twist", "stiffness")

    def __init__(
        self, mocap: Device, emg: Device | None = None, planner: HandMotionPlanner | None = None
    ) -> None:
        super().__init__()
        self.mocap = mocap
        self.emg = emg
        self.planner = planner or HandMotionPlanner()
        self.mode = Mode.LOCOMOTION
        self._started = False
        self._ee: tuple[np.ndarray, np.ndarray] | None = None
        self._base_yaw = 0.0

    def connect(self) -> None:
        self.mocap.connect()
        if self.emg is not None:
            self.emg.connect()
        super().connect()

    def disconnect(self) -> None:
        self.mocap.disconnect()
        if self.emg is not None:
            self.emg.disconnect()
        super().disconnect()

    @property
    def finished(self) -> bool:
        return self.mocap.finished

    def observe(self, ee_pos: np.ndarray, ee_quat: np.ndarray) -> None:
        self._ee = (np.asarray(ee_pos, float).copy(), np.asarray(ee_quat, float).copy())

    def observe_base(self, x: float, y: float, yaw: float) -> None:
        self._base_yaw = float(yaw)

    def world_frame(self) -> np.ndarray:
        """world ← Σ_S: the planner's rotation while it runs, else the base's current yaw
        (the one the planner will take at the next switch)."""
        return self.planner.R_ws if self.planner.active else rotation_z(self._base_yaw)

    def _enter_manipulation(self) -> bool:
        hand = getattr(self.mocap, "hand_in_shoulder", None)
        if hand is None or self._ee is None or not np.all(np.isfinite(hand)):
            self._reject("manipulation_without_hand_or_feedback")
            return False
        self.planner.R_ws = rotation_z(self._base_yaw)
        self.planner.start(hand, self._ee[0], self._ee[1])
        return True

    def poll(self, t: float) -> list[DeviceOutput]:
        out: list[DeviceOutput] = []
        if not self._started:
            out.append(DeviceOutput("mode", ModeCommand(Mode.LOCOMOTION, "operator standing", t)))
            self._started = True
        for o in self.mocap.poll(t):
            if o.stream == "mode":
                assert isinstance(o.command, ModeCommand)
                if o.command.mode is Mode.MANIPULATION and not self._enter_manipulation():
                    continue
                if o.command.mode is Mode.LOCOMOTION:
                    self.planner.stop()
                self.mode = o.command.mode
                out.append(o)
            elif o.stream == "base_wrench" and self.mode is Mode.LOCOMOTION:
                out.append(o)
        if isinstance(self.emg, EmgDevice):
            self.emg.set_world_frame(self.world_frame())
        emg_out = self.emg.poll(t) if self.emg is not None else []
        if self.mode is Mode.MANIPULATION:
            hand = getattr(self.mocap, "hand_in_shoulder", None)
            if hand is not None and self.planner.active:
                out.append(DeviceOutput("pose", self.planner.target(hand, t)))
                out.append(DeviceOutput("twist", self.planner.twist(t)))
            out.extend(emg_out[-1:])  # the newest stiffness; older ones are superseded
        for k, v in self.mocap.rejected.items():
            self.rejected[f"mocap_{k}"] = v
        return out
