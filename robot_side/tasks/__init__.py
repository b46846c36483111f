"""Task machines for the AR interface (thesis §4.1.2): a pure, declarative FSM (:mod:`.fsm`)
and one file per task. No Zenoh, no MuJoCo: the robot core binds the actions."""

from __future__ import annotations

from robot_side.tasks.fsm import TaskDef
from robot_side.tasks.polishing import POLISHING
from robot_side.tasks.pouring import POURING

TASKS: dict[str, TaskDef] = {t.name: t for t in (POURING, POLISHING)}
