"""MOCA's cameras (issue 17 §1): headless backend, what each camera sees, JPEG and the
CompressedImage message, and the worker off the loop (stamps, no effect on the simulation).

Real MuJoCo rendering on the machine's headless OpenGL (EGL or OSMesa, ``.ci/run`` installs
them), real OpenCV, real child processes; no sleeps: the tests wait on the worker's frames
with generous timeouts and step the simulation in lockstep.
"""

from __future__ import annotations

import hashlib
import logging
import math

import mujoco
import numpy as np
import pytest

from hitl import keys, streams
from hitl import messages as m
from hitl.commands import Mode, PoseCommand
from robot_side.core import RobotConfig, RobotCore
from sim import SimWorld, build_model
from sim import camera as cam
from sim.camera import (
    BACKENDS,
    CAMERAS,
    CameraConfig,
    CameraRenderer,
    CameraWorker,
    RenderBackendError,
    RenderSettings,
    decode_jpeg,
    encode_jpeg,
    select_backend,
)

TIMEOUT = 120.0  # s to wait for a frame: generous, the machine is shared


@pytest.fixture(scope="module")
def backend() -> str:
    return select_backend()


@pytest.fixture(scope="module")
def table_model() -> mujoco.MjModel:
    return build_model("table")


@pytest.fixture(scope="module")
def renderer(backend: str, table_model: mujoco.MjModel) -> CameraRenderer:
    r = CameraRenderer(table_model, CAMERAS, RenderSettings(), backend)
    yield r
    r.close()


def geom_id(model: mujoco.MjModel, name: str) -> int:
    i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)
    assert i >= 0, name
    return i


def project(r: CameraRenderer, camera: str, p_world: np.ndarray) -> tuple[int, int]:
    """(row, col) where the pinhole model of ``camera`` (its pose from the model, vertical
    field of view ``cam_fovy``; MuJoCo camera: x right, y up, looking along -z) puts a point."""
    i = r.cam_ids[camera]
    c, R = r.data.cam_xpos[i], r.data.cam_xmat[i].reshape(3, 3)
    x, y, z = R.T @ (p_world - c)
    assert z < 0, "point behind the camera"
    h, w = r.settings.height, r.settings.width
    f = 0.5 * h / math.tan(math.radians(r.model.cam_fovy[i]) / 2)
    return int(round(h / 2 - f * y / -z - 0.5)), int(round(w / 2 + f * x / -z - 0.5))


def geom_point(r: CameraRenderer, geom: str, local: np.ndarray) -> np.ndarray:
    """World position of a point given in a geom's frame."""
    g = geom_id(r.model, geom)
    return r.data.geom_xpos[g] + r.data.geom_xmat[g].reshape(3, 3) @ local


def home_state(model: mujoco.MjModel) -> SimWorld:
    return SimWorld(model)


def reach_over_red_box(scene_model: mujoco.MjModel) -> RobotCore:
    """The controller brings the hand 25 cm above the red box, pointing down (3 s)."""
    core = RobotCore(RobotConfig(scene="table"), world=SimWorld(scene_model))
    core.request_mode(Mode.MANIPULATION)
    target = core.world.body_pose("box_red")[0] + np.array([0.0, 0.0, 0.25])
    down = np.array([1.0, 0.0, 0.0, 0.0])  # xyzw: pi about world x, hand z down
    for k in range(3000):
        if k % 10 == 0:
            core.apply(PoseCommand(position=target, quaternion=down, stamp=core.time))
        core.tick()
    assert np.linalg.norm(core.world.ee_pose()[0] - target) < 0.01
    return core


# ------------------------------------------------------------------------------ backend
def test_the_backend_is_chosen_by_trying_it_and_stated(monkeypatch, caplog, backend):
    monkeypatch.setattr(cam, "_chosen", None)
    monkeypatch.delenv("MUJOCO_GL", raising=False)
    with caplog.at_level(logging.INFO, logger="sim.camera"):
        chosen = select_backend()
    assert chosen in BACKENDS
    said = [r.getMessage() for r in caplog.records if r.name == "sim.camera"]
    assert any(f"MUJOCO_GL={chosen}" in s for s in said), said
    assert cam.backend_info() is not None and cam.backend_info()[0] == chosen
    assert cam.os.environ["MUJOCO_GL"] == chosen  # for child processes


