"""Motion-capture devices: replay (C3D/TRC/BVH/MVNX), synthetic (MuJoCo operator), live (Xsens).

Each ``poll(t)`` runs the frames that arrived up to operator time t (s) through the
:class:`~devices.mocap.cop.CopPipeline` and the
:class:`~devices.mocap.mode_switch.ModeSwitchDetector`, and returns:

- ``"base_wrench"``: one :class:`~hitl.commands.BaseWrenchCommand` (the latest frame's τ_v^vir
  in the robot base frame, N; torque_z = 0: yaw is not driven by the CoP) when frames arrived;
- ``"mode"``: every :class:`~hitl.commands.ModeCommand` event (never dropped).

``hand_in_shoulder`` exposes the right hand's displacement in the right-shoulder frame Σ_S
(m) for the manipulation-mode motion planner; ``last_result`` the latest CopResult.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np

from devices.base import Device, DeviceError, DeviceOutput
from devices.mocap.cop import CopConfig, CopPipeline, CopResult
from devices.mocap.keypoints import keypoints_from_mvn
from devices.mocap.marker_sets import MarkerSet
from devices.mocap.mode_switch import ModeSwitchConfig, ModeSwitchDetector
from devices.mocap.sources import Format, load_trial
from devices.mocap.synthetic import (
    FOOT_HALF_WIDTH,
    Phase,
    SyntheticFrame,
    SyntheticOperator,
    arm_script,
    lean_script,
)
from devices.mocap.trial import FloatArray
from devices.mocap.xsens_stream import DEFAULT_PORT, MvnCom, MvnPose, MvnReceiver
from hitl.commands import BaseWrenchCommand

OUTPUT_STREAMS = {"base_wrench": "BaseWrenchCommand", "mode": "ModeCommand"}


class _MocapDevice(Device):
    """Shared pipeline + mode detection; subclasses feed ``_process``."""

    output_streams = OUTPUT_STREAMS

    def __init__(self, config: CopConfig, mode_config: ModeSwitchConfig | None) -> None:
        super().__init__()
        self.config = config
        self.mode_config = mode_config
        self._reset_pipeline()

    def _reset_pipeline(self) -> None:
        self.pipeline = CopPipeline(self.config)
        self.modes = ModeSwitchDetector(self.mode_config)
        self.last_result: CopResult | None = None
        self._last_keypoints: dict[str, FloatArray] | None = None

    @property
    def hand_in_shoulder(self) -> FloatArray | None:
        """Right hand in the right-shoulder frame Σ_S (x fwd, y left, z up), m."""
        return self.modes.hand_in_shoulder

    def _process(self, t_frame: float, kp: dict[str, FloatArray], stamp: float) -> list:
        self._last_keypoints = kp
        try:
            result = self.pipeline.update(t_frame, kp)
        except ValueError:
            self._reject("missing keypoints")
            return []
        if not result.valid:
            self._reject("missing keypoints")
        self.last_result = result
        events = self.modes.update(t_frame, kp, result.heading)
        return [DeviceOutput("mode", type(e)(e.mode, e.reason, stamp)) for e in events]

    def _wrench(self, stamp: float) -> list[DeviceOutput]:
        if self.last_result is None:
            return []
        cmd = BaseWrenchCommand(force=self.last_result.tau_base.copy(), torque_z=0.0, stamp=stamp)
        return [DeviceOutput("base_wrench", cmd)]


class MocapReplay(_MocapDevice):
    """Replays a C3D/TRC/BVH/MVNX file in real time from the first ``poll`` (``speed`` × time).

    ``markers``: the marker set of a C3D/TRC file (a MarkerSet or a TOML map's path; None:
    detected from the labels). A file that cannot be used raises
    :class:`~devices.mocap.trial.MocapFileError` (one line) here, before any connection."""

    name = "mocap_replay"

    def __init__(
        self,
        path: str | Path,
        format: Format | None = None,  # noqa: A002 - the CLI's flag name
        *,
        config: CopConfig | None = None,
        mode_config: ModeSwitchConfig | None = None,
        speed: float = 1.0,
        markers: MarkerSet | str | Path | None = None,
    ) -> None:
        self.path = Path(path)
        self.format = format
        self.speed = speed
        self.trial, self.keypoints, cfg = load_trial(path, format, config, markers)
        super().__init__(cfg, mode_config)
        self._i = 0
        self._t0: float | None = None

    def connect(self) -> None:
        if not self.path.exists():
            raise DeviceError(f"{self.path} not found")
        self._reset_pipeline()
        self._i, self._t0 = 0, None
        super().connect()

    @property
    def finished(self) -> bool:
        return self._i >= self.trial.n_frames

    def poll(self, t: float) -> list[DeviceOutput]:
        if self._t0 is None:
            self._t0 = t
        t_file = (t - self._t0) * self.speed
        out: list[DeviceOutput] = []
        processed = False
        while self._i < self.trial.n_frames and self.trial.time[self._i] <= t_file + 1e-9:
            i = self._i
            kp = {k: v[i] for k, v in self.keypoints.items()}
            out += self._process(float(self.trial.time[i]), kp, t)
            self._i += 1
            processed = True
        return out + (self._wrench(t) if processed else [])


class MocapSynthetic(_MocapDevice):
    """The MuJoCo synthetic operator (:mod:`devices.mocap.synthetic`) as a device.

    script: "lean" | "arms" | a list of Phase. ``last_frame`` holds the ground truth
    (physical CoP, true CoM) of the latest frame.
    """

    name = "mocap_synthetic"

    def __init__(
        self,
        script: str | list[Phase] = "lean",
        *,
        seed: int = 0,
        rate: float = 80.0,
        config: CopConfig | None = None,
        mode_config: ModeSwitchConfig | None = None,
    ) -> None:
        if isinstance(script, str):
            scripts = {"lean": lean_script, "arms": arm_script}
            if script not in scripts:
                raise DeviceError(f"unknown synthetic script {script!r}")
            script = scripts[script]()
        self.script = script
        self.seed = seed
        self.rate = rate
        cfg = config or CopConfig(rate=rate, toe_extension=0.0, foot_half_width=FOOT_HALF_WIDTH)
        super().__init__(cfg, mode_config)
        self._frames: Iterator[SyntheticFrame] | None = None
        self._next: SyntheticFrame | None = None
        self._done = False
        self._t0: float | None = None
        self.last_frame: SyntheticFrame | None = None

    def connect(self) -> None:
        self.operator = SyntheticOperator(self.script, seed=self.seed, rate=self.rate)
        self._frames = self.operator.frames()
        self._next, self._done, self._t0 = None, False, None
        self._reset_pipeline()
        super().connect()

    @property
    def finished(self) -> bool:
        return self._done

    def poll(self, t: float) -> list[DeviceOutput]:
        if self._frames is None:
            raise DeviceError("not connected")
        if self._t0 is None:
            self._t0 = t
        out: list[DeviceOutput] = []
        processed = False
        while not self._done:
            if self._next is None:
                self._next = next(self._frames, None)
                if self._next is None:
                    self._done = True
                    break
            if self._next.t > t - self._t0 + 1e-9:
                break
            f, self._next = self._next, None
            out += self._process(f.t, f.keypoints, t)
            self.last_frame = f
            processed = True
        return out + (self._wrench(t) if processed else [])


class MocapLive(_MocapDevice):
    """Xsens MVN real-time network streaming (UDP, datagram types 02 and 24) as a device.

    Bind to ``host``:``port`` (9763 is MVN's default; 0 picks a free port, see ``port`` after
    ``connect``). Pose datagrams (MXTP02) are mapped to keypoints and run through the
    pipeline with the sender's time code (s) as the filter time; malformed datagrams are
    counted in ``rejected`` (reason keys of :mod:`devices.mocap.xsens_stream`). The latest
    MXTP24 centre of mass is kept in ``xsens_com`` (m).
    """

    name = "mocap_live"

    def __init__(
        self,
        port: int = DEFAULT_PORT,
        *,
        host: str = "127.0.0.1",
        position_scale: float = 0.01,
        config: CopConfig | None = None,
        mode_config: ModeSwitchConfig | None = None,
    ) -> None:
        super().__init__(config or CopConfig(toe_extension=0.0), mode_config)
        self.receiver = MvnReceiver(port=port, host=host, position_scale=position_scale)
        self.xsens_com: FloatArray | None = None

    @property
    def port(self) -> int:
        return self.receiver.port

    def connect(self) -> None:
        try:
            self.receiver.bind()
        except OSError as e:
            where = f"{self.receiver.host}:{self.receiver.port}"
            raise DeviceError(f"cannot bind UDP {where}: {e}") from e
        self._reset_pipeline()
        super().connect()

    def disconnect(self) -> None:
        self.receiver.close()
        super().disconnect()

    def wait(self, timeout: float) -> bool:
        """Block up to ``timeout`` s until a datagram is readable."""
        return self.receiver.wait(timeout)

    def poll(self, t: float) -> list[DeviceOutput]:
        out: list[DeviceOutput] = []
        processed = False
        for msg in self.receiver.poll():
            if isinstance(msg, MvnCom):
                self.xsens_com = msg.com
                continue
            assert isinstance(msg, MvnPose)
            try:
                kp = keypoints_from_mvn(msg.positions, msg.quaternions)
            except KeyError:
                self._reject("missing segments")
                continue
            kp = {k: np.asarray(v, dtype=float) for k, v in kp.items()}
            out += self._process(msg.header.time_code_ms / 1000.0, kp, t)
            processed = True
        self.rejected.update({k: v for k, v in self.receiver.rejected.items()})
        return out + (self._wrench(t) if processed else [])
