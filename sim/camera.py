"""MOCA's cameras rendered offscreen, JPEG-encoded, off the 1 kHz loop (issue 17 §1).

Three parts, each usable alone:

- :func:`select_backend` picks the headless OpenGL backend by trying it: EGL first, OSMesa
  otherwise (an explicit ``MUJOCO_GL=egl|osmesa`` narrows the choice to that one). Each
  candidate is tried in a fresh interpreter (``python -m sim.camera --probe NAME``) that creates
  the context and renders a red box through this module's renderer: PyOpenGL binds its platform
  once per process, so a failed in-process attempt would spoil the next one, and a broken
  driver that crashes takes down only the probe. The choice is logged (logger ``sim.camera``,
  INFO) with the GL renderer string, exported as ``MUJOCO_GL`` / ``PYOPENGL_PLATFORM`` for
  child processes, and kept for the process. When none works, :class:`RenderBackendError` says
  so in one line with each backend's reason and the Debian packages to install.
- :class:`CameraRenderer` renders the MJCF's fixed cameras (``camera_wrist``, ``camera_base``;
  poses in ``sim/README.md``) of its **own copy** of the model and its own ``MjData``, into
  (height, width, 3) uint8 RGB arrays, top row first. It drives MuJoCo's renderer
  (``mjv_updateScene``, ``mjr_render``, ``mjr_readPixels``: the calls ``mujoco.Renderer``
  makes) on a GL context of the chosen backend that it creates itself, because
  ``mujoco.Renderer`` binds its backend when ``mujoco`` is first imported (``MUJOCO_GL`` is read
  at import), and every process of this project imports ``mujoco`` (through ``sim``) long
  before a camera is configured.
- :class:`CameraWorker` renders off the loop from a copy of the state: the loop hands it the
  latest state with one cheap call per tick (:meth:`CameraWorker.offer`: a float compare, and
  at the camera rate a copy of qpos/qvel under a lock the loop never waits for); the renderer
  copies it into its own ``MjData``, runs ``mj_forward``, renders every camera, encodes JPEG
  (OpenCV) and hands out :class:`Frame` objects stamped with the simulation time of the state
  they show. By default the renderer is a child process (``mode="process"``: the snapshot
  crosses in shared memory); ``mode="thread"`` keeps it in a thread of the loop's process,
  where it shares the GIL with the loop (``benchmarks/bench_camera.py`` measures both; the
  figures are in ``sim/README.md``). The loop's ``MjData`` is never touched by the renderer.

Camera frames are MuJoCo's: x right, y up in the image, looking along -z.
"""

from __future__ import annotations

import copy
import logging
import math
import os
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import cv2
import mujoco
import numpy as np
from numpy.typing import NDArray

log = logging.getLogger("sim.camera")

#: The robot's cameras in ``sim/models/moca.xml`` (names are the same in every scene).
CAMERAS: tuple[str, ...] = ("camera_wrist", "camera_base")
#: Headless OpenGL backends, in the order they are tried.
BACKENDS: tuple[str, ...] = ("egl", "osmesa")
#: Debian packages each backend needs (``.ci/run`` installs them).
BACKEND_PACKAGES: dict[str, str] = {"egl": "libegl1 libgl1-mesa-dri", "osmesa": "libosmesa6"}

RGB = NDArray[np.uint8]


class RenderBackendError(RuntimeError):
    """No headless OpenGL backend works here (the message says why for each one)."""


# ------------------------------------------------------------------ backend
_chosen: tuple[str, str] | None = None  # (backend, GL renderer string) of this process
_choose_lock = threading.Lock()


_PROBE_OK = "probe ok:"
_PROBE_FAIL = "probe failed:"


def _probe_command(name: str) -> list[str]:
    return [sys.executable, "-m", "sim.camera", "--probe", name]