def test_when_no_backend_can_render_the_error_is_one_line_with_each_reason(monkeypatch):
    # PyOpenGL pinned to a windowing platform: neither EGL nor OSMesa can work in this process
    monkeypatch.setattr(cam, "_chosen", None)
    monkeypatch.delenv("MUJOCO_GL", raising=False)
    monkeypatch.setenv("PYOPENGL_PLATFORM", "glx")
    with pytest.raises(RenderBackendError) as err:
        select_backend()
    text = str(err.value)
    assert "\n" not in text
    assert "egl:" in text and "osmesa:" in text and "PYOPENGL_PLATFORM" in text
    assert "apt-get" in text and "libegl1" in text and "libosmesa6" in text
    with pytest.raises(ValueError, match="unknown GL backend"):
        cam.probe_backend("vulkan")


# ------------------------------------------------------------------------- renderer
def test_both_cameras_render_a_non_blank_image_of_the_robot_and_the_table(renderer):
    w = home_state(renderer.model)
    renderer.set_state(w.data.qpos, w.data.qvel, w.time)
    for name in CAMERAS:
        img = renderer.render(name)
        assert img.shape == (240, 320, 3) and img.dtype == np.uint8
        assert img.std() > 10.0, name  # not a blank (single-colour) image
    seen = {n: set(np.unique(renderer.segmentation(n)).tolist()) for n in CAMERAS}
    g = {n: geom_id(renderer.model, n) for n in ("finger_left_pad", "finger_right_pad")}
    assert g["finger_left_pad"] in seen["camera_wrist"]
    assert g["finger_right_pad"] in seen["camera_wrist"]
    for name in ("table_top", "hand_palm", "base_chassis"):
        assert geom_id(renderer.model, name) in seen["camera_base"], name


def test_the_cameras_pose_and_field_of_view_put_things_where_a_pinhole_model_says(renderer):
    """The documented pose and fovy are what renders: points projected with the pinhole model
    land on pixels that show their geom (segmentation)."""
    w = home_state(renderer.model)
    renderer.set_state(w.data.qpos, w.data.qvel, w.time)
    seg = renderer.segmentation("camera_wrist")
    for pad in ("finger_left_pad", "finger_right_pad"):
        # a point on the pad's outer face, 1 cm from its tip (its half length is 2.7 cm)
        row, col = project(
            renderer, "camera_wrist", geom_point(renderer, pad, np.array([0.0, 0.0, 0.017]))
        )
        assert 0 <= row < 240 and 0 <= col < 320
        assert seg[row, col] == geom_id(renderer.model, pad), pad
    # the mast camera: the blue box, and the table top's far corners and near left corner
    # (the arm hides its middle and the red box)
    seg = renderer.segmentation("camera_base")
    row, col = project(renderer, "camera_base", w.body_pose("box_blue")[0])
    assert seg[row, col] == geom_id(renderer.model, "box_blue")
    top = geom_id(renderer.model, "table_top")
    for corner in ((1.25, 0.55), (1.25, -0.55), (0.75, 0.55)):  # top surface: z = 0.70 m
        row, col = project(renderer, "camera_base", np.array([*corner, 0.70]))
        assert seg[row, col] == top, corner


def test_the_wrist_camera_sees_the_object_under_the_hand(renderer, table_model):
    core = reach_over_red_box(table_model)
    d = core.world.data
    renderer.set_state(d.qpos, d.qvel, d.time)
    seg = renderer.segmentation("camera_wrist")
    box = geom_id(renderer.model, "box_red")
    row, col = project(renderer, "camera_wrist", core.world.body_pose("box_red")[0])
    assert seg[row, col] == box
    assert (seg == box).sum() > 500  # a 5 cm box 25 cm away: a few thousand pixels


def test_jpeg_decodes_back_to_the_image_at_both_sizes(backend, table_model):
    w = home_state(table_model)
    for width, height in ((320, 240), (640, 480)):
        with CameraRenderer(table_model, CAMERAS, RenderSettings(width, height), backend) as r:
            r.set_state(w.data.qpos, w.data.qvel)
            for name in CAMERAS:
                img = r.render(name)
                back = decode_jpeg(encode_jpeg(img, 85))
                assert back.shape == (height, width, 3) and back.dtype == np.uint8
                mse = float(np.mean((back.astype(float) - img) ** 2))
                assert 10 * math.log10(255**2 / mse) > 30.0  # quality 85: PSNR well above 30 dB
    with pytest.raises(ValueError, match="not a decodable image"):
        decode_jpeg(b"\xff\xd8 not a jpeg")
    with pytest.raises(ValueError):
        decode_jpeg(b"")


