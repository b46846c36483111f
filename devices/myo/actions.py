"""Gesture -> action map (thesis §4.1.1, Fig. 4.4): pure data and one pure function.

The robot applies it; this module only says what each gesture means. Defaults from the thesis:

* ``double_tap`` -> :class:`Approach`: the robot approaches the user's tracked position
  (autonomous mode; the position comes from the user's tracker, not from the gesture).
* ``wave_in`` -> :class:`SetPriority` ``arm``: the weighted whole-body preset that favours the
  arm (Eq. A.10: η_B > η_A gives the arm the higher mobility); defaults η_B = 10, η_A = 1.
* ``wave_out`` -> :class:`SetPriority` ``base``: the preset that favours the base (η_B < η_A);
  defaults η_B = 1, η_A = 10. (The thesis gives the inequality, not the values.)
* ``fist`` -> :class:`ToggleGrasp`: close the hand and raise K_z from 300 to 1800 N/m; the next
  ``fist`` opens the hand and lowers K_z back to 300 N/m.

:func:`actions_for` maps one event to its actions given the toggle state, and returns the next
state (the only state there is: is the hand closed). A binding may be restricted to robot modes
(``modes``; empty = any mode). The map loads from and saves to JSON.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from hitl.commands import GESTURE_POSES, GestureCommand

K_TRANSLATION_BOUNDS = (10.0, 3000.0)
"""N/m: the robot's translational stiffness bounds (README, validation), checked here too."""


@dataclass(frozen=True, kw_only=True)
class Approach:
    """Move the robot to the user's tracked position (autonomous approach). standoff: m left
    between the robot's EE and the user (0..2)."""

    kind: str = "approach"
    standoff: float = 0.6


@dataclass(frozen=True, kw_only=True)
class SetPriority:
    """Switch the weighted whole-body preset (Eq. A.10, H = diag(η_B I₃, η_A I₇)).
    preset: ``arm`` or ``base``; eta_base, eta_arm: η_B, η_A (> 0, dimensionless)."""

    kind: str = "priority"
    preset: str = "arm"
    eta_base: float = 10.0
    eta_arm: float = 1.0


@dataclass(frozen=True, kw_only=True)
class SetGrasp:
    """What one ``fist`` does: hand ``closure`` (0 open .. 1 closed) and the Cartesian
    stiffness along world z, ``k_z`` (N/m, within the robot's bounds)."""

    kind: str = "grasp"
    closure: float = 1.0
    k_z: float = 1800.0


@dataclass(frozen=True, kw_only=True)
class ToggleGrasp:
    """Alternate between ``close`` and ``open`` at each occurrence (first: close)."""

    kind: str = "toggle_grasp"
    close: SetGrasp = field(default_factory=lambda: SetGrasp(closure=1.0, k_z=1800.0))
    open: SetGrasp = field(default_factory=lambda: SetGrasp(closure=0.0, k_z=300.0))


Action = Approach | SetPriority | SetGrasp | ToggleGrasp
EmittedAction = Approach | SetPriority | SetGrasp


@dataclass(frozen=True, kw_only=True)
class Binding:
    """One gesture's actions, in order; ``modes``: robot modes where it applies (empty: all);
    ``min_confidence``: events below it are ignored (0..1)."""

    actions: tuple[Action, ...]
    modes: tuple[str, ...] = ()
    min_confidence: float = 0.0


def _check_action(a: Action, where: str) -> None:
    if isinstance(a, Approach):
        if not (np.isfinite(a.standoff) and 0.0 <= a.standoff <= 2.0):
            raise ValueError(f"{where}: approach standoff {a.standoff} m outside [0, 2]")
    elif isinstance(a, SetPriority):
        if a.preset not in ("arm", "base"):
            raise ValueError(f"{where}: priority preset {a.preset!r} is not arm or base")
        if not (a.eta_base > 0 and a.eta_arm > 0 and np.isfinite(a.eta_base + a.eta_arm)):
            raise ValueError(f"{where}: priority weights must be finite and > 0")
        if (a.preset == "arm") != (a.eta_base > a.eta_arm):
            raise ValueError(
                f"{where}: preset {a.preset!r} needs eta_base {'>' if a.preset == 'arm' else '<'}"
                " eta_arm (Eq. A.10)"
            )
    elif isinstance(a, SetGrasp):
        if not 0.0 <= a.closure <= 1.0:
            raise ValueError(f"{where}: closure {a.closure} outside [0, 1]")
        lo, hi = K_TRANSLATION_BOUNDS
        if not (np.isfinite(a.k_z) and lo <= a.k_z <= hi):
            raise ValueError(f"{where}: k_z {a.k_z} N/m outside [{lo:g}, {hi:g}]")
    elif isinstance(a, ToggleGrasp):
        _check_action(a.close, where + ".close")
        _check_action(a.open, where + ".open")
    else:
        raise ValueError(f"{where}: not an action: {a!r}")


