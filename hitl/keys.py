"""Zenoh key expressions: the one place that builds them.

Layout (DESIGN.md): ``hitl/<robot>/cmd/<stream>`` operator -> robot,
``hitl/<robot>/state/<stream>`` robot -> all, ``hitl/<robot>/feedback/<stream>`` robot ->
operator devices, ``hitl/<robot>/alive/<node>`` liveliness tokens. Ids never contain ``/``.
"""

from __future__ import annotations

import re

PREFIX = "hitl"
_ID = re.compile(r"^[A-Za-z0-9_\-.]+$")

KINDS = ("cmd", "state", "feedback", "alive")


def _check_id(kind: str, value: str) -> str:
    if not _ID.match(value):
        raise ValueError(f"invalid {kind} id {value!r}: use letters, digits, '_', '-', '.'")
    return value


def key(robot: str, kind: str, stream: str) -> str:
    """The key of one stream, e.g. ``key("moca", "cmd", "pose") == "hitl/moca/cmd/pose"``."""
    if kind not in KINDS:
        raise ValueError(f"unknown key kind {kind!r}; expected one of {KINDS}")
    return f"{PREFIX}/{_check_id('robot', robot)}/{kind}/{_check_id('stream', stream)}"


def cmd(robot: str, stream: str) -> str:
    return key(robot, "cmd", stream)


def state(robot: str, stream: str) -> str:
    return key(robot, "state", stream)


def feedback(robot: str, stream: str) -> str:
    return key(robot, "feedback", stream)


def alive(robot: str, node: str) -> str:
    return key(robot, "alive", node)


def all_of(robot: str, kind: str | None = None) -> str:
    """Wildcard over a robot's keys (all kinds, or one kind)."""
    _check_id("robot", robot)
    return f"{PREFIX}/{robot}/**" if kind is None else f"{PREFIX}/{robot}/{kind}/**"


def parse(key_expr: str) -> tuple[str, str, str]:
    """Split a concrete key into (robot, kind, stream); raises ValueError if it is not ours."""
    parts = str(key_expr).split("/")
    if len(parts) != 4 or parts[0] != PREFIX or parts[2] not in KINDS:
        raise ValueError(f"not a hitl key: {key_expr!r}")
    return parts[1], parts[2], parts[3]
