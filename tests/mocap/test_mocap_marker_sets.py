"""Marker sets (issue 16 item 4): the shared trials relabelled with Helen Hayes, ISB/CAST and a
lab's own names give the same CoM, CoP and virtual torques as their Plug-in Gait originals;
TRC files too; a file whose labels match no set fails in one line naming what is missing."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from c3d_relabel import relabel_c3d
from mocap_data import PIG, RAW, WALK

from devices.mocap import marker_sets as ms
from devices.mocap.c3d_reader import read_c3d
from devices.mocap.cop import CopConfig, CopPipeline
from devices.mocap.cop_cli import run_cop
from devices.mocap.sources import load_trial
from devices.mocap.trc_reader import read_trc, write_trc
from devices.mocap.trial import MocapFileError

ROOT = Path(__file__).resolve().parents[2]


def _sided(table: dict[str, str]) -> dict[str, str]:
    """{PiG name without side: other name with {S}} → both sides."""
    return {f"{s}{k}": v.format(S=s) for s in "LR" for k, v in table.items()}


def _copy(label: str):  # noqa: ANN202 - an add function for relabel_c3d
    return lambda p: p[label]


def _cop(path: Path, tmp_path: Path, markers=None) -> tuple[str, dict]:  # noqa: ANN001
    out = tmp_path / f"{path.stem}.csv"
    res = run_cop(path, out=out, markers=markers)
    return out.read_text(), res


def _same(a: tuple[str, dict], b: tuple[str, dict]) -> None:
    """Per-frame CSV identical (CoM, CoP, polygon area, ΔC_P, τ, plates) and the RMSEs too."""
    assert a[0] == b[0]
    for key in ("rmse", "rmse_online", "rmse_static", "rmse_baseline", "stance_frames"):
        if key in a[1]:
            assert a[1][key] == b[1][key], key


# walk.c3d's markers (lower body, PSIS pair, no sacrum): each naming
WALK_HH = _sided(
    {"ASI": "{S}.ASIS", "PSI": "{S}.PSIS", "KNE": "{S}.Knee", "ANK": "{S}.Ankle"}
    | {"HEE": "{S}.Heel", "TOE": "{S}.Toe"}
)
WALK_ISB_QUALISYS = _sided(
    {"ASI": "{S}_IAS", "PSI": "{S}_IPS", "KNE": "{S}_FLE", "ANK": "{S}_FAL"}
    | {"HEE": "{S}_FCC", "TOE": "{S}_FM2"}
)
WALK_ISB_PLAIN = _sided(
    {"ASI": "{S}IAS", "PSI": "{S}IPS", "KNE": "{S}FLE", "ANK": "{S}FAL"}
    | {"HEE": "{S}FCC", "TOE": "{S}FM1"}
)
WALK_CUSTOM = _sided(
    {"ASI": "Waist{S}Front", "PSI": "Waist{S}Back", "KNE": "{S}KneeOut", "ANK": "{S}AnkleOut"}
    | {"HEE": "{S}HeelBack", "TOE": "{S}ToeIn"}
)
CUSTOM_TOML = """\
name = "our lab"
[pelvis]
l_asis = "WaistLFront"
r_asis = "WaistRFront"
l_psis = "WaistLBack"
r_psis = "WaistRBack"
[left_leg]
knee_lat = "LKneeOut"
ankle_lat = "LAnkleOut"
heel = "LHeelBack"
toe = "LToeIn"
[right_leg]
knee_lat = "RKneeOut"
ankle_lat = "RAnkleOut"
heel = "RHeelBack"
toe = "RToeIn"
"""


@pytest.fixture(scope="module")
def walk_reference(tmp_path_factory):
    """walk.c3d written back by ezc3d with its Plug-in Gait joint-centre outputs dropped, so
    the knee and ankle come from the lateral markers as they must in the other namings."""
    tmp = tmp_path_factory.mktemp("walk_ref")
    ref = relabel_c3d(WALK, tmp / "walk_pig.c3d", drop_model_outputs=True)
    return ref, _cop(ref, tmp)


def test_the_ezc3d_copy_of_walk_is_exact(tmp_path):
    """walk.c3d is float-stored: the ezc3d round trip changes nothing the pipeline sees."""
    copy = relabel_c3d(WALK, tmp_path / "walk_copy.c3d")
    _same(_cop(copy, tmp_path), _cop(WALK, tmp_path))


@pytest.mark.parametrize(
    ("name", "rename", "add", "expected"),
    [
        ("helen_hayes", WALK_HH, {}, "helen_hayes"),
        ("isb_qualisys", WALK_ISB_QUALISYS, {}, "isb"),
        # the forefoot as the mean of the 1st and 5th metatarsal heads (both on the PiG toe)
        ("isb_plain", WALK_ISB_PLAIN, {"LFM5": _copy("LTOE"), "RFM5": _copy("RTOE")}, "isb"),
    ],
)
def test_walk_relabelled_gives_the_plug_in_gait_outputs(
    name, rename, add, expected, walk_reference, tmp_path
):
    path = relabel_c3d(WALK, tmp_path / f"walk_{name}.c3d", rename, add, drop_model_outputs=True)
    trial, kp, _ = load_trial(path)
    assert trial.marker_set == expected  # detected from the labels alone
    _, kp_ref, _ = load_trial(walk_reference[0])
    assert set(kp) == set(kp_ref)
    for k in kp:
        np.testing.assert_array_equal(kp[k], kp_ref[k], err_msg=k)
    got = _cop(path, tmp_path)
    assert got[1]["marker_set"] == expected
    _same(got, walk_reference[1])
    assert got[1]["rmse"][0] < 0.035  # and they are the real figures, not an empty run


def test_a_labs_own_names_with_a_toml_map(walk_reference, tmp_path):
    path = relabel_c3d(WALK, tmp_path / "walk_custom.c3d", WALK_CUSTOM, drop_model_outputs=True)
    with pytest.raises(ms.MarkerSetError, match="match no known marker set"):
        load_trial(path)
    toml = tmp_path / "ours.toml"
    toml.write_text(CUSTOM_TOML)
    got = _cop(path, tmp_path, markers=toml)
    assert got[1]["marker_set"] == "our lab"
    _same(got, walk_reference[1])


def test_isb_knee_and_ankle_centres_are_the_epicondyle_and_malleolus_midpoints(tmp_path):
    """With the medial markers placed symmetric to the lateral ones about Plug-in Gait's
    joint centres, the ISB set's midpoints are those centres: the outputs match the original
    walk.c3d (which uses LKJC/LAJC) to float32 storage (< 1 µm)."""
    add = {}
    for s in "LR":
        add[f"{s}_FME"] = lambda p, s=s: 2 * p[f"{s}KJC"] - p[f"{s}KNE"]
        add[f"{s}_TAM"] = lambda p, s=s: 2 * p[f"{s}AJC"] - p[f"{s}ANK"]
    path = relabel_c3d(
        WALK, tmp_path / "walk_isb_med.c3d", WALK_ISB_QUALISYS, add, drop_model_outputs=True
    )
    _, kp_isb, _ = load_trial(path)
    _, kp_pig, _ = load_trial(WALK)
    for k in ("l_knee", "r_knee", "l_ankle", "r_ankle", "pelvis", "l_toe"):
        np.testing.assert_allclose(kp_isb[k], kp_pig[k], atol=1e-6)
    isb, pig = run_cop(path, out=None), run_cop(WALK, out=None)
    np.testing.assert_allclose(isb["rmse"], pig["rmse"], atol=1e-6)
    # and without the medial markers the 5 cm lateral offset is a different knee
    _, kp_lat, _ = load_trial(relabel_c3d(WALK, tmp_path / "lat.c3d", drop_model_outputs=True))
    assert np.nanmax(np.abs(kp_lat["l_knee"] - kp_pig["l_knee"])) > 0.005


# gait-raw.c3d: sacrum marker, gaps, no left heel (its arm markers are never tracked)
RAW_HH = _sided(
    {"ASI": "{S}.ASIS", "KNE": "{S}.Knee", "ANK": "{S}.Ankle", "HEE": "{S}.Heel", "TOE": "{S}.Toe"}
    | {"SHO": "{S}.Shoulder", "ELB": "{S}.Elbow", "WRI": "{S}.Wrist"}
) | {"SACR": "V.Sacral"}
RAW_ISB = _sided(
    {"ASI": "{S}_IAS", "KNE": "{S}_FLE", "ANK": "{S}_FAL", "HEE": "{S}_FCC", "TOE": "{S}_FM1"}
    | {"SHO": "{S}_SAE", "ELB": "{S}_HLE", "WRI": "{S}_RSP"}
) | {"SACR": "L_IPS"}
RAW_ISB_ADD = {"R_IPS": _copy("SACR")} | {
    f"{s}_{n}": _copy(f"{s}{o}") for s in "LR" for n, o in (("FM5", "TOE"), ("USP", "WRI"))
}


@pytest.mark.parametrize(
    ("name", "rename", "add", "expected"),
    [("helen_hayes", RAW_HH, {}, "helen_hayes"), ("isb", RAW_ISB, RAW_ISB_ADD, "isb")],
)
def test_sample03_with_arms_relabelled_gives_the_plug_in_gait_outputs(
    name, rename, add, expected, tmp_path
):
    ref = relabel_c3d(RAW, tmp_path / "raw_pig.c3d")
    path = relabel_c3d(RAW, tmp_path / f"raw_{name}.c3d", rename, add)
    trial, kp, _ = load_trial(path)
    assert trial.marker_set == expected
    _, kp_ref, _ = load_trial(ref)
    assert set(kp) == set(kp_ref)
    for k in kp:
        np.testing.assert_array_equal(kp[k], kp_ref[k], err_msg=k)
    _same(_cop(path, tmp_path), _cop(ref, tmp_path))


def test_arm_landmarks_of_each_set_give_the_same_arm_keypoints():
    """Shoulder (acromion, 5 cm down), elbow and wrist: PiG LSHO/LELB/LWRI, Helen Hayes
    L.Shoulder/L.Elbow/L.Wrist and ISB L_SAE, L_HLE + L_HME (midpoint), L_RSP + L_USP
    (midpoint), placed on made-up arm trajectories over gait-raw's lower body."""
    trial = read_c3d(RAW)
    rng = np.random.default_rng(3)
    pelvis = 0.5 * (trial.points["LASI"] + trial.points["RASI"])
    arm = {}
    for s, y in (("L", 0.2), ("R", -0.2)):
        arm[f"{s}SHO"] = pelvis + [0.0, y, 0.5]
        arm[f"{s}ELB"] = pelvis + [0.02, y, 0.2]
        arm[f"{s}WRI"] = pelvis + [0.05, y, -0.05]
    pig = dict(trial.points) | arm
    hh = {RAW_HH.get(k, k): v for k, v in pig.items()}
    isb = {RAW_ISB.get(k, k): v for k, v in pig.items()} | {"R_IPS": pig["SACR"]}
    for s in "LR":
        d = rng.normal(0, 0.01, 3)
        isb[f"{s}_HLE"], isb[f"{s}_HME"] = arm[f"{s}ELB"] + d, arm[f"{s}ELB"] - d
        isb[f"{s}_RSP"], isb[f"{s}_USP"] = arm[f"{s}WRI"] + d, arm[f"{s}WRI"] - d
        isb[f"{s}_FM5"] = pig[f"{s}TOE"]
    from devices.mocap.keypoints import keypoints_from_landmarks

    kps = {}
    for name, pts in (("plug_in_gait", pig), ("helen_hayes", hh), ("isb", isb)):
        mset, lm = ms.detect(pts)
        assert mset.name == name
        kps[name] = keypoints_from_landmarks(lm)
    for name in ("helen_hayes", "isb"):
        for k in ("l_shoulder", "r_shoulder", "l_elbow", "r_elbow", "l_wrist", "r_wrist"):
            np.testing.assert_allclose(kps[name][k], kps["plug_in_gait"][k], atol=1e-12)
    np.testing.assert_allclose(kps["isb"]["l_shoulder"], arm["LSHO"] - [0, 0, 0.05])


