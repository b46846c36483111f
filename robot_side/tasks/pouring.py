"""Glove-box pouring by close-proximity teleoperation (thesis §4.1.2, Figs. 4.13–4.15, Eq. 4.2).

Homing → (tap while gazing at a beaker) Pick → Move over the scale → (voice ``start``)
Teleoperation → (voice ``stop``) Place back → Homing. In teleoperation the robot's EE follows
Eq. 4.2, T_b^ee = T_b,initial^ee · T_hh,initial^hh, with only the rotation about the human
forearm's axis free; the AR device shows the scale's reading. The beaker the user tapped is
bound as ``beaker`` and used by Pick and Place back.

Actions the robot core binds (abstract names, arguments):

* ``open_hand()``, ``close_hand()``;
* ``move_to(target, offset)``: a planned motion (thesis §3.3.2, fifth-order polynomial) of the EE
  to the named target's pose plus a named offset (``home``: none; ``above``: the pre-grasp
  above a beaker; ``grasp``: the grasp pose; ``pour``: above the scale's beaker, tilted ready);
* ``show_scale()``: show the scale reading (grams) on the AR device;
* ``teleoperate(law, free_axis)``: Eq. 4.2 with the hand pose from the mocap or the synthetic
  source, ``free_axis="forearm"``: only the rotation about the forearm's axis is followed.
"""

from __future__ import annotations

from robot_side.tasks.fsm import Done, Ref, State, TaskDef, Transition, act, tap, voice

BEAKERS = ("beaker_a", "beaker_b")

POURING = TaskDef(
    name="pouring",
    initial="homing",
    targets=("home", *BEAKERS, "scale"),
    description="glove-box pouring: pick a beaker, pour onto the scale by teleoperation",
    states=(
        State(
            "homing",
            actions=(act("open_hand"), act("move_to", target="home", offset="home")),
            prompt="Look at a beaker and tap to pick it.",
            transitions=(Transition(tap(*BEAKERS, bind="beaker"), "pick"),),
        ),
        State(
            "pick",
            actions=(
                act("move_to", target=Ref("beaker"), offset="above"),
                act("move_to", target=Ref("beaker"), offset="grasp"),
                act("close_hand"),
                act("move_to", target=Ref("beaker"), offset="above"),
            ),
            transitions=(Transition(Done(), "move_over_scale"),),
        ),
        State(
            "move_over_scale",
            actions=(act("move_to", target="scale", offset="pour"),),
            prompt="Say 'start' to pour.",
            transitions=(Transition(voice("start"), "teleoperation"),),
        ),
        State(
            "teleoperation",
            actions=(act("show_scale"),),
            activity=act("teleoperate", law="eq_4_2", free_axis="forearm"),
            prompt="Turn your hand to pour. Say 'stop' at the target mass.",
            transitions=(Transition(voice("stop"), "place_back"),),
        ),
        State(
            "place_back",
            actions=(
                act("move_to", target=Ref("beaker"), offset="above"),
                act("move_to", target=Ref("beaker"), offset="grasp"),
                act("open_hand"),
                act("move_to", target=Ref("beaker"), offset="above"),
            ),
            transitions=(Transition(Done(), "homing"),),
        ),
    ),
)
