"""The Myo gesture device: a gesture source -> ``GestureCommand`` events on the FIFO
``cmd/gesture`` stream (:mod:`hitl.device` contract).

Sources (``MyoConfig.source``):

* ``live``: a Myo over BLE (``address``), with its onboard classifier (``mode="onboard"``) or
  raw EMG through the project's classifier (``mode="emg"``, ``model``).
* ``replay``: ``file`` is either a pose-event CSV (header ``time,pose[,confidence]``) or a raw
  EMG CSV (``e1..e8[,label]``, 200 Hz) classified with ``model``.
* ``synthetic``: ``script`` (``"rest:1,fist:1,..."``, default the co-carrying sequence) as
  events directly (``mode="onboard"``) or as synthetic 8-channel EMG through a classifier
  (``mode="emg"``; ``model`` or one trained on a synthetic calibration run).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from devices.myo.classifier import GestureModel
from devices.myo.debounce import DebounceConfig
from devices.myo.recording import parse_label_map
from devices.myo.sources import (
    GestureSource,
    LiveMyoGestures,
    PoseEventReplay,
    ScriptedGestures,
    emg_replay,
    synthetic_emg_gestures,
)
from devices.myo.synthetic import DEFAULT_SCRIPT, GestureScript
from hitl.commands import Command, GestureCommand
from hitl.device import Device, DeviceConfig, DeviceError, register_device


@dataclass(kw_only=True, frozen=True)
class MyoConfig(DeviceConfig):
    """source: live | replay | synthetic. mode: ``onboard`` (the Myo's classifier, or scripted
    events) | ``emg`` (raw EMG through the project's classifier). address: BLE address (live).
    file: replay CSV. model: gesture model file (JSON/.npz, ``hitl calibrate myo``). labels:
    label map for a numeric-label replay file (``0=rest,...``). script: synthetic sequence.
    unlock: ``hold`` | ``none`` (live). seed: synthetic EMG noise. debounce: vote, threshold,
    refractory period."""

    mode: str = "onboard"
    address: str | None = None
    file: str | None = None
    model: str | None = None
    labels: str | None = None
    script: str | None = None
    unlock: str = "hold"
    seed: int = 0
    debounce: DebounceConfig = field(default_factory=DebounceConfig)

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.mode not in ("onboard", "emg"):
            raise ValueError(f"Myo mode {self.mode!r} is not onboard or emg")
        if self.unlock not in ("hold", "none"):
            raise ValueError(f"unlock policy {self.unlock!r} is not hold or none")
        if self.source == "live" and not self.address:
            raise ValueError("a live Myo needs its BLE address (--myo-address)")
        if self.source == "replay" and not self.file:
            raise ValueError("a Myo replay needs a file (time,pose CSV or e1..e8 EMG CSV)")
        if self.mode == "emg" and self.source != "synthetic" and not self.model:
            raise ValueError("the project's classifier needs --model (hitl calibrate myo)")
        parse_label_map(self.labels)
        if self.script:
            GestureScript.parse(self.script)


def _is_pose_csv(path: str) -> bool:
    with Path(path).open() as fh:
        return fh.readline().strip().lower().startswith("time,pose")


class MyoDevice(Device):
    """Polls a gesture source; every event it returns goes out as one ``GestureCommand``."""

    name = "myo"
    output_types = (GestureCommand,)

    def __init__(self, source: GestureSource) -> None:
        super().__init__()
        self.source = source
        self.rejected = source.rejected
        self.events: list[GestureCommand] = []

    def _open(self) -> None:
        try:
            self.source.open()
        except (OSError, TimeoutError) as exc:
            msg = f"Myo: cannot connect ({exc}; is the armband on and in range?)"
            raise DeviceError(msg) from None

    def _close(self) -> None:
        self.source.close()

    def poll(self, t: float) -> list[Command]:
        events = self.source.events_until(t)
        self.events.extend(events)
        return list(events)

    @property
    def finished(self) -> bool:
        return self.source.finished


def make_source(
    cfg: MyoConfig,
    clock: Callable[[], float] = time.monotonic,
    client_factory: Callable[[str], Any] | None = None,
) -> GestureSource:
    """The gesture source a config describes (files are read here: errors are one line)."""
    model = GestureModel.load(cfg.model) if cfg.model else None
    if cfg.source == "live":
        assert cfg.address is not None
        return LiveMyoGestures(
            cfg.address,
            clock,
            mode=cfg.mode,
            model=model,
            unlock=cfg.unlock,
            debounce=cfg.debounce,
            client_factory=client_factory,
        )
    if cfg.source == "replay":
        assert cfg.file is not None
        if not Path(cfg.file).is_file():
            raise FileNotFoundError(f"Myo replay file not found: {cfg.file}")
        if _is_pose_csv(cfg.file):
            return PoseEventReplay(cfg.file)
        if model is None:
            raise ValueError(f"{cfg.file} is raw EMG: classifying it needs --model")
        return emg_replay(cfg.file, model, parse_label_map(cfg.labels), cfg.debounce)
    script = GestureScript.parse(cfg.script) if cfg.script else DEFAULT_SCRIPT
    if cfg.mode == "emg":
        return synthetic_emg_gestures(script, model, cfg.seed, cfg.debounce)
    return ScriptedGestures(script)


@register_device("myo", MyoConfig)
def make_myo(cfg: MyoConfig) -> Device:
    return MyoDevice(make_source(cfg))