def test_a_file_matching_no_set_fails_in_one_line_naming_the_missing_landmarks(tmp_path):
    trial = read_c3d(RAW)
    rename = {lab: f"M{i:03d}" for i, lab in enumerate(trial.points)}
    path = relabel_c3d(RAW, tmp_path / "numbered.c3d", rename)
    with pytest.raises(ms.MarkerSetError) as e:
        load_trial(path)
    msg = str(e.value)
    assert "\n" not in msg and "--markers MAP.toml" in msg
    for landmark in ("l_asis [LASI]", "r_toe [RTOE]", "l_knee_lat [LKNE]"):
        assert landmark in msg
    p = _hitl("cop", str(path), "--out", str(tmp_path / "x.csv"))
    assert p.returncode == 2 and p.stderr.count("\n") == 1, p.stderr
    assert p.stderr.startswith("hitl: ") and "l_asis" in p.stderr and "Traceback" not in p.stderr
    assert not (tmp_path / "x.csv").exists()  # nothing written


def test_a_toml_map_that_misses_a_landmark_or_has_a_typo_is_refused(tmp_path):
    toml = tmp_path / "m.toml"
    toml.write_text(CUSTOM_TOML.replace('toe = "RToeIn"\n', ""))
    path = relabel_c3d(WALK, tmp_path / "c.c3d", WALK_CUSTOM)
    with pytest.raises(ms.MarkerSetError, match=r"misses r_toe \[not mapped\]"):
        load_trial(path, markers=toml)
    toml.write_text(CUSTOM_TOML.replace("knee_lat", "knee_lateral", 1))
    with pytest.raises(ms.MarkerSetError, match="no landmark 'knee_lateral'"):
        ms.load_marker_map(toml)
    toml.write_text(CUSTOM_TOML + "[left_foot]\ntoe = 'X'\n")
    with pytest.raises(ms.MarkerSetError, match=r"unknown section \[left_foot\]"):
        ms.load_marker_map(toml)
    toml.write_text("[pelvis\n")
    with pytest.raises(ms.MarkerSetError, match="not a readable TOML"):
        ms.load_marker_map(toml)
    with pytest.raises(FileNotFoundError):
        ms.load_marker_map(tmp_path / "absent.toml")


