"""The mode state machine of the robot side (thesis §4.2.1, Fig. 4.18).

* ``idle``: whole-body impedance holding the pose it had at start, default stiffness.
* ``manipulation``: whole-body impedance tracking the operator's pose and stiffness; base and
  arm move together (the base block of the whole-body torque drives the base admittance).
* ``locomotion``: the base is driven by the operator's virtual torques (4.3) through the
  admittance (2.17); the arm is held by a decoupled, low-stiffness Cartesian impedance whose
  equilibrium is fixed in the base frame, with no command from the human.
* ``hold``: safe hold (watchdog, lost operator): the base ramps to zero velocity, the arm holds
  its measured pose compliantly; leaving it needs fresh commands.

Transitions re-seat the equilibrium on the measured state, so nothing jumps.
"""

from __future__ import annotations

from hitl.commands import Mode

ALLOWED: dict[Mode, frozenset[Mode]] = {
    Mode.IDLE: frozenset({Mode.MANIPULATION, Mode.LOCOMOTION, Mode.HOLD}),
    Mode.MANIPULATION: frozenset({Mode.LOCOMOTION, Mode.IDLE, Mode.HOLD}),
    Mode.LOCOMOTION: frozenset({Mode.MANIPULATION, Mode.IDLE, Mode.HOLD}),
    Mode.HOLD: frozenset({Mode.IDLE, Mode.MANIPULATION, Mode.LOCOMOTION}),
}


def can_switch(current: Mode, requested: Mode) -> bool:
    return requested in ALLOWED[current]


def uses_whole_body(mode: Mode) -> bool:
    """Whether the base takes part in the Cartesian task (J = J_w) in this mode."""
    return mode in (Mode.IDLE, Mode.MANIPULATION)


def follows_operator_pose(mode: Mode) -> bool:
    return mode is Mode.MANIPULATION


def follows_base_command(mode: Mode) -> bool:
    return mode in (Mode.LOCOMOTION, Mode.MANIPULATION, Mode.IDLE)
