"""Collaborative polishing (thesis §4.1.2, Figs. 4.9–4.11): hold 10 N on the surface for 30 s.

The polisher is held on the EE with a high impedance along z (it carries the polisher's weight)
and compliant elsewhere, so the worker guides it; the worker pushes it against a wooden surface
along x and must hold 10 N for 30 s, with the measured force shown on the AR device (a green
arrow within ±1 N of the target, red outside).

Approach → (voice ``start``) Polishing → (30 s, or voice ``stop``) Retract → Finished →
(voice ``again``) Approach, or (voice ``home``) Homing.

Actions the robot core binds:

* ``move_to(target, offset)``: as in the pouring task (``surface``: in front of the surface;
  ``home``);
* ``set_impedance(profile)``: ``default`` or ``polishing`` (stiff z, compliant x and y);
* ``show_force(target_n, axis, tolerance_n)`` / ``hide_force()``: the AR force display, the force
  read along the world axis ``axis`` (``x``);
* ``comply()``: the activity of polishing: follow the worker under the polishing impedance.
"""

from __future__ import annotations

from robot_side.tasks.fsm import After, Done, State, TaskDef, Transition, act, voice

TARGET_FORCE = 10.0
"""N, along the surface normal (world x)."""
DURATION = 30.0
"""s."""

POLISHING = TaskDef(
    name="polishing",
    initial="approach",
    targets=("home", "surface"),
    description="collaborative polishing: hold 10 N against the surface for 30 s",
    states=(
        State(
            "approach",
            actions=(
                act("set_impedance", profile="default"),
                act("move_to", target="surface", offset="approach"),
            ),
            prompt="Hold the polisher and say 'start'. Then keep 10 N on the surface for 30 s.",
            transitions=(Transition(voice("start"), "polishing"),),
        ),
        State(
            "polishing",
            actions=(
                act("set_impedance", profile="polishing"),
                act("show_force", target_n=TARGET_FORCE, axis="x", tolerance_n=1.0),
            ),
            activity=act("comply"),
            prompt="Push the polisher on the surface: keep the arrow green (10 N).",
            transitions=(
                Transition(After(DURATION), "retract"),
                Transition(voice("stop"), "retract"),
            ),
        ),
        State(
            "retract",
            actions=(
                act("hide_force"),
                act("set_impedance", profile="default"),
                act("move_to", target="surface", offset="approach"),
            ),
            transitions=(Transition(Done(), "finished"),),
        ),
        State(
            "finished",
            prompt="Polishing done. Say 'again' to polish again, or 'home' to finish.",
            transitions=(
                Transition(voice("again"), "approach"),
                Transition(voice("home"), "homing"),
            ),
        ),
        State("homing", actions=(act("move_to", target="home", offset="home"),)),
    ),
)
