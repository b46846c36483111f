"""Property-based fuzzing (hypothesis): every message decoder and the bus-boundary validation
with random bytes and with valid-shaped messages full of NaN, Inf and huge values; the
controller and the output limits with NaN, Inf, huge and indefinite inputs.

Properties: no exception escapes, no invalid command is accepted (an independent oracle checks
every accepted one), valid commands are accepted, and no torque is ever non-finite or beyond
the torque and torque-rate limits."""

from __future__ import annotations

import copy

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hitl import messages as m
from hitl.commands import (
    PRIORITY_BOUNDS,
    PRIORITY_PRESETS,
    BaseWrenchCommand,
    HandCommand,
    Mode,
    ModeCommand,
    PoseCommand,
    PriorityCommand,
    StiffnessCommand,
    TwistCommand,
)
from hitl.streams import STREAMS
from hitl.validation import QUAT_TOL, CommandIntake, IntakeLimits
from robot_side.controllers.whole_body_impedance import (
    PANDA_TAU_MAX,
    PANDA_TAU_RATE_MAX,
)
from robot_side.core import RobotConfig, RobotCore

FUZZ = settings(
    max_examples=300,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
NOW = 10.0  # the robot's clock (s) during intake fuzzing
LIM = IntakeLimits(stale_after=0.1)
CMD_STREAMS = ("pose", "twist", "stiffness", "base_wrench", "hand", "mode", "priority")

nasty = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([np.nan, np.inf, -np.inf, 1e308, -1e308, 1e300, 5e-324, 0.0, -0.0]),
    st.floats(-3.0, 3.0),
)
stamps = st.one_of(st.floats(NOW - 0.2, NOW + 0.2), st.floats(0.0, 1e6))


def _intake() -> CommandIntake:
    return CommandIntake(limits=LIM, clock=lambda: NOW)


def _valid(stream: str, cmd: object) -> bool:
    """Independent oracle: does an accepted command satisfy every documented invariant?"""
    stamp = cmd.stamp  # type: ignore[attr-defined]
    if not (np.isfinite(stamp) and abs(NOW - stamp) <= LIM.stale_after):
        return False
    if isinstance(cmd, PoseCommand):
        p, q = cmd.position, cmd.quaternion
        return bool(
            np.all(np.isfinite(p))
            and np.all(np.isfinite(q))
            and abs(np.linalg.norm(q) - 1.0) <= QUAT_TOL
            and np.all(p >= LIM.area_min)
            and np.all(p <= LIM.area_max)
        )
    if isinstance(cmd, TwistCommand):
        return bool(
            np.all(np.isfinite(cmd.linear))
            and np.all(np.isfinite(cmd.angular))
            and np.linalg.norm(cmd.linear) <= LIM.max_twist_linear
            and np.linalg.norm(cmd.angular) <= LIM.max_twist_angular
        )
    if isinstance(cmd, StiffnessCommand):
        k = cmd.stiffness
        return bool(
            k.shape == (6, 6)
            and np.all(np.isfinite(k))
            and np.array_equal(k, k.T)
            and np.linalg.eigvalsh(k)[0] > 0
            and np.max(np.abs(k)) <= LIM.max_stiffness_entry
        )
    if isinstance(cmd, BaseWrenchCommand):
        return bool(
            np.all(np.isfinite(cmd.force))
            and np.isfinite(cmd.torque_z)
            and np.max(np.abs(cmd.force)) <= LIM.max_base_force
            and abs(cmd.torque_z) <= LIM.max_base_torque
        )
    if isinstance(cmd, HandCommand):
        return bool(np.isfinite(cmd.closure) and 0.0 <= cmd.closure <= 1.0)
    if isinstance(cmd, ModeCommand):
        return isinstance(cmd.mode, Mode)
    if isinstance(cmd, PriorityCommand):
        w = cmd.weights
        lo, hi = PRIORITY_BOUNDS
        named = cmd.preset in PRIORITY_PRESETS and np.array_equal(w, PRIORITY_PRESETS[cmd.preset])
        return bool(
            w.shape == (4,)
            and np.all(np.isfinite(w))
            and (named or (cmd.preset == "custom" and np.all((w >= lo) & (w <= hi))))
        )
    return False


# ------------------------------------------------------------------ random bytes
@FUZZ
@given(
    stream=st.sampled_from((*CMD_STREAMS, "nope", "")),
    payload=st.binary(max_size=400),
    attachment=st.one_of(st.none(), st.binary(max_size=40)),
)
def test_intake_random_bytes_never_raise_and_accept_nothing_invalid(stream, payload, attachment):
    intake = _intake()
    cmd = intake.accept(stream, payload, attachment)
    assert cmd is None or _valid(stream, cmd)
    assert intake.accepted + intake.rejected.total == 1