def test_a_landmark_of_two_labels_is_their_mean_and_gaps_are_skipped():
    t = 4
    fm1 = np.tile([0.20, 0.10, 0.0], (t, 1))
    fm5 = np.tile([0.16, 0.16, 0.0], (t, 1))
    got = ms.ISB.resolve({"L_FM1": fm1, "L_FM5": fm5})
    np.testing.assert_allclose(got["l_toe"], [[0.18, 0.13, 0.0]] * t)
    # a label present but never tracked does not count: the next alternative is used
    got = ms.ISB.resolve({"L_FM2": np.full((t, 3), np.nan), "L_FM1": fm1, "L_FM5": fm5})
    np.testing.assert_allclose(got["l_toe"][0], [0.18, 0.13, 0.0])


def test_detection_prefers_the_set_that_resolves_more_landmarks():
    """A file with both namings' lower body but only ISB arms: the ISB set resolves more."""
    trial = read_c3d(RAW)
    pts = dict(trial.points)
    for pig, isb in RAW_ISB.items():
        pts[isb] = trial.points[pig]
    for s in "LR":
        pts[f"{s}_FM5"], pts[f"{s}_USP"] = trial.points[f"{s}TOE"], trial.points[f"{s}WRI"]
        pts[f"{s}_HME"] = trial.points[f"{s}ELB"]
        del pts[f"{s}SHO"]
    pts["R_IPS"] = trial.points["SACR"]
    mset, _ = ms.detect(pts)
    assert mset is ms.ISB


