"""C3D reader and force plates on real files (kineticstoolkit walk.c3d, c3d.org sample 03)."""

from __future__ import annotations

import ezc3d
import numpy as np
import pytest
from mocap_data import PIG, RAW, WALK

from devices.mocap.c3d_reader import plate_axes, plate_cop, read_c3d
from devices.mocap.cop_cli import run_cop


@pytest.mark.parametrize("path", [WALK, PIG, RAW])
def test_points_in_metres_z_up_and_cop_inside_plates(path):
    trial = read_c3d(path)
    pelvis_z = np.nanmedian(trial.points["LASI"][:, 2])
    assert 0.7 < pelvis_z < 1.1  # ASIS height of an adult, metres, Z up
    assert trial.plates
    for plate in trial.plates:
        loaded = plate.force[:, 2] > 100.0
        if not loaded.any():
            continue
        # GRF on the subject points up; the CoP of a loaded plate lies on the plate
        assert np.all(plate.force[loaded, 2] > 0)
        assert plate.contains(plate.cop[loaded], margin=0.005).all()


def test_walk_plate_cop_matches_ezc3d_independent_implementation():
    """walk.c3d has ORIGIN = 0: our CoP must equal ezc3d's own force-platform extraction."""
    ours = read_c3d(WALK).plates
    theirs = [
        p
        for p in ezc3d.c3d(str(WALK), extract_forceplat_data=True)["data"]["platform"]
        if np.abs(p["force"]).max() > 0
    ]
    for a, b in zip(ours, theirs, strict=False):
        loaded = a.force[:, 2] > 100.0
        np.testing.assert_allclose(
            a.cop[loaded], b["center_of_pressure"][:2].T[loaded] / 1000, atol=1e-6
        )


def test_sample03_origin_sign_trap():
    """Sample 03 stores ORIGIN z = +39 mm although the surface is *above* the transducer
    (plate z points down, so the surface is at z = −39 mm). A force applied at a known surface
    point produces M = r × F about the transducer with r_z = −|ORIGIN_z|; plate_cop must give
    that point back — taking the stored sign literally would be off by 2|z| Fx/Fz."""
    c3d = ezc3d.c3d(str(PIG))
    origin = np.asarray(c3d["parameters"]["FORCE_PLATFORM"]["ORIGIN"]["value"]).reshape(3, -1)
    assert np.all(origin[2] > 0)  # the trap is in the file
    plate = read_c3d(PIG).plates[0]
    o = origin[:, 0] / 1000.0
    f = np.array([[100.0, -50.0, 500.0]])  # plate frame, N
    offset = np.array([0.05, -0.03])  # from the surface centre, plate frame, m
    r = np.array([o[0] + offset[0], o[1] + offset[1], -abs(o[2])])
    m = np.cross(r, f[0])[None, :]
    _, cop, _ = plate_cop(f, m, o, plate.corners)
    centre, rot = plate_axes(plate.corners)
    expected = centre[:2] + rot[:2, :2] @ offset
    np.testing.assert_allclose(cop[0], expected, atol=1e-9)
    naive_shift = 2 * abs(o[2]) * np.hypot(100.0, 50.0) / 500.0
    assert naive_shift > 0.015  # the trap would cost 1.7 cm on this load


def test_cop_estimate_beats_pelvis_baseline_walk(capsys):
    """walk.c3d (4 plates, Bodymass 73.4 kg). Bound justified in README: the dynamic CoP
    (LIPM, Eq. p = c − c_z/g c̈) must not be worse than the pelvis projection on any axis,
    and within 35 mm (mediolateral x) / 90 mm (progression y): gait CoP travels ~0.25 m
    heel-to-toe under each foot while a point-mass model ignores angular momentum."""
    res = run_cop(WALK, out=None)
    print(res)
    assert res["stance_frames"] > 150
    for k in range(2):
        assert res["rmse"][k] <= res["rmse_baseline"][k]
    assert res["rmse"][0] < 0.035 and res["rmse"][1] < 0.090


def test_cop_estimate_beats_pelvis_baseline_sample03(tmp_path):
    """c3d.org sample 03 (PluginGait outputs; 2 plates; walking along +x)."""
    out = tmp_path / "cop.csv"
    res = run_cop(PIG, out=out)
    assert res["stance_frames"] >= 40
    for k in range(2):
        assert res["rmse"][k] <= res["rmse_baseline"][k]
    assert res["rmse"][0] < 0.120 and res["rmse"][1] < 0.035
    header = out.read_text().splitlines()[0].split(",")
    for col in (
        "time",
        "com_x",
        "com_y",
        "com_z",
        "cop_x",
        "cop_y",
        "polygon_area",
        "delta_cop_x",
        "delta_cop_y",
        "tau_x",
        "tau_y",
        "measured_cop_x",
        "measured_cop_y",
    ):
        assert col in header