@FUZZ
@given(
    msgtype=st.sampled_from(sorted({s.msgtype for s in STREAMS} | set(m.hitl_msg_files()))),
    payload=st.one_of(
        st.binary(max_size=300),
        # a valid CDR header followed by huge sequence/string lengths
        st.builds(
            lambda n, tail: b"\x00\x01\x00\x00" + n.to_bytes(4, "little") + tail,
            st.integers(0, 2**32 - 1),
            st.binary(max_size=64),
        ),
    ),
)
def test_every_decoder_raises_only_ordinary_exceptions(msgtype, payload):
    try:
        m.decode(payload, msgtype)
    except Exception:  # noqa: BLE001 - what the intake turns into a rejection
        pass


# --------------------------------------------------------- valid-shaped messages
vec3 = st.lists(nasty, min_size=3, max_size=3).map(np.array)
quat = st.one_of(
    st.lists(nasty, min_size=4, max_size=4).map(np.array),
    st.lists(st.floats(-1, 1), min_size=4, max_size=4)
    .map(np.array)
    .filter(lambda q: np.linalg.norm(q) > 1e-3)
    .map(lambda q: q / np.linalg.norm(q)),
)
mat6 = st.one_of(
    st.lists(nasty, min_size=36, max_size=36).map(lambda v: np.array(v).reshape(6, 6)),
    st.lists(nasty, min_size=36, max_size=36).map(
        lambda v: (lambda a: a + a.T)(np.array(v).reshape(6, 6))
    ),
    st.lists(st.floats(-50, 50), min_size=6, max_size=6).map(np.diag),  # indefinite diagonals
)
frames = st.sampled_from(["world", "base", "", "map"])


@st.composite
def messages(draw):
    stream = draw(st.sampled_from(CMD_STREAMS))
    t = draw(stamps)
    frame = draw(frames)
    if stream == "pose":
        msg = m.pose_stamped(t, frame, draw(vec3), draw(quat))
    elif stream == "twist":
        msg = m.twist_stamped(t, frame, draw(vec3), draw(vec3))
    elif stream == "stiffness":
        msg = m.stiffness(t, frame, draw(mat6))
    elif stream == "base_wrench":
        msg = m.wrench_stamped(t, frame, draw(vec3), draw(vec3))
    elif stream == "hand":
        msg = m.hand(t, draw(nasty))
    elif stream == "priority":
        name = draw(st.sampled_from([*PRIORITY_PRESETS, "", "custom", "forklift"]))
        msg = m.priority(t, name, draw(st.lists(nasty, min_size=4, max_size=4)))
    else:
        msg = m.mode(t, draw(st.sampled_from([*(x.value for x in Mode), "fly", ""])), "fuzz")
    return stream, m.encode(msg)


@FUZZ
@given(sample=messages(), seq=st.integers(0, 2**64 - 1), source=st.text(max_size=8))
def test_valid_shaped_messages_with_bad_numbers_are_never_accepted_invalid(sample, seq, source):
    stream, payload = sample
    intake = _intake()
    cmd = intake.accept(stream, payload, m.encode_attachment(seq, source))
    assert cmd is None or _valid(stream, cmd), (stream, cmd)


good_pos = st.tuples(st.floats(-5, 5), st.floats(-5, 5), st.floats(0.1, 1.9)).map(np.array)
spd = st.lists(st.floats(-10, 10), min_size=36, max_size=36).map(
    lambda v: (lambda a: a @ a.T + 10.0 * np.eye(6))(np.array(v).reshape(6, 6))
)


def _unit(q: np.ndarray) -> bool:
    return abs(float(np.linalg.norm(q)) - 1.0) < 1e-9


@st.composite
def good_commands(draw):
    t = draw(st.floats(NOW - 0.09, NOW))
    kind = draw(st.sampled_from(CMD_STREAMS))
    if kind == "pose":
        q = draw(quat.filter(lambda q: bool(np.all(np.isfinite(q))) and _unit(q)))
        return PoseCommand(draw(good_pos), q, t)
    if kind == "twist":
        return TwistCommand(np.full(3, draw(st.floats(-1, 1))), np.zeros(3), t)
    if kind == "stiffness":
        return StiffnessCommand(draw(spd), t)
    if kind == "base_wrench":
        return BaseWrenchCommand(np.array([draw(st.floats(-999, 999)), 0.0]), 0.0, t)
    if kind == "hand":
        return HandCommand(draw(st.floats(0, 1)), t)
    if kind == "priority":
        if draw(st.booleans()):
            name = draw(st.sampled_from(list(PRIORITY_PRESETS)))
            return PriorityCommand(np.array(PRIORITY_PRESETS[name]), name, t)
        w = draw(st.lists(st.floats(*PRIORITY_BOUNDS), min_size=4, max_size=4))
        return PriorityCommand(np.array(w), "custom", t)
    return ModeCommand(draw(st.sampled_from(list(Mode))), "fuzz", t)


@FUZZ
@given(cmd=good_commands())
def test_valid_commands_are_accepted(cmd):
    from hitl.validation import encode_command

    stream, msg = encode_command(cmd)
    got = _intake().accept(stream, m.encode(msg), m.encode_attachment(1, "op"))
    assert got is not None and _valid(stream, got)


# -------------------------------------------------------------------- controller
@pytest.fixture(scope="module")
def core() -> RobotCore:
    c = RobotCore(RobotConfig(scene="empty"))
    c.run(0.05)
    return c