@dataclass(frozen=True)
class GestureActionMap:
    """pose -> :class:`Binding`; validated on construction (known poses, actions in bounds)."""

    bindings: dict[str, Binding]

    def __post_init__(self) -> None:
        for pose, b in self.bindings.items():
            if pose not in GESTURE_POSES:
                raise ValueError(f"gesture map: {pose!r} is not a Myo pose")
            if not 0.0 <= b.min_confidence <= 1.0:
                raise ValueError(f"gesture map {pose}: min_confidence outside [0, 1]")
            for i, a in enumerate(b.actions):
                _check_action(a, f"gesture map {pose}[{i}]")

    # ------------------------------------------------------------------ JSON
    def to_dict(self) -> dict[str, Any]:
        return {
            p: {
                "actions": [asdict(a) for a in b.actions],
                "modes": list(b.modes),
                "min_confidence": b.min_confidence,
            }
            for p, b in self.bindings.items()
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> GestureActionMap:
        try:
            return cls(
                {
                    str(p): Binding(
                        actions=tuple(_action(a) for a in b["actions"]),
                        modes=tuple(str(m) for m in b.get("modes", ())),
                        min_confidence=float(b.get("min_confidence", 0.0)),
                    )
                    for p, b in d.items()
                }
            )
        except (KeyError, TypeError, AttributeError) as exc:
            raise ValueError(f"gesture map: bad entry ({exc})") from None

    def save(self, path: str | Path) -> None:
        Path(path).write_text(json.dumps(self.to_dict(), indent=1))

    @classmethod
    def load(cls, path: str | Path) -> GestureActionMap:
        p = Path(path)
        if not p.is_file():
            raise FileNotFoundError(f"gesture map not found: {p}")
        try:
            d = json.loads(p.read_text())
        except ValueError as exc:
            raise ValueError(f"{p}: not JSON ({exc})") from None
        return cls.from_dict(d)


def _action(d: dict[str, Any]) -> Action:
    d = dict(d)
    kind = d.pop("kind", None)
    if kind == "approach":
        return Approach(**d)
    if kind == "priority":
        return SetPriority(**d)
    if kind == "grasp":
        return SetGrasp(**d)
    if kind == "toggle_grasp":
        return ToggleGrasp(
            close=SetGrasp(**_no_kind(d["close"])), open=SetGrasp(**_no_kind(d["open"]))
        )
    raise ValueError(f"unknown action kind {kind!r}")


def _no_kind(d: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in d.items() if k != "kind"}


def thesis_map() -> GestureActionMap:
    """The defaults of thesis §4.1.1 (see the module docstring)."""
    return GestureActionMap(
        {
            "double_tap": Binding(actions=(Approach(),)),
            "wave_in": Binding(actions=(SetPriority(preset="arm", eta_base=10.0, eta_arm=1.0),)),
            "wave_out": Binding(actions=(SetPriority(preset="base", eta_base=1.0, eta_arm=10.0),)),
            "fist": Binding(actions=(ToggleGrasp(),)),
        }
    )


@dataclass(frozen=True)
class ActionState:
    """hand_closed: whether the last toggle closed the hand (the next fist opens it)."""

    hand_closed: bool = False


def actions_for(
    amap: GestureActionMap,
    event: GestureCommand,
    state: ActionState = ActionState(),
    mode: str | None = None,
) -> tuple[list[EmittedAction], ActionState]:
    """The actions ``event`` triggers in robot ``mode`` (None: ignore mode restrictions), and
    the next state. An unmapped gesture, one below its ``min_confidence`` or outside its modes
    triggers nothing and leaves the state unchanged."""
    b = amap.bindings.get(event.pose)
    if b is None or event.confidence < b.min_confidence:
        return [], state
    if mode is not None and b.modes and mode not in b.modes:
        return [], state
    out: list[EmittedAction] = []
    for a in b.actions:
        if isinstance(a, ToggleGrasp):
            out.append(a.open if state.hand_closed else a.close)
            state = replace(state, hand_closed=not state.hand_closed)
        else:
            out.append(a)
    return out, state