def probe_backend(
    name: str, timeout: float = 60.0, env: dict[str, str] | None = None
) -> tuple[bool, str]:
    """Try backend ``name`` in a fresh interpreter: (works, GL renderer string or why not).

    The child inherits this process's environment with ``MUJOCO_GL=name``, and
    ``PYOPENGL_PLATFORM=name`` unless this process has it set (then PyOpenGL can use only
    that platform here, and the probe must see the same); ``env`` adds to it.
    """
    if name not in BACKENDS:
        raise ValueError(f"unknown GL backend {name!r}; expected one of {BACKENDS}")
    child_env = {"PYOPENGL_PLATFORM": name, **os.environ, "MUJOCO_GL": name, **(env or {})}
    try:
        res = subprocess.run(
            _probe_command(name),
            env=child_env,
            capture_output=True,
            text=True,
            timeout=timeout,
            check=False,
        )
    except subprocess.TimeoutExpired:
        return False, f"no answer within {timeout:g} s"
    for line in res.stdout.splitlines():
        if line.startswith(_PROBE_OK) and res.returncode == 0:
            return True, line[len(_PROBE_OK) :].strip()
        if line.startswith(_PROBE_FAIL):
            return False, line[len(_PROBE_FAIL) :].strip()
    lines = [ln.strip() for ln in res.stderr.splitlines() if ln.strip()]
    return False, lines[-1] if lines else f"probe exit status {res.returncode}"


def select_backend(candidates: Sequence[str] | None = None, timeout: float = 60.0) -> str:
    """The headless GL backend this process renders with ("egl" or "osmesa"), chosen once.

    Candidates: ``candidates`` if given; else ``MUJOCO_GL`` if it names one of
    :data:`BACKENDS`; else ``PYOPENGL_PLATFORM`` if set to one (PyOpenGL can use only that one
    in this process); else EGL then OSMesa. The first that renders wins; it is logged at INFO
    and exported as ``MUJOCO_GL`` (and ``PYOPENGL_PLATFORM`` when unset). Raises
    :class:`RenderBackendError` when none works.
    """
    global _chosen
    with _choose_lock:
        if _chosen is not None and (candidates is None or _chosen[0] in candidates):
            return _chosen[0]
        if candidates is None:
            gl = os.environ.get("MUJOCO_GL", "").strip().lower()
            pinned = os.environ.get("PYOPENGL_PLATFORM", "").strip().lower()
            if gl in BACKENDS:
                candidates = (gl,)
            elif pinned in BACKENDS:
                candidates = (pinned,)
            else:
                if gl:
                    log.warning("MUJOCO_GL=%s is not a headless backend; trying %s", gl, BACKENDS)
                candidates = BACKENDS
        reasons: list[str] = []
        for name in candidates:
            ok, info = probe_backend(name, timeout)
            if ok:
                os.environ["MUJOCO_GL"] = name
                os.environ.setdefault("PYOPENGL_PLATFORM", name)
                _chosen = (name, info)
                log.info("camera rendering: MUJOCO_GL=%s (%s)", name, info)
                return name
            reasons.append(f"{name}: {info}")
        pkgs = " / ".join(f"{BACKEND_PACKAGES[n]} for {n}" for n in candidates if n in BACKENDS)
        raise RenderBackendError(
            f"no headless OpenGL backend works ({'; '.join(reasons) or 'none tried'}) "
            f"(install {pkgs or 'libegl1 libgl1-mesa-dri'} with apt-get)"
        )


def backend_info() -> tuple[str, str] | None:
    """(backend, GL renderer string) chosen in this process, or None before the choice."""
    return _chosen


def _gl_context(name: str, width: int, height: int) -> Any:
    """A current GL context of backend ``name`` for this thread (``mujoco.egl``/``osmesa``)."""
    if name == "egl":
        from mujoco.egl import GLContext
    elif name == "osmesa":
        from mujoco.osmesa import GLContext  # type: ignore[no-redef]
    else:
        raise ValueError(f"unknown GL backend {name!r}; expected one of {BACKENDS}")
    ctx = GLContext(width, height)
    ctx.make_current()
    return ctx