class _View:
    """A ModelView snapshot that the fuzzer may corrupt."""

    def __init__(self, model) -> None:
        for name in ("M", "C", "g", "J", "dJ", "ee_pos", "ee_rot"):
            setattr(self, name, np.array(getattr(model, name), dtype=np.float64))


corruptions = st.lists(
    st.tuples(
        st.sampled_from(["q", "v", "M", "C", "g", "J", "dJ", "ee_pos", "ee_rot", "indefinite"]),
        nasty,
        st.integers(0, 99),
    ),
    min_size=1,
    max_size=4,
)


@settings(max_examples=200, deadline=None, suppress_health_check=list(HealthCheck))
@given(
    q_arm=st.lists(st.floats(-2.5, 2.5), min_size=7, max_size=7),
    v_scale=st.floats(0, 3),
    bad=corruptions,
    goals=st.lists(st.tuples(st.sampled_from(["pose", "k", "ff"]), nasty), max_size=3),
)
def test_controller_with_nan_inf_huge_indefinite_inputs_gives_bounded_torque(
    core, q_arm, v_scale, bad, goals
):
    ctrl = copy.deepcopy(core.ctrl)
    ctrl.limits = copy.deepcopy(core.limits)
    model = core.model
    rng = np.random.default_rng(len(bad))
    q = core.world.q.copy()
    q[3:] = q_arm
    v = v_scale * rng.normal(size=10)
    model.update(q, v)
    view = _View(model)
    tau0 = ctrl.compute(view, q, v, core.dt).tau_arm.copy()
    assert np.all(np.isfinite(tau0))
    for what, x, i in bad:
        if what == "q":
            q[i % 10] = x
        elif what == "v":
            v[i % 10] = x
        elif what == "indefinite":
            view.M[3 + i % 7, 3 + i % 7] = -abs(x) if np.isfinite(x) else -1.0
        else:
            arr = getattr(view, what)
            arr.flat[i % arr.size] = x
    for what, x in goals:
        if what == "pose":
            ctrl.set_pose_target(np.full(3, x), np.full((3, 3), x))
        elif what == "k":
            ctrl.set_stiffness(np.full((6, 6), x))
        else:
            ctrl.set_velocity_feedforward(np.full(6, x))
    prev = ctrl.tau_prev.copy()
    for _ in range(3):
        out = ctrl.compute(view, q, v, core.dt)
        tau = out.tau_arm
        assert np.all(np.isfinite(tau)) and np.all(np.isfinite(out.tau_base))
        assert np.all(np.abs(tau) <= PANDA_TAU_MAX + 1e-9)
        assert np.all(np.abs(tau - prev) <= PANDA_TAU_RATE_MAX * core.dt + 1e-9)
        prev = tau.copy()
    # the controller's own state stays usable: a clean tick is finite again
    model.update(core.world.q, core.world.v)
    out = ctrl.compute(_View(model), core.world.q, core.world.v, core.dt)
    assert np.all(np.isfinite(out.tau_arm)) and np.all(np.isfinite(ctrl.p_d))


@FUZZ
@given(v=st.lists(nasty, min_size=3, max_size=3), h=st.floats(1e-4, 1e-2), hold=st.booleans())
def test_base_limiter_output_is_finite_and_bounded(core, v, h, hold):
    lim = copy.deepcopy(core.limits)
    prev = lim.limit_base(np.zeros(3), h, False).copy()
    out = lim.limit_base(np.array(v), h, hold)
    c = lim.cfg
    assert np.all(np.isfinite(out))
    assert np.hypot(out[0], out[1]) <= c.base_speed[0] + 1e-12 and abs(out[2]) <= c.base_speed[1]
    assert np.hypot(*(out[:2] - prev[:2])) <= c.base_accel[0] * h + 1e-12


@settings(max_examples=25, deadline=None, suppress_health_check=list(HealthCheck))
@given(
    cmds=st.lists(
        st.one_of(
            st.builds(PoseCommand, st.just(np.array([np.nan, 0, 1.0])), quat),
            st.builds(PoseCommand, vec3, quat),
            st.builds(StiffnessCommand, mat6),
            st.builds(TwistCommand, vec3, vec3),
            st.builds(BaseWrenchCommand, vec3.map(lambda a: a[:2]), nasty),
            st.builds(ModeCommand, st.sampled_from(list(Mode))),
            st.builds(PriorityCommand, st.lists(nasty, min_size=4, max_size=4).map(np.array)),
        ),
        min_size=1,
        max_size=5,
    )
)
def test_robot_core_behind_no_validation_keeps_finite_torque_and_mujoco_clean(cmds):
    """Garbage applied to the core directly (as if validation were bypassed): the controller
    refuses non-finite goals, the torque stays finite, MuJoCo raises no warning."""
    c = RobotCore(RobotConfig(scene="empty"))
    for cmd in cmds:
        c.apply(cmd)
        for _ in range(20):
            out = c.tick()
            assert np.all(np.isfinite(out.tau_arm)) and np.all(np.isfinite(c.v_base_out))
    assert all(n == 0 for n in c.world.warnings().values()), c.world.warnings()
