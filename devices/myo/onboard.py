"""The Myo's onboard classifier events -> gesture events (arm sync, lock and pose handling).

:class:`ClassifierTracker` is pure (no BLE): feed it parsed classifier events with their time.

* arm synced / unsynced / sync failed: the armband knows (or no longer knows) which arm it is
  on. Pose events while unsynced are dropped and counted (``arm_unsynced``); the Myo should not
  send them, a stale indication may.
* unlocked / locked: with the onboard classifier, the Myo locks itself and ignores poses until
  its unlock gesture. Pose events while locked are dropped and counted (``locked``). With the
  ``hold`` unlock policy the link sends ``unlock hold`` at connect and after every arm sync, so
  the armband stays unlocked (``on_sync`` is the hook for that).
* pose: one gesture yields one event. A pose that repeats the current one is dropped
  (``repeat``); rest updates the current pose and emits nothing; an event less than
  ``refractory_s`` after the previous one is dropped (``refractory``). Confidence is 1.0 (the
  onboard classifier reports none); ``unknown`` poses are dropped (``unknown_pose``).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from devices.myo.protocol import Arm, ClassifierEvent, ClassifierEventType, Pose
from hitl.commands import GestureCommand, RejectionCounter


class ClassifierTracker:
    """See the module docstring. ``gate_sync``: drop poses while the arm is not synced (the
    onboard path); False for the project's classifier, which only drops events after an
    explicit arm-unsynced (the armband is off the arm)."""

    def __init__(
        self,
        *,
        gate_sync: bool = True,
        refractory_s: float = 1.0,
        on_sync: Callable[[], None] | None = None,
        rejected: RejectionCounter | None = None,
    ) -> None:
        self.gate_sync = gate_sync
        self.refractory_s = refractory_s
        self.on_sync = on_sync
        self.rejected = rejected if rejected is not None else RejectionCounter()
        self.synced: bool | None = None  # None: not told yet
        self.arm = Arm.UNKNOWN
        self.locked = False
        self.current = Pose.REST
        self._last_event = -np.inf

    @property
    def wearing(self) -> bool:
        """Whether poses may be trusted now (see ``gate_sync``)."""
        return bool(self.synced) if self.gate_sync else self.synced is not False

    def handle(self, ev: ClassifierEvent, t: float) -> GestureCommand | None:
        k = ev.type
        if k is ClassifierEventType.ARM_SYNCED:
            self.synced, self.arm = True, ev.arm or Arm.UNKNOWN
            if self.on_sync is not None:
                self.on_sync()
        elif k in (ClassifierEventType.ARM_UNSYNCED, ClassifierEventType.SYNC_FAILED):
            self.synced, self.arm, self.current = False, Arm.UNKNOWN, Pose.REST
        elif k is ClassifierEventType.UNLOCKED:
            self.locked = False
        elif k is ClassifierEventType.LOCKED:
            self.locked = True
        elif k is ClassifierEventType.POSE and ev.pose is not None:
            return self._pose(ev.pose, t)
        return None

    def _pose(self, pose: Pose, t: float) -> GestureCommand | None:
        if pose is Pose.UNKNOWN:
            self.rejected.add("unknown_pose")
            return None
        if self.gate_sync and not self.synced:
            self.rejected.add("arm_unsynced")
            return None
        if self.locked:
            self.rejected.add("locked")
            return None
        if pose is self.current:
            self.rejected.add("repeat")
            return None
        self.current = pose
        if pose is Pose.REST:
            return None
        if t - self._last_event < self.refractory_s:
            self.rejected.add("refractory")
            return None
        self._last_event = t
        return GestureCommand(pose.label, 1.0, t)
