"""The bridge's intake, frames and feedback on a simulated clock: order, staleness against an
unknown headset clock, confidence, targets, registration, silence, feedback rates and colours."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from devices.ar import protocol as p
from devices.ar.feedback import FeedbackConfig, FeedbackOutbox, ForceDisplay, force_color
from devices.ar.frames import Y_UP_TO_Z_UP, Frames, Registration, Target, TargetSet
from devices.ar.intake import DatagramIntake, IntakeConfig
from hitl.commands import IntentKind

BEAKERS = (Target("beaker_a", (0.6, 0.2, 0.8), 0.05), Target("beaker_b", (0.6, -0.2, 0.8), 0.05))
# a registration with a rotation about every axis and an offset
REG = Registration(
    pin.SE3(
        pin.rpy.rpyToMatrix(0.2, -0.3, 1.1) @ Y_UP_TO_Z_UP.T_W_H.rotation,
        np.array([0.4, -1.2, 0.3]),
    )
)


class Headset:
    """Encodes datagrams as a headset app would, with its own clock offset."""

    def __init__(self, session: str = "hl2", clock_offset: float = 1000.0) -> None:
        self.sender = p.Sender(session)
        self.offset = clock_offset

    def __call__(self, body: p.Body, now: float, *, sent: float | None = None) -> bytes:
        """The datagram of ``body`` sent at ``sent`` (default: ``now``) on the bridge clock."""
        return self.sender.encode(body, (now if sent is None else sent) + self.offset)


def _kinds(fed) -> list[tuple[str, str, str]]:
    return [(str(c.kind), c.value, c.target) for c in fed.intents if c.kind != "heartbeat"]


def test_registration_maps_the_headset_world_like_the_hand_computation() -> None:
    # default: H's up (+y) is W's +z, H's forward (-z) is W's +x, H's x is W's -y
    r = Y_UP_TO_Z_UP
    np.testing.assert_allclose(r.dir_to_world([0, 1, 0]), [0, 0, 1], atol=1e-12)
    np.testing.assert_allclose(r.dir_to_world([0, 0, -1]), [1, 0, 0], atol=1e-12)
    np.testing.assert_allclose(r.dir_to_world([1, 0, 0]), [0, -1, 0], atol=1e-12)
    p_h = np.array([0.3, 1.2, -0.7])
    R, t = REG.T_W_H.rotation, REG.T_W_H.translation
    np.testing.assert_allclose(REG.point_to_world(p_h), R @ p_h + t, atol=1e-12)
    np.testing.assert_allclose(REG.point_to_headset(REG.point_to_world(p_h)), p_h, atol=1e-12)
    q = np.array([0.1, 0.2, 0.3, 0.9]) / np.linalg.norm([0.1, 0.2, 0.3, 0.9])
    pw, qw = REG.pose_to_world(p_h, q)
    ph2, qh2 = REG.pose_to_headset(pw, qw)
    np.testing.assert_allclose(ph2, p_h, atol=1e-12)
    assert abs(abs(float(np.dot(qh2, q))) - 1.0) < 1e-12
    np.testing.assert_allclose(
        pin.Quaternion(qw).toRotationMatrix(), R @ pin.Quaternion(q).toRotationMatrix(), atol=1e-12
    )


def test_registration_from_file_and_its_errors(tmp_path: Path) -> None:
    f = tmp_path / "reg.json"
    f.write_text(json.dumps(REG.to_json()))
    np.testing.assert_allclose(
        Registration.from_file(f).T_W_H.homogeneous, REG.T_W_H.homogeneous, atol=1e-12
    )
    with pytest.raises(FileNotFoundError):
        Registration.from_file(tmp_path / "none.json")
    f.write_text('{"position": [0, 0, 0], "orientation": [0, 0, 0, 3]}')
    with pytest.raises(ValueError, match="unit quaternion"):
        Registration.from_file(f)


def test_ray_sphere_resolution_picks_the_nearest_hit() -> None:
    ts = TargetSet((Target("near", (1.0, 0, 0), 0.1), Target("far", (2.0, 0, 0), 0.1)))
    o, x = np.zeros(3), np.array([1.0, 0, 0])
    assert ts.resolve(o, x) == "near"
    assert ts.resolve(o, -x) is None  # behind
    assert ts.resolve(np.array([0, 0.11, 0]), x) is None  # misses by 1 cm
    assert ts.resolve(np.array([2.0, 0.05, 0.0]), x) == "far"  # from inside


def test_a_gaze_ray_through_the_registration_names_the_marker_the_headset_was_shown() -> None:
    frames = Frames(REG, BEAKERS)
    outbox, intake = FeedbackOutbox(frames=frames), DatagramIntake(frames=frames)
    markers = {h.id: h for h in outbox.holograms().items if isinstance(h, p.Marker)}
    head = np.array([0.3, 1.7, 0.4])  # H
    hs = Headset()
    for name in ("beaker_b", "beaker_a"):
        d = np.asarray(markers[name].position) - head
        fed = intake.feed(hs(p.Gaze(tuple(head), tuple(d / np.linalg.norm(d))), 1.0), 1.0)
        (gaze,) = [c for c in fed.intents if c.kind == IntentKind.GAZE]
        assert gaze.target == name
        # the ray arrives in W: it passes through the beaker's centre (to the wire's rounding,
        # 1e-6 per component, over a 2.3 m lever)
        o, u = gaze.origin, gaze.direction
        c = np.asarray(frames.targets.get(name).position)
        assert np.linalg.norm(np.cross(c - o, u)) < 1e-5
    # a tap without a target is on the gazed one; the same gaze again is no new intent
    assert _kinds(intake.feed(hs(p.Gesture("tap"), 1.1), 1.1)) == [("gesture", "tap", "beaker_a")]
    fed = intake.feed(hs(p.Gaze(target="beaker_a"), 1.2), 1.2)
    assert _kinds(fed) == []


def test_order_staleness_confidence_and_targets_are_checked_per_session() -> None:
    intake = DatagramIntake(
        IntakeConfig(stale_after=0.3, min_confidence=0.5), Frames(targets=BEAKERS)
    )
    a, b = Headset("a", 5000.0), Headset("b", -3.0)  # two clocks, neither the bridge's
    assert _kinds(intake.feed(a(p.Voice("start", 0.9), 10.0), 10.02)) == [
        ("presence", "present", ""),
        ("voice", "start", ""),
    ]
    first = a(p.Voice("next", 0.9), 10.1)
    second = a(p.Voice("stop", 0.9), 10.2)
    assert intake.feed(second, 10.21).reason is None
    fed = intake.feed(first, 10.22)  # overtaken on the way
    assert fed.reason == "out_of_order" and fed.ack == p.Ack(2, False, "out_of_order")
    assert intake.feed(second, 10.23).reason == "out_of_order"  # a duplicate
    # 0.5 s longer on the way than the fastest message of this session: stale
    assert intake.feed(a(p.Voice("home", 0.9), 10.3), 10.82).reason == "stale"
    assert intake.feed(a(p.Voice("home", 0.9), 10.9), 11.1).reason is None  # 0.18 s: fine
    # another session, another clock: its own sequence and offset
    assert _kinds(intake.feed(b(p.Voice("home", 0.95), 11.0), 11.01)) == [("voice", "home", "")]
    assert intake.feed(b(p.Voice("start", 0.3), 11.1), 11.11).reason == "low_confidence"
    assert intake.feed(b(p.Gesture("tap", "beaker_z"), 11.2), 11.21).reason == "unknown_target"
    assert _kinds(intake.feed(b(p.Gesture("tap", "beaker_b"), 11.3), 11.31)) == [
        ("gesture", "tap", "beaker_b")
    ]
    assert intake.rejected.counts == {
        "out_of_order": 2,
        "stale": 1,
        "low_confidence": 1,
        "unknown_target": 1,
    }


def test_registration_messages_only_when_allowed() -> None:
    reg = REG.to_json()
    body = p.Register(tuple(reg["position"]), tuple(reg["orientation"]))
    fixed = DatagramIntake()
    fed = fixed.feed(Headset()(body, 1.0), 1.0)
    assert fed.reason == "registration_refused" and fixed.frames.registration is Y_UP_TO_Z_UP
    open_ = DatagramIntake(IntakeConfig(allow_registration=True))
    fed = open_.feed(Headset()(body, 1.0), 1.0)
    assert fed.ack == p.Ack(1, True)
    np.testing.assert_allclose(
        open_.frames.registration.T_W_H.homogeneous, REG.T_W_H.homogeneous, atol=1e-6
    )


def test_a_silent_headset_is_lost_then_present_again_and_heartbeats_are_relayed_at_2_hz() -> None:
    intake = DatagramIntake(IntakeConfig(silent_after=1.0, heartbeat_every=0.5))
    hs = Headset()
    relayed, presence = [], []
    t = 0.0
    while t < 3.0:  # a 5 Hz heartbeat for 3 s
        fed = intake.feed(hs(p.Heartbeat(), t), t)
        relayed += [c.stamp for c in fed.intents if c.kind == IntentKind.HEARTBEAT]
        presence += [(c.value, c.stamp) for c in fed.intents if c.kind == IntentKind.PRESENCE]
        presence += [(c.value, c.stamp) for c in intake.check(t)]
        t = round(t + 0.2, 9)
    assert np.all(np.diff(relayed) >= 0.5 - 1e-9) and len(relayed) == 5
    last = t - 0.2
    while t < 5.0:  # silence
        presence += [(c.value, c.stamp) for c in intake.check(t)]
        t = round(t + 0.01, 9)
    fed = intake.feed(hs(p.Heartbeat(), 5.0), 5.0)
    presence += [(c.value, c.stamp) for c in fed.intents if c.kind == IntentKind.PRESENCE]
    assert [v for v, _ in presence] == ["present", "lost", "present"]
    assert 1.0 < presence[1][1] - last <= 1.0 + 0.011  # detected within one check period


def test_feedback_rates_on_a_simulated_clock() -> None:
    outbox = FeedbackOutbox(FeedbackConfig(state_rate_hz=50.0), Frames(REG, BEAKERS))
    outbox.set_task("pouring", "homing", "waiting", "tap", (p.Expected("gesture", "tap"),))
    sent: dict[str, list[float]] = {}
    for i in range(1000):  # 1 s; the robot publishes at 100 Hz
        t = i * 1e-3
        if i % 10 == 0:
            outbox.set_robot_state(
                t, np.array([0.5, 0, 0.9]), np.array([0, 0, 0, 1.0]), np.zeros(6)
            )
        if i == 500:
            outbox.set_task("pouring", "pick", "acting")
        for b in outbox.due(t):
            sent.setdefault(p.body_type(b), []).append(t)
    assert len(sent["state"]) == 50 and np.max(np.diff(sent["state"])) <= 0.02 + 1e-9
    assert sent["task"] == [0.0, 0.5]  # at once on a change
    assert len(sent["holograms"]) == 1 and len(sent["heartbeat"]) == 2


def test_the_force_arrow_is_green_within_1_n_of_the_target_and_in_the_headset_frame() -> None:
    assert [force_color(v, 10.0) for v in (9.0, 10.99, 11.01, 8.9)] == ["green"] * 2 + ["red"] * 2
    assert force_color(12.0, 10.0, warning=3.0) == "yellow"
    assert force_color(12.0, None) == "white"
    outbox = FeedbackOutbox(frames=Frames(REG))
    outbox.set_force_display(ForceDisplay(target=10.0, axis=(1.0, 0.0, 0.0)))
    f_w = np.array([10.6, -2.0, 0.5])
    outbox.set_robot_state(
        1.0, np.array([0.5, 0.1, 0.9]), np.array([0, 0, 0, 1.0]), np.concatenate([f_w, np.zeros(3)])
    )
    (arrow,) = [h for h in outbox.holograms().items if isinstance(h, p.Arrow)]
    assert arrow.color == "green" and arrow.value == pytest.approx(10.6)
    np.testing.assert_allclose(REG.dir_to_world(arrow.vector), 0.01 * f_w, atol=1e-12)
    np.testing.assert_allclose(REG.point_to_world(arrow.origin), [0.5, 0.1, 0.9], atol=1e-12)
    outbox.set_robot_state(
        1.01, np.array([0.5, 0.1, 0.9]), np.array([0, 0, 0, 1.0]), np.array([12.0, 0, 0, 0, 0, 0])
    )
    (arrow,) = [h for h in outbox.holograms().items if isinstance(h, p.Arrow)]
    assert arrow.color == "red"
    # a non-finite robot sample is refused; the last good one stays
    outbox.set_robot_state(1.02, np.array([np.nan, 0, 0]), np.array([0, 0, 0, 1.0]), None)
    assert outbox.rejected_values == 1
