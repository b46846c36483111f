"""Feedback to the headset: plain values from the robot side → the messages due now.

The robot side (later: its state streams and the task-state stream) hands the bridge plain
values through :class:`FeedbackOutbox`'s setters, from any thread: the task machine's state and
prompt, the EE pose and measured wrench (W), the force display's target, a scale reading, a text
panel, the named targets (shown as markers). :meth:`FeedbackOutbox.due` returns the messages to
send at time ``now``, with every position in the headset's world H (the registration's
T_H_W = T_W_H⁻¹):

* ``state`` (EE pose, force, torque) at ``state_rate_hz`` (default 50 Hz, at least 20 Hz: the
  force the thesis' polishing worker follows, Fig. 4.9) whenever a new robot sample came;
* ``holograms`` (markers, the force arrow, the text panel, the scale) when they changed, at most
  ``holograms_rate_hz`` (default 20 Hz), and re-sent every ``refresh_period`` s (UDP may lose one);
* ``task`` at once when it changed, and re-sent every ``refresh_period`` s;
* ``heartbeat`` every ``heartbeat_period`` s.

The force arrow's colour (:func:`force_color`): green within ±``tolerance`` N (default 1 N) of the
target force, red outside; with ``warning`` set, yellow up to ``warning`` N off (the thesis'
three colours, Fig. 4.9). Its value is the force along the display axis (W), or ‖F‖ without one.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass

import numpy as np

from devices.ar import protocol as p
from devices.ar.frames import Frames, Target

_EPS = 1e-9
"""s: clock values closer than this are equal (float sums of periods)."""


@dataclass(frozen=True, kw_only=True)
class FeedbackConfig:
    """state_rate_hz: EE pose and force messages (20 ≤ · ≤ 200 Hz). holograms_rate_hz: at
    most this often when they change (1 ≤ · ≤ 100 Hz). refresh_period: task and holograms
    re-sent at least this often (0.1 ≤ · ≤ 10 s). heartbeat_period: s (0.05 ≤ · ≤ 10).
    arrow_scale: arrow length per newton (m/N, > 0)."""

    state_rate_hz: float = 50.0
    holograms_rate_hz: float = 20.0
    refresh_period: float = 1.0
    heartbeat_period: float = 0.5
    arrow_scale: float = 0.01

    def __post_init__(self) -> None:
        checks = (
            (20.0 <= self.state_rate_hz <= 200.0, "state_rate_hz in [20, 200]"),
            (1.0 <= self.holograms_rate_hz <= 100.0, "holograms_rate_hz in [1, 100]"),
            (0.1 <= self.refresh_period <= 10.0, "refresh_period in [0.1, 10] s"),
            (0.05 <= self.heartbeat_period <= 10.0, "heartbeat_period in [0.05, 10] s"),
            (0.0 < self.arrow_scale <= 1.0, "arrow_scale in (0, 1] m/N"),
        )
        for ok, what in checks:
            if not ok:
                raise ValueError(f"AR feedback: {what}")


def force_color(
    value: float, target: float | None, tolerance: float = 1.0, warning: float | None = None
) -> p.Color:
    """green if |value − target| ≤ tolerance (N), yellow up to ``warning`` N when set, red
    beyond; white without a target."""
    if target is None or not math.isfinite(value):
        return "white"
    err = abs(value - target)
    if err <= tolerance:
        return "green"
    if warning is not None and err <= warning:
        return "yellow"
    return "red"


@dataclass(frozen=True, slots=True)
class ForceDisplay:
    """What the force arrow shows: the target force (N, or None), the axis the force is read
    along (W, unit; None: the norm), the tolerance and optional warning band (N)."""

    target: float | None = None
    axis: tuple[float, float, float] | None = None
    tolerance: float = 1.0
    warning: float | None = None

    def __post_init__(self) -> None:
        if self.target is not None and not math.isfinite(self.target):
            raise ValueError("force display: the target must be finite")
        if not (math.isfinite(self.tolerance) and self.tolerance > 0.0):
            raise ValueError("force display: tolerance > 0 N")
        if self.warning is not None and not self.warning > self.tolerance:
            raise ValueError("force display: warning > tolerance")
        if self.axis is not None:
            n = math.sqrt(sum(c * c for c in self.axis))
            if not (math.isfinite(n) and abs(n - 1.0) < 1e-6):
                raise ValueError("force display: axis must be a unit vector")

    def value(self, force_w: np.ndarray) -> float:
        if self.axis is None:
            return float(np.linalg.norm(force_w))
        return float(np.dot(force_w, self.axis))


@dataclass(frozen=True, slots=True)
class _RobotSample:
    t: float
    ee_pos: np.ndarray
    ee_quat: np.ndarray
    force: np.ndarray
    torque: np.ndarray


def _vec(v: np.ndarray) -> tuple[float, float, float]:
    return (float(v[0]), float(v[1]), float(v[2]))


class FeedbackOutbox:
    """The latest feedback values and the messages due (module docstring). Thread-safe."""

    def __init__(self, config: FeedbackConfig | None = None, frames: Frames | None = None) -> None:
        self.cfg = config or FeedbackConfig()
        self.frames = frames or Frames()
        self._lock = threading.Lock()
        self._task: p.Task | None = None
        self._task_dirty = False
        self._robot: _RobotSample | None = None
        self._robot_new = False
        self._force: ForceDisplay | None = None
        self._scale: p.Scale | None = None
        self._scale_w: tuple[float, float, float] | None = None
        self._text: tuple[str, tuple[float, float, float] | None] | None = None
        self._last: dict[str, float] = {}
        self._next: dict[str, float] = {}
        self._last_holograms: p.Holograms | None = None
        self.rejected_values = 0
        """Robot samples refused (non-finite values): the last good one stays shown."""

    # ------------------------------------------------------------------ setters
    def set_task(
        self,
        task: str,
        state: str,
        phase: p.Phase,
        prompt: str = "",
        expect: tuple[p.Expected, ...] = (),
    ) -> None:
        """The task machine's state (sent at once when it changes)."""
        body = p.Task(task, state, phase, prompt[:200], tuple(expect[:8]))
        p.body_dict(body)  # fail here, in the caller, on a value the protocol cannot carry
        with self._lock:
            if body != self._task:
                self._task, self._task_dirty = body, True

    def set_robot_state(
        self,
        t: float,
        ee_pos_w: np.ndarray,
        ee_quat_w_xyzw: np.ndarray,
        wrench_w: np.ndarray | None,
    ) -> None:
        """The robot's EE pose (W, m, unit quaternion x, y, z, w) and measured external wrench
        at the EE (W: force N, torque N m; None: not known yet) at robot time ``t`` (s)."""
        w = np.zeros(6) if wrench_w is None else np.asarray(wrench_w, dtype=np.float64)
        pos = np.asarray(ee_pos_w, dtype=np.float64)
        q = np.asarray(ee_quat_w_xyzw, dtype=np.float64)
        if not (
            math.isfinite(t)
            and t >= 0.0
            and pos.shape == (3,)
            and q.shape == (4,)
            and w.shape == (6,)
            and np.all(np.isfinite(pos))
            and np.all(np.isfinite(q))
            and np.all(np.isfinite(w))
            and abs(float(np.linalg.norm(q)) - 1.0) < 1e-3
        ):
            with self._lock:
                self.rejected_values += 1
            return
        sample = _RobotSample(float(t), pos.copy(), q / np.linalg.norm(q), w[:3].copy(), w[3:])
        with self._lock:
            self._robot, self._robot_new = sample, True

    def set_force_display(self, display: ForceDisplay | None) -> None:
        """Show the force arrow (and colour it against ``display.target``), or hide it (None)."""
        with self._lock:
            self._force = display

    def set_scale(
        self,
        value: float | None,
        unit: str = "g",
        target: float | None = None,
        position_w: tuple[float, float, float] | None = None,
    ) -> None:
        """A scale reading (``unit``; its target; where to show it, W) or None to hide it."""
        with self._lock:
            if value is None:
                self._scale = None
                return
            if not math.isfinite(value):
                self.rejected_values += 1
                return
            self._scale = p.Scale("scale_reading", float(value), unit[:8], target)
            self._scale_w = position_w

    def set_text(
        self, text: str | None, position_w: tuple[float, float, float] | None = None
    ) -> None:
        """The text panel (at a position in W, or head-locked) or None to hide it."""
        with self._lock:
            self._text = None if text is None else (text[:400], position_w)

    def set_targets(self, targets: tuple[Target, ...]) -> None:
        """The named targets: shown as markers, and what a gaze can land on."""
        self.frames.targets.replace(tuple(targets))

    def resync(self) -> None:
        """Send the task and the holograms at the next :meth:`due` (a new peer joined)."""
        with self._lock:
            self._task_dirty = self._task is not None
            self._last.pop("holograms", None)
            self._next.pop("heartbeat", None)

    # --------------------------------------------------------------------- due
    def _every(self, kind: str, now: float, period: float) -> bool:
        """True once per ``period`` s: on a schedule (next = previous due + period), so the
        average rate holds whatever the caller's tick; a caller late by more than a period
        starts a new schedule."""
        nxt = self._next.get(kind, -math.inf)
        if now + _EPS < nxt:
            return False
        self._next[kind] = now + period if now - nxt > period else nxt + period
        return True

    def holograms(self) -> p.Holograms:
        """The holograms as they are now, in H."""
        reg = self.frames.registration
        items: list[p.Hologram] = [
            p.Marker(t.name, _vec(reg.point_to_headset(t.position)), t.radius, t.label)
            for t in self.frames.targets.targets
        ]
        robot, force = self._robot, self._force
        if force is not None and robot is not None:
            value = force.value(robot.force)
            items.append(
                p.Arrow(
                    "force",
                    _vec(reg.point_to_headset(robot.ee_pos)),
                    _vec(reg.dir_to_headset(robot.force * self.cfg.arrow_scale)),
                    force_color(value, force.target, force.tolerance, force.warning),
                    value,
                    force.target,
                    force.tolerance,
                )
            )
        if self._text is not None:
            text, pos = self._text
            items.append(
                p.Text("panel", text, None if pos is None else _vec(reg.point_to_headset(pos)))
            )
        if self._scale is not None:
            s, pos = self._scale, self._scale_w
            items.append(
                p.Scale(
                    s.id,
                    s.value,
                    s.unit,
                    s.target,
                    None if pos is None else _vec(reg.point_to_headset(pos)),
                )
            )
        return p.Holograms(tuple(items))

    def due(self, now: float) -> list[p.Body]:
        """The messages to send at ``now`` (s, the caller's clock), in sending order."""
        out: list[p.Body] = []
        with self._lock:
            if self._task is not None and (
                self._task_dirty or self._every("task", now, self.cfg.refresh_period)
            ):
                self._task_dirty = False
                self._next["task"] = now + self.cfg.refresh_period
                out.append(self._task)
            robot = self._robot
            if (
                robot is not None
                and self._robot_new
                and self._every("state", now, 1.0 / self.cfg.state_rate_hz)
            ):
                self._robot_new = False
                reg = self.frames.registration
                pos, quat = reg.pose_to_headset(robot.ee_pos, robot.ee_quat)
                out.append(
                    p.State(
                        robot.t,
                        _vec(pos),
                        (float(quat[0]), float(quat[1]), float(quat[2]), float(quat[3])),
                        _vec(reg.dir_to_headset(robot.force)),
                        _vec(reg.dir_to_headset(robot.torque)),
                    )
                )
            holo = self.holograms()
            last_h = self._last.get("holograms", -math.inf)
            changed = holo != self._last_holograms
            if (changed and now - last_h + _EPS >= 1.0 / self.cfg.holograms_rate_hz) or (
                now - last_h + _EPS >= self.cfg.refresh_period
            ):
                self._last["holograms"] = now
                self._last_holograms = holo
                out.append(holo)
            if self._every("heartbeat", now, self.cfg.heartbeat_period):
                out.append(p.Heartbeat())
        return out