@pytest.mark.parametrize("axis", [0, 1, 2])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_the_turn_to_z_up_is_a_rotation_taking_the_lab_vertical_to_plus_z(axis, sign):
    r = ms.to_z_up(axis, sign)
    up = np.zeros(3)
    up[axis] = sign
    np.testing.assert_allclose(r @ up, [0.0, 0.0, 1.0])
    np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-15)
    assert np.linalg.det(r) == pytest.approx(1.0)


def test_trc_round_trip_is_exact_and_gives_the_c3d_outputs(tmp_path):
    """walk.c3d's markers written as TRC (metres) and read back: the same floats, the same
    keypoints, and frame for frame the same CoM, CoP, ΔC_P and τ (the TRC has no force plates
    and no stature: the C3D's PROCESSING:Height is given to both)."""
    trial = read_c3d(WALK)
    trc = tmp_path / "walk.trc"
    write_trc(trc, trial.points, trial.rate)
    back = read_trc(trc)
    assert back.rate == trial.rate and set(back.points) == set(trial.points)
    for k, v in trial.points.items():
        np.testing.assert_array_equal(back.points[k], v, err_msg=k)
    np.testing.assert_allclose(back.time, trial.time, atol=1e-12)
    base = CopConfig(stature=trial.stature)
    t_trc, kp_trc, cfg_trc = load_trial(trc, base=base)
    t_c3d, kp_c3d, cfg_c3d = load_trial(WALK, base=base)
    assert t_trc.marker_set == "plug_in_gait" and t_trc.up_axis == "+z" and not t_trc.plates
    assert cfg_trc == cfg_c3d
    a, b = CopPipeline(cfg_trc), CopPipeline(cfg_c3d)
    for i in range(trial.n_frames):
        ra = a.update(float(t_trc.time[i]), {k: v[i] for k, v in kp_trc.items()})
        rb = b.update(float(t_c3d.time[i]), {k: v[i] for k, v in kp_c3d.items()})
        for f in ("com", "cop", "delta", "tau", "tau_base"):
            assert np.array_equal(getattr(ra, f), getattr(rb, f)), (i, f)
    res = run_cop(trc, out=None)
    assert res["frames"] == trial.n_frames and "rmse" not in res  # no plates in a TRC