# ----------------------------------------------------------------------- message
def test_compressed_image_message_round_trip_and_bad_input(renderer):
    w = home_state(renderer.model)
    renderer.set_state(w.data.qpos, w.data.qvel)
    jpeg = encode_jpeg(renderer.render("camera_wrist"))
    msg = m.compressed_image(12.345, "camera_wrist", jpeg)
    wire = m.encode(msg)
    back = m.decode(wire, "sensor_msgs/msg/CompressedImage")
    stamp, frame_id, codec, data = m.compressed_image_payload(back)
    assert stamp == pytest.approx(12.345, abs=1e-9) and frame_id == "camera_wrist"
    assert codec == "jpeg" and data == jpeg
    assert decode_jpeg(data).shape == (240, 320, 3)
    assert m.image_codec("bgr8; jpeg compressed bgr8") == "jpeg"
    assert m.image_codec("PNG") == "png"
    for bad in ("bmp", "", "rgb8; "):
        with pytest.raises(ValueError, match="unsupported image format"):
            m.image_codec(bad)
    with pytest.raises(ValueError, match="empty image"):
        m.compressed_image(0.0, "camera_wrist", b"")
    empty = m.decode(
        m.encode(
            m.T.CompressedImage(
                header=m.header(0.0, "x"), format="jpeg", data=np.zeros(0, np.uint8)
            )
        ),
        "sensor_msgs/msg/CompressedImage",
    )
    with pytest.raises(ValueError, match="empty image"):
        m.compressed_image_payload(empty)
    with pytest.raises(Exception):  # noqa: B017 - truncated CDR: the decoder raises
        m.decode(wire[: len(wire) // 2 - 7], "sensor_msgs/msg/CompressedImage")


def test_the_camera_streams_are_in_the_stream_table():
    for name in CAMERAS:
        s = streams.stream("state", name)
        assert s.msgtype == "sensor_msgs/msg/CompressedImage" and s.frame == name
        assert keys.parse(keys.state("moca", name)) == ("moca", "state", name)


# ------------------------------------------------------------------------ worker
@pytest.mark.parametrize("mode", ["thread", "process"])
def test_frames_carry_the_stamp_of_the_state_they_were_rendered_from(mode, backend, table_model):
    """Lockstep: the arm falls under gravity (no torque), every tick is offered; each frame's
    stamp is its snapshot's simulation time, and its image is the rendering of that state
    (closer to it than to any other snapshot's)."""
    w = SimWorld(table_model)
    cfg = CameraConfig(mode=mode, with_rgb=True, backend=backend)
    states: dict[int, tuple[float, np.ndarray, np.ndarray]] = {}
    frames: dict[int, dict[str, cam.Frame]] = {}
    with CameraWorker(table_model, cfg) as worker:
        for _ in range(600):
            w.step()
            seq = worker.offer(w.data)
            if seq:
                states[seq] = (w.time, w.data.qpos.copy(), w.data.qvel.copy())
                frames[seq] = {}
                for name in CAMERAS:
                    f = worker.wait_frame(name, seq - 1, TIMEOUT)
                    assert f is not None, worker.error
                    frames[seq][name] = f
        assert worker.dropped == 0 and worker.error is None
    stamps = np.array([states[s][0] for s in sorted(states)])
    # one snapshot per 1/15 s of simulation time, at the first tick at or after each frame time
    due = stamps[0] + np.arange(len(stamps)) / 15
    assert len(stamps) == 9  # t = 1 ms .. 0.6 s
    assert np.all(stamps >= due - 1e-9) and np.all(stamps - 1e-3 < due - 1e-9)
    for seq, fs in frames.items():
        for name, f in fs.items():
            assert f.seq == seq and f.stamp == states[seq][0] and f.camera == name
            assert (f.width, f.height) == (320, 240) and f.rgb is not None
            assert decode_jpeg(f.jpeg).shape == (240, 320, 3)
    with CameraRenderer(table_model, CAMERAS, RenderSettings(), backend) as ref:
        for name in CAMERAS:
            refs = {}
            for seq, (t, qpos, qvel) in states.items():
                ref.set_state(qpos, qvel, t)
                refs[seq] = ref.render(name).astype(np.int16)
            for seq, fs in frames.items():
                err = {s: float(np.abs(fs[name].rgb - r).mean()) for s, r in refs.items()}
                assert min(err, key=err.get) == seq, (name, seq, err)


def trajectory_hash(core: RobotCore, ticks: int, worker: CameraWorker | None) -> str:
    core.request_mode(Mode.MANIPULATION)
    p0 = core.model.ee_pos.copy()
    down = np.array([1.0, 0.0, 0.0, 0.0])
    h = hashlib.sha256()
    d = core.world.data
    last = 0
    for k in range(ticks):
        if k % 10 == 0:
            t = core.time
            p = p0 + 0.05 * np.array([math.cos(4 * t) - 1.0, math.sin(4 * t), 0.0])
            core.apply(PoseCommand(position=p, quaternion=down, stamp=t))
        core.tick()
        if worker is not None:
            last = worker.offer(d) or last
        h.update(d.qpos.tobytes())
        h.update(d.qvel.tobytes())
        h.update(d.ctrl.tobytes())
    if worker is not None:
        assert worker.wait_frame(CAMERAS[-1], last - 1, TIMEOUT) is not None, worker.error
    return h.hexdigest()


@pytest.mark.parametrize("mode", ["thread", "process"])
def test_rendering_in_the_worker_does_not_change_the_simulation(mode, backend, table_model):
    alone = trajectory_hash(
        RobotCore(RobotConfig(scene="table"), world=SimWorld(table_model)), 1500, None
    )
    core = RobotCore(RobotConfig(scene="table"), world=SimWorld(table_model))
    cfg = CameraConfig(rate_hz=100.0, mode=mode, backend=backend)  # renders while it ticks
    with CameraWorker(core.world.model, cfg) as worker:
        with_camera = trajectory_hash(core, 1500, worker)
        assert worker.snapshots >= 150 and worker.frames >= 2
    assert with_camera == alone


# ------------------------------------------------------------------ bad settings
@pytest.mark.parametrize(
    "kwargs",
    [
        {"rate_hz": 0.0},
        {"rate_hz": float("nan")},
        {"jpeg_quality": 0},
        {"cameras": ()},
        {"cameras": ("camera_wrist", "camera_wrist")},
        {"mode": "gpu"},
        {"backend": "vulkan"},
        {"nice": 40},
    ],
)
def test_impossible_camera_settings_are_refused(kwargs):
    with pytest.raises(ValueError):
        CameraConfig(**kwargs)


def test_impossible_image_sizes_are_refused():
    for w, h in ((8, 240), (320, 0), (5000, 240)):
        with pytest.raises(ValueError, match="camera"):
            RenderSettings(w, h)


@pytest.mark.parametrize("mode", ["thread", "process"])
def test_an_unknown_camera_is_a_clear_error_at_start(mode, backend, table_model):
    worker = CameraWorker(
        table_model, CameraConfig(cameras=("camera_nose",), mode=mode, backend=backend)
    )
    with pytest.raises((KeyError, RenderBackendError), match="camera_nose"):
        worker.start()
    assert worker.offer(SimWorld(table_model).data) == 0  # nothing taken, nothing raised


def test_a_failing_frame_callback_is_counted_and_the_camera_goes_on(backend, table_model):
    def bad(frame: cam.Frame) -> None:
        raise RuntimeError("publisher down")

    w = SimWorld(table_model)
    cfg = CameraConfig(cameras=("camera_base",), mode="thread", backend=backend)
    with CameraWorker(table_model, cfg, on_frame=bad) as worker:
        for expect in (1, 2):
            seq = worker.submit(w.time, w.data.qpos, w.data.qvel)
            assert seq == expect
            assert worker.wait_frame("camera_base", seq - 1, TIMEOUT) is not None
            w.step(10)
        assert worker.callback_errors == 2 and worker.error is None


def test_frames_are_latest_only_a_snapshot_waiting_behind_a_busy_renderer_is_replaced(
    backend, table_model
):
    import threading

    entered, gate = threading.Event(), threading.Event()

    def slow_publisher(frame: cam.Frame) -> None:  # holds the renderer on its first frame
        entered.set()
        gate.wait(TIMEOUT)

    w = SimWorld(table_model)
    cfg = CameraConfig(cameras=("camera_base",), mode="thread", backend=backend)
    with CameraWorker(table_model, cfg, on_frame=slow_publisher) as worker:
        assert worker.submit(w.time, w.data.qpos, w.data.qvel) == 1
        assert entered.wait(TIMEOUT)  # the renderer is busy with snapshot 1
        stamps = {}
        for seq in (2, 3):
            w.step(5)
            assert worker.submit(w.time, w.data.qpos, w.data.qvel) == seq
            stamps[seq] = w.time
        assert worker.dropped == 1  # 3 replaced 2 before the renderer could take it
        gate.set()
        f = worker.wait_frame("camera_base", 1, TIMEOUT)
        assert f is not None and f.seq == 3 and f.stamp == stamps[3]
