"""CopPipeline contract: Eq. 4.3 gains, dead-zone, continuity, operator→base frame."""

from __future__ import annotations

import math

import numpy as np
import pytest

from devices.mocap.cop import K_S_THESIS, CopConfig, CopPipeline, rotate2


def standing_body(heading: float = 0.0, shift=(0.0, 0.0)) -> dict[str, np.ndarray]:
    """A rigid upright body (keypoints, m) facing ``heading``; feet flat, CoM over mid-feet."""
    local = {
        "l_heel": (-0.05, 0.1, 0.03),
        "r_heel": (-0.05, -0.1, 0.03),
        "l_toe": (0.20, 0.1, 0.03),
        "r_toe": (0.20, -0.1, 0.03),
        "l_ankle": (0.0, 0.1, 0.08),
        "r_ankle": (0.0, -0.1, 0.08),
        "l_knee": (0.07, 0.1, 0.5),
        "r_knee": (0.07, -0.1, 0.5),
        "l_hip": (0.07, 0.1, 0.92),
        "r_hip": (0.07, -0.1, 0.92),
        "l_shoulder": (0.07, 0.19, 1.43),
        "r_shoulder": (0.07, -0.19, 1.43),
        "l_elbow": (0.07, 0.2, 1.14),
        "r_elbow": (0.07, -0.2, 1.14),
        "l_wrist": (0.07, 0.2, 0.88),
        "r_wrist": (0.07, -0.2, 0.88),
        "l_hand": (0.07, 0.2, 0.81),
        "r_hand": (0.07, -0.2, 0.81),
        "neck": (0.07, 0.0, 1.48),
        "head_top": (0.07, 0.0, 1.75),
    }
    c, s = math.cos(heading), math.sin(heading)
    out = {}
    for k, (x, y, z) in local.items():
        out[k] = np.array([c * x - s * y + shift[0], s * x + c * y + shift[1], z])
    out["pelvis"] = 0.5 * (out["l_hip"] + out["r_hip"])
    return out


def lean(body: dict[str, np.ndarray], d: np.ndarray) -> dict[str, np.ndarray]:
    """Move everything above the ankles by d (m, horizontal): the CoM moves by < d exactly
    proportionally (the feet do not move), the support polygon stays."""
    feet = {"l_heel", "r_heel", "l_toe", "r_toe", "l_ankle", "r_ankle"}
    return {k: v if k in feet else v + np.array([d[0], d[1], 0.0]) for k, v in body.items()}


def test_gains_are_the_thesis_values():
    cfg = CopConfig()
    assert cfg.k_s == K_S_THESIS == 300.0
    assert cfg.k_d == pytest.approx(2 * math.sqrt(300.0))  # ζ = 1


def test_still_operator_gives_zero_delta_and_zero_torque():
    pipe = CopPipeline(CopConfig(toe_extension=0.0))
    body = standing_body()
    rng = np.random.default_rng(0)
    for i in range(200):  # 2.5 s at 80 Hz with 1 mm marker jitter
        f = {k: v + rng.normal(0, 0.001, 3) for k, v in body.items()}
        r = pipe.update(i / 80, f)
        assert np.all(r.delta == 0) and np.all(r.tau == 0)
    assert r.contact == (True, True) and r.area > 0


@pytest.mark.parametrize(
    ("cfg", "share"),
    [
        (CopConfig(toe_extension=0.0), 0.5),
        (CopConfig(toe_extension=0.0, dead_zone_area=0.8), 0.8),
        (CopConfig(toe_extension=0.0, dead_zone_linear_scale=0.5), 0.25),
    ],
)
def test_the_pipelines_dead_zone_is_the_configured_share_of_the_polygon_area(cfg, share):
    from devices.mocap.support import polygon_area_centroid

    r = CopPipeline(cfg).update(0.0, standing_body())
    area_dead, c_dead = polygon_area_centroid(r.dead_zone)
    assert r.area > 0.05  # two feet: 0.25 m x 0.29 m
    assert area_dead / r.area == pytest.approx(share, rel=1e-12)
    np.testing.assert_allclose(c_dead, polygon_area_centroid(r.polygon)[1], atol=1e-12)


def test_forward_lean_beyond_dead_zone_gives_300_d_in_steady_state():
    pipe = CopPipeline(CopConfig(toe_extension=0.0))
    body = standing_body()
    r0 = pipe.update(0.0, body)
    front = r0.dead_zone[:, 0].max()
    # the CoM moves with the upper body: find the lean that puts the CoP 2 cm past the edge
    d = 0.02
    probe = pipe.model.com(lean(body, np.array([1.0, 0.0])))[0] - r0.com[0]  # dCoM / dlean
    shift = (front + d - r0.cop[0]) / probe
    t = 0.0
    for _ in range(400):  # 5 s: the K_D term decays
        t += 1 / 80
        r = pipe.update(t, lean(body, np.array([shift, 0.0])))
    assert r.delta[0] == pytest.approx(d, abs=1e-9)
    assert r.tau_base[0] == pytest.approx(300.0 * d, rel=1e-6)
    assert abs(r.tau_base[1]) < 1e-9


@pytest.mark.parametrize("heading", [0.0, math.pi / 2, -2.5])
def test_leaning_forward_gives_plus_x_in_the_base_frame_whatever_the_heading(heading):
    pipe = CopPipeline(CopConfig(toe_extension=0.0))
    body = standing_body(heading, shift=(1.0, -2.0))
    pipe.update(0.0, body)
    fwd = 0.25 * np.array([math.cos(heading), math.sin(heading)])
    t = 0.0
    for _ in range(200):
        t += 1 / 80
        r = pipe.update(t, lean(body, fwd))
    assert r.heading == pytest.approx(math.atan2(math.sin(heading), math.cos(heading)))
    assert r.tau_base[0] > 5.0 and abs(r.tau_base[1]) < 1e-6 * r.tau_base[0]
    np.testing.assert_allclose(rotate2(r.tau_base, r.heading), r.tau)


def test_torque_continuous_as_cop_crosses_dead_zone_edge():
    """Slow forward lean (1 cm/s) across the edge: τ has no jump. Between frames,
    |Δτ| ≤ K_S |Δp| + K_D |Δ(dΔ/dt)|, and dΔ/dt (filtered) is bounded by the CoP speed."""
    cfg = CopConfig(toe_extension=0.0)
    pipe = CopPipeline(cfg)
    body = standing_body()
    speed, dt = 0.01, 1 / 80
    taus, cops = [], []
    for i in range(1200):  # 15 s, 15 cm of upper-body travel
        r = pipe.update(i * dt, lean(body, np.array([speed * i * dt, 0.0])))
        taus.append(r.tau_base[0])
        cops.append(r.cop[0])
    taus = np.array(taus)
    dp = np.abs(np.diff(cops)).max()
    assert taus[0] == 0 and taus[-1] > 10  # it crossed the edge
    bound = cfg.k_s * dp + cfg.k_d * (dp / dt)  # the derivative term can change by ≤ speed
    assert np.abs(np.diff(taus)).max() <= bound + 1e-9
    assert np.abs(np.diff(taus)).max() < 0.5  # N per frame: no step at the edge


def test_missing_keypoints_repeat_last_valid_result():
    pipe = CopPipeline()
    body = standing_body()
    r = pipe.update(0.0, body)
    bad = dict(body)
    bad["l_knee"] = np.array([np.nan, 0, 0])
    r2 = pipe.update(0.1, bad)
    assert not r2.valid and np.array_equal(r2.com, r.com)