def test_an_opensim_style_y_up_trc_in_mm_is_turned_z_up(tmp_path):
    trial = read_c3d(RAW)
    to_y_up = ms.to_z_up(1, 1.0).T  # Z-up lab → Y-up lab: (x, y, z) → (x, z, −y)
    trc = tmp_path / "raw_yup.trc"
    write_trc(trc, {k: v @ to_y_up.T for k, v in trial.points.items()}, trial.rate, units="mm")
    t_yup, kp_yup, _ = load_trial(trc)
    assert t_yup.up_axis == "+y"
    plain = tmp_path / "raw.trc"
    write_trc(plain, trial.points, trial.rate, units="mm")
    _, kp, _ = load_trial(plain)
    for k in kp:
        np.testing.assert_allclose(kp_yup[k], kp[k], atol=1e-12, err_msg=k)


def test_a_c3d_with_force_plates_that_is_not_z_up_is_refused(tmp_path):
    rot = ms.to_z_up(1, 1.0).T
    path = relabel_c3d(RAW, tmp_path / "yup.c3d")
    import ezc3d

    c = ezc3d.c3d(str(path))
    p = c["data"]["points"]
    p[:3] = np.einsum("ij,jpt->ipt", rot, p[:3])
    c.write(str(path))
    with pytest.raises(MocapFileError, match=r"vertical is \+y, not \+z, and it has force plates"):
        load_trial(path)


# ---------------------------------------------------------------- one-line errors
def _hitl(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "hitl.cli", *args],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=ROOT,
    )


def _one_line_exit_2(p: subprocess.CompletedProcess, *needles: str) -> None:
    assert p.returncode == 2, (p.returncode, p.stdout, p.stderr)
    assert p.stderr.startswith("hitl: ") and p.stderr.count("\n") == 1, p.stderr
    assert "Traceback" not in p.stderr
    for n in needles:
        assert n in p.stderr, p.stderr


def test_corrupt_and_wrong_format_files_fail_in_one_line(tmp_path):
    fake = tmp_path / "fake.c3d"
    fake.write_text("hello, this is no C3D\n")
    truncated = tmp_path / "truncated.c3d"
    truncated.write_bytes(WALK.read_bytes()[:100_000])
    text_bvh = tmp_path / "notes.txt"
    text_bvh.write_text((ROOT / "README.md").read_text()[:2000])
    cut_bvh = tmp_path / "cut.bvh"
    cut_bvh.write_text((PIG.parents[1] / "cmu_bvh" / "scaled_131_01.bvh").read_text()[:30_000])
    bad_trc = tmp_path / "bad.trc"
    write_trc(bad_trc, {"LASI": np.zeros((3, 3))}, 100.0)
    bad_trc.write_text(bad_trc.read_text().replace("\t0.0\t", "\tzero\t", 1))
    out = str(tmp_path / "o.csv")
    cases = [
        (("cop", str(fake), "--out", out), ("fake.c3d: not a valid C3D file",)),
        (("cop", str(truncated), "--out", out), ("truncated C3D file", "of the 221 frames")),
        (("cop", str(text_bvh), "--format", "bvh", "--out", out), ("not a BVH file",)),
        (("cop", str(cut_bvh), "--out", out), ("not a BVH file", "truncated?")),
        (("cop", str(bad_trc), "--out", out), ("bad.trc: line 7", "'zero' is not a number")),
        (("cop", str(fake), "--format", "mvnx", "--out", out), ("not an MVNX file",)),
        (("cop", str(WALK), "--markers", str(tmp_path / "no.toml")), ("not found",)),
    ]
    for args, needles in cases:
        _one_line_exit_2(_hitl(*args), *needles)
    assert not Path(out).exists()


def test_operator_replaying_a_fake_c3d_fails_in_one_line_before_looking_for_a_robot(tmp_path):
    """``hitl operator --device mocap --file fake.c3d``: a --file means a replay, and the file
    is checked before anything waits on the bus."""
    fake = tmp_path / "fake.c3d"
    fake.write_bytes(b"\x00" * 1024)
    p = _hitl("operator", "--device", "mocap", "--file", str(fake), "--wait-robot", "30")
    _one_line_exit_2(p, "fake.c3d", "not a valid C3D file")


def test_reader_errors_are_value_errors_with_the_file_name(tmp_path):
    """The library raises the same one-line MocapFileError (a ValueError) the CLI prints."""
    bad = tmp_path / "x.c3d"
    bad.write_bytes(b"\x01\x50" + bytes(2000))
    with pytest.raises(MocapFileError, match=r"x\.c3d: ") as e:
        load_trial(bad)
    assert isinstance(e.value, ValueError) and "\n" not in str(e.value)