# ----------------------------------------------------------------- renderer
@dataclass(frozen=True, slots=True)
class RenderSettings:
    """Image size [px] and rendering quality.

    Defaults favour a software rasteriser (Mesa llvmpipe here): shadows cost about 2x the plain
    render with a 1024² shadow map (15-20x with MuJoCo's default 4096²), the floor's reflection
    (a second scene pass) about 1.5x, 4x multisampling about 2x; see ``sim/README.md``.
    """

    width: int = 320
    height: int = 240
    shadows: bool = False
    shadow_size: int = 1024  # px, side of the shadow map (MuJoCo's default 4096² costs 15-20x)
    reflections: bool = False
    samples: int = 0  # multisample anti-aliasing (0: off)

    def __post_init__(self) -> None:
        if not (isinstance(self.shadow_size, int) and 64 <= self.shadow_size <= 8192):
            raise ValueError(
                f"shadow_size must be an integer in 64..8192 px, got {self.shadow_size!r}"
            )
        for what, v in (("width", self.width), ("height", self.height)):
            if not (isinstance(v, int) and 16 <= v <= 4096):
                raise ValueError(f"camera {what} must be an integer in 16..4096 px, got {v!r}")
        if not (isinstance(self.samples, int) and 0 <= self.samples <= 16):
            raise ValueError(f"samples must be an integer in 0..16, got {self.samples!r}")


class CameraRenderer:
    """Offscreen renderer of the model's fixed cameras, on its own model copy and MjData.

    The GL context belongs to the thread that creates the renderer: create it, and call
    :meth:`render`, in one thread. ``set_state`` copies a state in (the model's qpos/qvel
    layout) and runs ``mj_forward``; :meth:`render` draws one camera into RGB.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        cameras: Sequence[str] = CAMERAS,
        settings: RenderSettings | None = None,
        backend: str | None = None,
    ) -> None:
        self.settings = s = settings or RenderSettings()
        self.backend = backend or select_backend()
        # own copy: offscreen buffer size and quality are set on it, never on the loop's model
        self.model = m = copy.deepcopy(model)
        self.data = mujoco.MjData(m)
        self.cam_ids: dict[str, int] = {}
        for name in cameras:
            i = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_CAMERA, name)
            if i < 0:
                have = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_CAMERA, k) for k in range(m.ncam)]
                raise KeyError(f"camera {name!r} not in the model (cameras: {have})")
            self.cam_ids[name] = i
        m.vis.global_.offwidth = max(int(m.vis.global_.offwidth), s.width)
        m.vis.global_.offheight = max(int(m.vis.global_.offheight), s.height)
        m.vis.quality.offsamples = s.samples
        m.vis.quality.shadowsize = s.shadow_size
        self._ctx: Any = None
        self._con: Any = None
        try:
            self._ctx = _gl_context(self.backend, s.width, s.height)
            self._con = mujoco.MjrContext(m, mujoco.mjtFontScale.mjFONTSCALE_50.value)
        except Exception as exc:
            self.close()
            raise RenderBackendError(
                f"cannot create a {self.backend} GL context in this process: {exc}"
            ) from exc
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN.value, self._con)
        self._scene = mujoco.MjvScene(m, maxgeom=max(1000, 2 * m.ngeom))
        self._opt = mujoco.MjvOption()
        self._opt.sitegroup[:] = 0  # sites are markers (EE, F/T), not things a camera sees
        self._cam = mujoco.MjvCamera()
        self._cam.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self._rect = mujoco.MjrRect(0, 0, s.width, s.height)
        self._raw = np.empty((s.height, s.width, 3), dtype=np.uint8)

    def set_state(self, qpos: np.ndarray, qvel: np.ndarray | None = None, t: float = 0.0) -> None:
        """Copy a state in (qpos (nq,), qvel (nv,), time [s]) and compute its kinematics."""
        d = self.data
        d.qpos[:] = qpos
        if qvel is not None:
            d.qvel[:] = qvel
        d.time = t
        mujoco.mj_forward(self.model, d)

    def _draw(self, camera: str, segmentation: bool) -> None:
        if self._con is None:
            raise RuntimeError("renderer is closed")
        self._ctx.make_current()
        self._cam.fixedcamid = self.cam_ids[camera]
        scn = self._scene
        mujoco.mjv_updateScene(
            self.model,
            self.data,
            self._opt,
            None,
            self._cam,
            mujoco.mjtCatBit.mjCAT_ALL.value,
            scn,
        )
        flags = scn.flags
        flags[mujoco.mjtRndFlag.mjRND_SHADOW] = self.settings.shadows and not segmentation
        flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = self.settings.reflections and not segmentation
        flags[mujoco.mjtRndFlag.mjRND_SKYBOX] = not segmentation
        flags[mujoco.mjtRndFlag.mjRND_SEGMENT] = segmentation
        flags[mujoco.mjtRndFlag.mjRND_IDCOLOR] = segmentation
        mujoco.mjr_render(self._rect, scn, self._con)
        mujoco.mjr_readPixels(self._raw, None, self._rect, self._con)

    def render(self, camera: str, out: RGB | None = None) -> RGB:
        """Camera ``camera``'s image of the current state: (height, width, 3) uint8 RGB, top
        row first (into ``out`` if given, else a new array)."""
        self._draw(camera, segmentation=False)
        if out is None:
            return self._raw[::-1].copy()
        np.copyto(out, self._raw[::-1])
        return out

    def segmentation(self, camera: str) -> NDArray[np.int32]:
        """(height, width) id of the geom each pixel of ``camera`` shows (-1: none, the sky)."""
        self._draw(camera, segmentation=True)
        px = self._raw[::-1].astype(np.int32)
        seg = px[..., 0] + 256 * px[..., 1] + 65536 * px[..., 2] - 1  # scene geom index
        geoms = self._scene.geoms
        lut = np.full(self._scene.ngeom + 1, -1, dtype=np.int32)
        for i in range(self._scene.ngeom):
            if geoms[i].objtype == mujoco.mjtObj.mjOBJ_GEOM:
                lut[i] = geoms[i].objid
        seg = np.where((seg >= 0) & (seg < self._scene.ngeom), seg, self._scene.ngeom)
        return lut[seg]

    def close(self) -> None:
        """Free the GL resources (safe to call twice)."""
        if self._con is not None and self._ctx is not None:
            self._ctx.make_current()
            self._con.free()
        self._con = None
        if self._ctx is not None:
            self._ctx.free()
        self._ctx = None

    def __enter__(self) -> CameraRenderer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


# --------------------------------------------------------------------- JPEG
def encode_jpeg(rgb: RGB, quality: int = 85) -> bytes:
    """JPEG bytes of an (h, w, 3) uint8 RGB image (OpenCV, baseline JPEG, 4:2:0)."""
    ok, buf = cv2.imencode(
        ".jpg", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, int(quality)]
    )
    if not ok:
        raise ValueError(f"JPEG encoding failed for an image of shape {rgb.shape}")
    return buf.tobytes()


def decode_jpeg(data: bytes | bytearray | memoryview | np.ndarray) -> RGB:
    """(h, w, 3) uint8 RGB of JPEG (or PNG) bytes; ValueError if they are not an image."""
    arr = np.frombuffer(data, dtype=np.uint8) if not isinstance(data, np.ndarray) else data
    img = cv2.imdecode(arr, cv2.IMREAD_COLOR) if arr.size else None
    if img is None:
        raise ValueError(f"not a decodable image ({arr.size} bytes)")
    return np.asarray(cv2.cvtColor(img, cv2.COLOR_BGR2RGB), dtype=np.uint8)


# ------------------------------------------------------------------- worker
MODES: tuple[str, ...] = ("process", "thread")


@dataclass(frozen=True, slots=True)
class CameraConfig:
    """What the camera worker renders and where.

    cameras: MJCF camera names. rate_hz: frames per second of simulation time. render: image
    size and quality. jpeg_quality: 1..100. backend: None = :func:`select_backend`. mode:
    ``process`` (a child process renders; the loop's process keeps only the snapshot copy and
    a receiver thread) or ``thread`` (a thread of the loop's process renders; it shares the
    GIL with the loop). ``benchmarks/bench_camera.py`` measures both; see ``sim/README.md``.
    with_rgb: frames carry the RGB image as well as the JPEG (in process mode it then crosses
    the pipe too: 230 kB per camera at 320 x 240). nice: niceness the renderer adds to its
    thread (Linux: per thread; the software rasteriser's threads, which it creates, inherit
    it), so that under CPU contention the loop wins.
    """

    cameras: tuple[str, ...] = CAMERAS
    rate_hz: float = 15.0
    render: RenderSettings = RenderSettings()
    jpeg_quality: int = 85
    backend: str | None = None
    mode: str = "process"
    with_rgb: bool = False
    nice: int = 10

    def __post_init__(self) -> None:
        if not self.cameras or len(set(self.cameras)) != len(self.cameras):
            raise ValueError(f"cameras must be distinct names, got {self.cameras!r}")
        if not (math.isfinite(self.rate_hz) and 0.0 < self.rate_hz <= 1000.0):
            raise ValueError(f"camera rate must be in (0, 1000] Hz, got {self.rate_hz!r}")
        if not (isinstance(self.jpeg_quality, int) and 1 <= self.jpeg_quality <= 100):
            raise ValueError(f"JPEG quality must be an integer in 1..100, got {self.jpeg_quality}")
        if self.backend is not None and self.backend not in BACKENDS:
            raise ValueError(f"unknown GL backend {self.backend!r}; expected one of {BACKENDS}")
        if self.mode not in MODES:
            raise ValueError(f"unknown camera mode {self.mode!r}; expected one of {MODES}")
        if not (isinstance(self.nice, int) and 0 <= self.nice <= 19):
            raise ValueError(f"nice must be an integer in 0..19, got {self.nice!r}")


@dataclass(frozen=True, slots=True)
class Frame:
    """One camera image.

    seq: the snapshot it was rendered from (1, 2, ...; every camera of a snapshot shares it).
    stamp: simulation time [s] of that state (the render stamp). wall_time: ``time.time()``
    [s] when rendering of the snapshot began. render_s / encode_s: wall time [s] this
    camera's render (scene update, draw, read-back) and JPEG encoding took. jpeg: the JPEG
    bytes; rgb: the image, (height, width, 3) uint8, top row first, read-only (None unless
    ``CameraConfig.with_rgb``). width, height: px.
    """

    camera: str
    seq: int
    stamp: float
    wall_time: float
    render_s: float
    encode_s: float
    width: int
    height: int
    jpeg: bytes
    rgb: RGB | None = None


# the snapshot buffer: [seq, pending, t, stop, qpos (nq), qvel (nv)] float64
_SEQ, _PENDING, _TIME, _STOP, _HDR = 0, 1, 2, 3, 4


class _Snapshot:
    """The latest state, in a float64 buffer behind a lock (a thread lock, or a process lock
    over shared memory). The writer never waits for the lock; the reader copies out."""

    def __init__(self, buf: NDArray[np.float64], nq: int, nv: int, lock: Any) -> None:
        self.buf, self.nq, self.nv, self.lock = buf, nq, nv, lock
        self.qpos = buf[_HDR : _HDR + nq]
        self.qvel = buf[_HDR + nq : _HDR + nq + nv]

    def put(self, t: float, qpos: np.ndarray, qvel: np.ndarray) -> tuple[int, bool]:
        """(seq, replaced a snapshot not yet taken); seq 0: the reader held the lock."""
        if not self.lock.acquire(False):
            return 0, False
        try:
            b = self.buf
            self.qpos[:] = qpos
            self.qvel[:] = qvel
            b[_TIME] = t
            replaced = bool(b[_PENDING])
            b[_PENDING] = 1.0
            b[_SEQ] += 1.0
            return int(b[_SEQ]), replaced
        finally:
            self.lock.release()

    def take(self, data: mujoco.MjData) -> tuple[int, float] | None:
        """Copy the pending snapshot into ``data`` (qpos, qvel, time): (seq, t), or None."""
        with self.lock:
            b = self.buf
            if not b[_PENDING]:
                return None
            data.qpos[:] = self.qpos
            data.qvel[:] = self.qvel
            data.time = t = float(b[_TIME])
            b[_PENDING] = 0.0
            return int(b[_SEQ]), t

    def request_stop(self) -> None:
        with self.lock:
            self.buf[_STOP] = 1.0

    @property
    def stopping(self) -> bool:
        return bool(self.buf[_STOP])


def _serve(
    model: mujoco.MjModel,
    cfg: CameraConfig,
    backend: str,
    snap: _Snapshot,
    wake: Any,
    emit: Callable[[Frame], None],
    ready: Callable[[BaseException | None], None],
    alive: Callable[[], bool] = lambda: True,
) -> None:
    """The camera loop (a worker thread, or the child process's main thread): wait for a
    snapshot, render and encode every camera, ``emit`` each frame. ``ready`` is called once
    with None when the GL context is up, or with what prevented it."""
    try:
        if cfg.nice and hasattr(os, "setpriority"):
            tid = threading.get_native_id()
            os.setpriority(os.PRIO_PROCESS, tid, os.getpriority(os.PRIO_PROCESS, tid) + cfg.nice)
        renderer = CameraRenderer(model, cfg.cameras, cfg.render, backend)
    except BaseException as exc:
        ready(exc)
        return
    ready(None)
    perf = time.perf_counter
    data = renderer.data
    try:
        while not snap.stopping:
            if not wake.acquire(timeout=1.0):
                if not alive():
                    break
                continue
            while wake.acquire(False):  # fold queued wake-ups: latest-only
                pass
            if snap.stopping:
                break
            got = snap.take(data)
            if got is None:
                continue
            seq, stamp = got
            mujoco.mj_forward(renderer.model, data)
            wall = time.time()
            for cam in cfg.cameras:
                t0 = perf()
                rgb = renderer.render(cam)
                t1 = perf()
                jpeg = encode_jpeg(rgb, cfg.jpeg_quality)
                t2 = perf()
                rgb.flags.writeable = False
                h, w = rgb.shape[:2]
                img = rgb if cfg.with_rgb else None
                emit(Frame(cam, seq, stamp, wall, t1 - t0, t2 - t1, w, h, jpeg, img))
    finally:
        renderer.close()


def _child_main(
    model: mujoco.MjModel,
    cfg: CameraConfig,
    backend: str,
    shm_name: str,
    lock: Any,
    wake: Any,
    conn: Any,
    parent: int,
) -> None:
    """Entry of the camera process: serve snapshots from shared memory, send frames back."""
    from multiprocessing import shared_memory

    shm = shared_memory.SharedMemory(name=shm_name)
    try:
        n = _HDR + model.nq + model.nv
        buf = np.ndarray((n,), dtype=np.float64, buffer=shm.buf)
        snap = _Snapshot(buf, model.nq, model.nv, lock)

        def ready(exc: BaseException | None) -> None:
            conn.send(("ready", None) if exc is None else ("error", f"{exc}"))

        def emit(frame: Frame) -> None:
            conn.send(("frame", frame))

        try:
            _serve(model, cfg, backend, snap, wake, emit, ready, lambda: os.getppid() == parent)
        except BaseException as exc:  # the parent hears why the camera stopped
            conn.send(("error", f"{type(exc).__name__}: {exc}"))
        del buf, snap
    finally:
        conn.close()
        shm.close()


class CameraWorker:
    """Renders the cameras off the loop, from snapshots the loop hands it.

    The loop calls :meth:`offer` (every tick, or whenever it likes) with its ``MjData``; a
    snapshot is taken when the state's time has reached the next frame time (one every
    1/``rate_hz`` s of simulation time), so in lockstep the frames keep simulation time and in
    real time they come at the rate on the wall clock. If the renderer is still busy, the
    newer snapshot replaces the waiting one (counted in ``dropped``): frames are latest-only.
    The loop's ``MjData`` is only read, by :meth:`offer`, in the loop's thread.

    ``mode="process"`` (default) renders in a child process (spawned; the snapshot crosses in
    shared memory under a process lock, frames come back through a pipe to a receiver thread);
    ``mode="thread"`` renders in a thread of this process. Either way each :class:`Frame`
    goes to ``on_frame`` (called in the worker or receiver thread: publish there, not in the
    loop), then becomes the camera's :meth:`latest`; :meth:`wait_frame` blocks until a newer
    one exists. An exception in ``on_frame`` is counted in ``callback_errors`` and logged;
    the worker goes on. If the renderer fails, :attr:`error` says why and ``wait_frame``
    returns None.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        config: CameraConfig | None = None,
        on_frame: Callable[[Frame], None] | None = None,
    ) -> None:
        self.cfg = config or CameraConfig()
        self.model = model
        self.on_frame = on_frame
        self.period = 1.0 / self.cfg.rate_hz
        self._due = -math.inf
        self._frames = threading.Condition()  # guards the latest frames
        self._latest: dict[str, Frame] = {}
        self._ready = threading.Event()
        self._error: BaseException | None = None
        self._stopped = False
        self._thread: threading.Thread | None = None
        self._proc: Any = None
        self._shm: Any = None
        self._conn: Any = None
        self._snap: _Snapshot | None = None
        self._wake: Any = None
        self.backend: str | None = None
        self.snapshots = 0  # snapshots taken
        self.dropped = 0  # snapshots replaced before the renderer got to them
        self.frames = 0  # frames received (all cameras)
        self.callback_errors = 0

    # ------------------------------------------------------------ lifecycle
    def start(self, timeout: float = 120.0) -> CameraWorker:
        """Start the renderer and wait until its GL context is up; raises what went wrong
        (:class:`RenderBackendError` if no backend works)."""
        if self._snap is not None:
            raise RuntimeError("camera worker already started")
        self.backend = self.cfg.backend or select_backend()
        nq, nv = self.model.nq, self.model.nv
        if self.cfg.mode == "thread":
            buf = np.zeros(_HDR + nq + nv)
            self._snap = _Snapshot(buf, nq, nv, threading.Lock())
            self._wake = threading.Semaphore(0)
            self._thread = threading.Thread(target=self._run_thread, name="camera", daemon=True)
            self._thread.start()
        else:
            self._start_process(nq, nv)
        if not self._ready.wait(timeout):
            self.stop()
            raise RenderBackendError(f"camera renderer not ready within {timeout:g} s")
        if self._error is not None:
            err = self._error
            self.stop()
            raise err
        return self

    def _start_process(self, nq: int, nv: int) -> None:
        import multiprocessing as mp
        from multiprocessing import shared_memory

        ctx = mp.get_context("spawn")  # a fresh interpreter: no fork of the loop's threads
        self._shm = shared_memory.SharedMemory(create=True, size=8 * (_HDR + nq + nv))
        buf = np.ndarray((_HDR + nq + nv,), dtype=np.float64, buffer=self._shm.buf)
        buf[:] = 0.0
        lock = ctx.Lock()
        self._snap = _Snapshot(buf, nq, nv, lock)
        self._wake = ctx.Semaphore(0)
        recv, send = ctx.Pipe(duplex=False)
        self._conn = recv
        args = (self.model, self.cfg, self.backend, self._shm.name, lock, self._wake, send)
        self._proc = ctx.Process(
            target=_child_main, args=(*args, os.getpid()), name="camera", daemon=True
        )
        self._proc.start()
        send.close()  # the child's end: EOF here once the child is gone
        self._thread = threading.Thread(target=self._receive, name="camera-rx", daemon=True)
        self._thread.start()

    def stop(self, timeout: float = 30.0) -> None:
        """Stop after the frame in progress (if any) and release everything; idempotent. Call
        it once the loop no longer calls :meth:`offer` (after the loop, or from its thread)."""
        if self._stopped:
            return
        self._stopped = True
        if self._snap is not None:
            self._snap.request_stop()
            self._wake.release()
        if self._proc is not None:
            self._proc.join(timeout)
            if self._proc.is_alive():
                self._proc.terminate()
                self._proc.join(timeout)
        if self._thread is not None:
            self._thread.join(timeout)
        if self._shm is not None:
            self._snap = None
            self._shm.close()
            self._shm.unlink()
            self._shm = None
        with self._frames:
            self._frames.notify_all()

    def __enter__(self) -> CameraWorker:
        return self.start() if self._snap is None else self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    # ------------------------------------------------------- loop-side calls
    def offer(self, data: mujoco.MjData) -> int:
        """Hand over ``data``'s state if a frame is due: its snapshot seq, else 0. Never waits:
        if the renderer is copying the previous snapshot out at that instant, nothing is taken
        and the next call tries again."""
        t = data.time
        if t < self._due:
            return 0
        return self.submit(t, data.qpos, data.qvel)

    def submit(self, t: float, qpos: np.ndarray, qvel: np.ndarray) -> int:
        """Hand over a state (time [s], qpos (nq,), qvel (nv,)) now, due or not: its snapshot
        seq, or 0 if nothing was taken (the renderer held the buffer, or not started)."""
        snap = self._snap
        if snap is None or self._stopped:
            return 0
        seq, replaced = snap.put(t, qpos, qvel)
        if seq == 0:
            return 0
        self.snapshots += 1
        self.dropped += replaced
        due = self._due + self.period
        self._due = due if due > t else t + self.period  # skip ahead, never burst
        self._wake.release()
        return seq

    # ------------------------------------------------------------- frames
    def latest(self, camera: str) -> Frame | None:
        """The newest frame of ``camera`` (None before the first)."""
        with self._frames:
            return self._latest.get(camera)

    def wait_frame(self, camera: str, after_seq: int = 0, timeout: float = 60.0) -> Frame | None:
        """Block until ``camera`` has a frame of a snapshot newer than ``after_seq``; that frame,
        or None on timeout (or when the worker has stopped or failed)."""

        def newer() -> bool:
            f = self._latest.get(camera)
            done = self._stopped or self._error is not None
            return (f is not None and f.seq > after_seq) or done

        with self._frames:
            self._frames.wait_for(newer, timeout)
            f = self._latest.get(camera)
            return f if f is not None and f.seq > after_seq else None

    @property
    def error(self) -> BaseException | None:
        """What stopped the renderer, if anything did."""
        return self._error

    # -------------------------------------------------------------- inside
    def _deliver(self, frame: Frame) -> None:
        if self.on_frame is not None:
            try:
                self.on_frame(frame)
            except Exception:  # the publisher's problem must not stop the camera
                self.callback_errors += 1
                log.exception("camera on_frame callback failed")
        with self._frames:
            self._latest[frame.camera] = frame
            self.frames += 1
            self._frames.notify_all()

    def _fail(self, exc: BaseException) -> None:
        with self._frames:
            self._error = exc
            self._frames.notify_all()
        self._ready.set()

    def _on_ready(self, exc: BaseException | None) -> None:
        if exc is not None:
            self._fail(exc)
        self._ready.set()

    def _run_thread(self) -> None:
        assert self._snap is not None and self.backend is not None
        try:
            _serve(
                self.model,
                self.cfg,
                self.backend,
                self._snap,
                self._wake,
                self._deliver,
                self._on_ready,
            )
        except BaseException as exc:
            log.exception("camera worker stopped")
            self._fail(exc)

    def _receive(self) -> None:
        """Receiver thread (process mode): frames, readiness and errors from the child."""
        while True:
            try:
                kind, value = self._conn.recv()
            except (EOFError, OSError):
                if not self._stopped and self._error is None:
                    self._fail(RenderBackendError("camera process exited"))
                break
            if kind == "frame":
                self._deliver(value)
            elif kind == "ready":
                self._ready.set()
            else:
                self._fail(RenderBackendError(f"camera process: {value}"))
        self._conn.close()


# -------------------------------------------------------------------- probe
_PROBE_XML = """
<mujoco>
  <worldbody>
    <light pos="0 0 3" dir="0 0 -1"/>
    <geom name="red" type="box" size="1 1 0.1" rgba="1 0 0 1"/>
    <camera name="probe" pos="0 0 2"/>
  </worldbody>
</mujoco>
"""


def _probe(name: str) -> str:
    """Render a red box filling a camera's view with backend ``name``; the GL renderer
    string. Raises if the image is not red (a context that renders nothing)."""
    model = mujoco.MjModel.from_xml_string(_PROBE_XML)
    with CameraRenderer(model, ("probe",), RenderSettings(32, 32), backend=name) as r:
        r.set_state(model.qpos0)
        px = r.render("probe")[16, 16].astype(int)
        if not (px[0] >= 128 and 2 * max(px[1], px[2]) <= px[0]):
            raise RenderBackendError(f"{name} context renders no image (pixel {px.tolist()})")
        from OpenGL import GL

        return str(GL.glGetString(GL.GL_RENDERER).decode())


if __name__ == "__main__":
    if len(sys.argv) == 3 and sys.argv[1] == "--probe":
        try:
            print(_PROBE_OK, _probe(sys.argv[2]), flush=True)
        except Exception as exc:
            print(_PROBE_FAIL, f"{type(exc).__name__}: {exc}".replace("\n", " "), flush=True)
            sys.exit(1)
    else:
        print("usage: python -m sim.camera --probe egl|osmesa", file=sys.stderr)
        sys.exit(2)
