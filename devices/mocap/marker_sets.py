"""Marker sets: which labels of a C3D/TRC file are which anatomical landmarks.

Labs name their markers differently. The CoM/CoP pipeline needs a few **landmarks** (names
below, independent of any marker set; ``s`` is ``l`` or ``r``); a :class:`MarkerSet` says which
file labels give each one. Built in:

- ``plug_in_gait``: Vicon Plug-in Gait / the conventional gait model (``LASI``, ``SACR``,
  ``LKNE``, ``LANK``, ``LHEE``, ``LTOE``, ``LSHO``, ``LELB``, ``LWRI``, ``C7``), with the model
  outputs ``LKJC``/``LFEO`` and ``LAJC``/``LTIO`` as joint centres when present, and the CGM2
  medial markers ``LKNM``/``LMED``.
- ``helen_hayes``: the Helen Hayes set as Motion Analysis (Cortex) and NOKOV name it
  (``L.ASIS``, ``V.Sacral``, ``L.Knee``, ``L.Ankle``, ``L.Heel``, ``L.Toe``; medial
  ``L.Knee.Medial``/``L.Ankle.Medial``; upper body ``L.Shoulder``, ``L.Elbow``, ``L.Wrist``),
  and the OpenSim gait-model variant (``L.Knee.Lat``/``.Med``, ``L.Ankle.Lat``/``.Med``,
  ``L.Toe.Med``/``.Lat``).
- ``isb``: the ISB/CAST anatomical landmark names (Van Sint Jan's terminology, used by
  Qualisys' and OptiTrack's biomechanics sets), written ``L_IAS`` (Qualisys) or ``LIAS``:
  ``IAS``/``IPS`` iliac spines, ``FLE``/``FME`` femoral epicondyles, ``FAL``/``TAM``
  malleoli, ``FCC`` calcaneus, ``FM1``/``FM2``/``FM5`` metatarsal heads, ``SAE``/``CAJ``
  acromion, ``HLE``/``HME`` humeral epicondyles, ``RSP``/``USP`` styloid processes, ``CV7``.

Landmarks (Z-up ground frame, metres, per frame):

==================  =========  ====================================================
landmark            needed     what
==================  =========  ====================================================
``s_asis``          yes        anterior superior iliac spine
``sacrum``          or PSIS    sacrum marker (mid posterior iliac spines)
``s_psis``          or sacrum  posterior superior iliac spine (both sides)
``s_knee_centre``   or lat     knee joint centre (model output, or epicondyle midpoint)
``s_knee_lat``      or centre  lateral femoral epicondyle
``s_ankle_centre``  or lat     ankle joint centre (model output, or malleoli midpoint)
``s_ankle_lat``     or centre  lateral malleolus
``s_heel``          no         calcaneus (placed from ankle and toe when missing)
``s_toe``           yes        forefoot: 2nd metatarsal head (or mid 1st/5th heads)
``s_shoulder``      no         acromion (with elbow and wrist: the arm segments)
``s_elbow``         no         lateral humeral epicondyle, or the elbow centre
``s_wrist``         no         wrist (centre of the styloid processes)
``c7``              no         7th cervical vertebra
==================  =========  ====================================================

Each landmark has alternatives in order of preference; an alternative is a tuple of labels
whose **mean** is the landmark (one label: that marker; two: their midpoint, e.g. the knee
centre between the epicondyles). The first alternative whose labels are all in the file, each
tracked in at least one frame, is used.

A set is **detected** from the labels when all its needed landmarks resolve; when several do,
the one that resolves most landmarks wins (ties in the order above). ``--markers MAP.toml``
maps a lab's own labels (:func:`load_marker_map`). A file that matches no set fails with one
line naming the landmarks the closest set misses (:class:`MarkerSetError`).
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from devices.mocap.trial import FloatArray, MocapFileError

SIDES = ("l", "r")
Alternative = tuple[str, ...]
"""Labels whose mean is the landmark."""


def _needed() -> tuple[tuple[str, ...], ...]:
    """Needed landmarks: each group is satisfied by any one of its members (all of a
    ``+``-joined member)."""
    groups: list[tuple[str, ...]] = [("l_asis",), ("r_asis",), ("sacrum", "l_psis+r_psis")]
    for s in SIDES:
        groups += [
            (f"{s}_knee_centre", f"{s}_knee_lat"),
            (f"{s}_ankle_centre", f"{s}_ankle_lat"),
            (f"{s}_toe",),
        ]
    return tuple(groups)


NEEDED = _needed()

SEGMENT_KEYS: dict[str, tuple[str, ...]] = {
    "pelvis": ("l_asis", "r_asis", "sacrum", "l_psis", "r_psis"),
    "left_leg": ("knee_centre", "knee_lat", "ankle_centre", "ankle_lat", "heel", "toe"),
    "right_leg": ("knee_centre", "knee_lat", "ankle_centre", "ankle_lat", "heel", "toe"),
    "left_arm": ("shoulder", "elbow", "wrist"),
    "right_arm": ("shoulder", "elbow", "wrist"),
    "trunk": ("c7",),
}
"""The TOML map's sections (segments) and the landmark keys each takes."""

LANDMARKS: tuple[str, ...] = (
    SEGMENT_KEYS["pelvis"]
    + tuple(f"{s}_{k}" for s in SIDES for k in SEGMENT_KEYS["left_leg"])
    + tuple(f"{s}_{k}" for s in SIDES for k in SEGMENT_KEYS["left_arm"])
    + ("c7",)
)


class MarkerSetError(MocapFileError):
    """The file's labels do not give the landmarks the pipeline needs (one line, with a hint)."""


@dataclass(frozen=True, slots=True)
class MarkerSet:
    """Landmark → alternatives (module doc). ``toe_extension`` (m): how far the toe tip lies
    beyond the ``toe`` landmark along the foot (the footprint of the support polygon); None
    keeps the pipeline's default (4 cm: every built-in set's toe is on the metatarsal heads)."""

    name: str
    landmarks: Mapping[str, tuple[Alternative, ...]]
    toe_extension: float | None = None

    def resolve(self, points: Mapping[str, FloatArray]) -> dict[str, FloatArray]:
        """Landmark trajectories (T, 3) m from the file's points (label → (T, 3), NaN gaps)."""
        out: dict[str, FloatArray] = {}
        for name, alternatives in self.landmarks.items():
            for alt in alternatives:
                if all(_tracked(points, label) for label in alt):
                    if len(alt) == 1:
                        out[name] = points[alt[0]]
                    else:
                        out[name] = np.mean([points[label] for label in alt], axis=0)
                    break
        return out

    def missing(self, resolved: Mapping[str, FloatArray]) -> list[str]:
        """The needed landmarks not resolved, each as ``landmark [labels tried]`` (a joint
        centre is optional when its lateral marker is there, so only the marker is named)."""
        out = []
        for group in NEEDED:
            if any(all(m in resolved for m in member.split("+")) for member in group):
                continue
            shown = group if group[0] == "sacrum" else group[-1:]
            out.append(" or ".join(f"{m} [{self._labels(m)}]" for m in shown))
        return out

    def _labels(self, member: str) -> str:
        """The labels this set tries for ``member`` (``a+b``: both landmarks), for messages."""
        per = [
            "/".join("+".join(alt) for alt in self.landmarks.get(n, ())) for n in member.split("+")
        ]
        return " + ".join(x or "not mapped" for x in per)


def _tracked(points: Mapping[str, FloatArray], label: str) -> bool:
    p = points.get(label)
    return p is not None and bool(np.isfinite(p).all(axis=-1).any())


def _sided(names: Mapping[str, Iterable[str | tuple[str, ...]]], forms: Iterable[str]):
    """{s_landmark: alternatives} for both sides; ``forms`` are label patterns with
    ``{S}`` (L/R) and ``{n}`` (the set's name for the landmark)."""
    forms = tuple(forms)
    out: dict[str, tuple[Alternative, ...]] = {}
    for s, side in (("l", "L"), ("r", "R")):
        for key, alts in names.items():
            expanded: list[Alternative] = []
            for alt in alts:
                parts = (alt,) if isinstance(alt, str) else alt
                for form in forms:
                    expanded.append(tuple(form.format(S=side, n=p) for p in parts))
            out[f"{s}_{key}"] = tuple(expanded)
    return out


PLUG_IN_GAIT = MarkerSet(
    "plug_in_gait",
    {
        **_sided(
            {
                "asis": ["ASI"],
                "psis": ["PSI"],
                "knee_centre": ["KJC", "FEO", ("KNE", "KNM")],
                "knee_lat": ["KNE"],
                "ankle_centre": ["AJC", "TIO", ("ANK", "MED")],
                "ankle_lat": ["ANK"],
                "heel": ["HEE"],
                "toe": ["TOE"],
                "shoulder": ["SHO"],
                "elbow": ["ELB"],
                "wrist": ["WRI", ("WRA", "WRB")],
            },
            ["{S}{n}"],
        ),
        "sacrum": (("SACR",),),
        "c7": (("C7",),),
    },
)

HELEN_HAYES = MarkerSet(
    "helen_hayes",
    {
        **_sided(
            {
                "asis": ["ASIS"],
                "psis": ["PSIS"],
                "knee_centre": [
                    ("Knee", "Knee.Medial"),
                    ("Knee", "Knee.Med"),
                    ("Knee.Lat", "Knee.Med"),
                ],
                "knee_lat": ["Knee", "Knee.Lat"],
                "ankle_centre": [
                    ("Ankle", "Ankle.Medial"),
                    ("Ankle", "Ankle.Med"),
                    ("Ankle.Lat", "Ankle.Med"),
                ],
                "ankle_lat": ["Ankle", "Ankle.Lat"],
                "heel": ["Heel"],
                "toe": ["Toe", ("Toe.Med", "Toe.Lat")],
                "shoulder": ["Shoulder"],
                "elbow": ["Elbow"],
                "wrist": ["Wrist"],
            },
            ["{S}.{n}"],
        ),
        "sacrum": (("V.Sacral",),),
        "c7": (("C7",),),
    },
)

ISB = MarkerSet(
    "isb",
    {
        **_sided(
            {
                "asis": ["IAS"],
                "psis": ["IPS"],
                "knee_centre": [("FLE", "FME")],
                "knee_lat": ["FLE"],
                "ankle_centre": [("FAL", "TAM")],
                "ankle_lat": ["FAL"],
                "heel": ["FCC"],
                "toe": ["FM2", ("FM1", "FM5")],
                "shoulder": ["SAE", "CAJ"],
                "elbow": [("HLE", "HME"), "HLE"],
                "wrist": [("RSP", "USP")],
            },
            ["{S}_{n}", "{S}{n}"],
        ),
        "c7": (("CV7",), ("C7",)),
    },
)

BUILT_IN: tuple[MarkerSet, ...] = (PLUG_IN_GAIT, HELEN_HAYES, ISB)


def by_name(name: str) -> MarkerSet:
    for m in BUILT_IN:
        if m.name == name:
            return m
    names = ", ".join(m.name for m in BUILT_IN)
    raise MarkerSetError(f"unknown marker set {name!r} (built in: {names}; or a MAP.toml)")


def detect(
    points: Mapping[str, FloatArray], source: str = "the file"
) -> tuple[MarkerSet, dict[str, FloatArray]]:
    """The built-in set that gives every needed landmark (module doc) and its landmarks.

    Raises :class:`MarkerSetError` naming what the closest set misses."""
    if not points:
        raise MarkerSetError(f"{source}: has no marker trajectories (a markers file is needed)")
    best: tuple[int, MarkerSet, dict[str, FloatArray]] | None = None
    tried: list[tuple[list[str], MarkerSet]] = []
    for mset in BUILT_IN:
        resolved = mset.resolve(points)
        missing = mset.missing(resolved)
        if not missing:
            if best is None or len(resolved) > best[0]:
                best = (len(resolved), mset, resolved)
        else:
            tried.append((missing, mset))
    if best is not None:
        return best[1], best[2]
    missing, closest = min(tried, key=lambda mt: len(mt[0]))
    others = ", ".join(m.name for _, m in tried if m is not closest)
    raise MarkerSetError(
        f"{source}: its marker labels match no known marker set (closest: {closest.name}, "
        f"missing {', '.join(missing)}; also tried {others}); map your labels to the "
        "landmarks with --markers MAP.toml (see devices/mocap/README.md)"
    )


def resolve(
    points: Mapping[str, FloatArray], marker_set: MarkerSet | None, source: str = "the file"
) -> tuple[MarkerSet, dict[str, FloatArray]]:
    """Landmarks of ``points`` with ``marker_set`` (None: detected); raises
    :class:`MarkerSetError` when a needed landmark is missing."""
    if marker_set is None:
        return detect(points, source)
    resolved = marker_set.resolve(points)
    missing = marker_set.missing(resolved)
    if missing:
        raise MarkerSetError(
            f"{source}: marker set {marker_set.name!r} misses {', '.join(missing)} "
            "(the labels are not in the file or never tracked)"
        )
    return marker_set, resolved


def load_marker_map(path: str | Path) -> MarkerSet:
    """A :class:`MarkerSet` from a TOML map: segment sections of landmark = label(s).

    ``[pelvis]`` takes ``l_asis``, ``r_asis``, ``sacrum``, ``l_psis``, ``r_psis``;
    ``[left_leg]``/``[right_leg]`` take ``knee_centre``, ``knee_lat``, ``ankle_centre``,
    ``ankle_lat``, ``heel``, ``toe``; ``[left_arm]``/``[right_arm]`` take ``shoulder``,
    ``elbow``, ``wrist``; ``[trunk]`` takes ``c7``. A value is one label or a list of labels
    (their mean: ``knee_centre = ["LKneeOut", "LKneeIn"]``). Optional top-level keys:
    ``name`` and ``toe_extension`` (m, ≥ 0: 0.04 for a metatarsal-head toe marker, 0 for a
    toe-tip marker). Unknown sections or keys are refused, so a typo cannot go unnoticed.
    """
    p = Path(path)
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise FileNotFoundError(f"marker map not found: {p}") from None
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as e:
        raise MarkerSetError(f"{p}: not a readable TOML marker map ({e})") from None
    name = str(data.pop("name", p.stem))
    ext = data.pop("toe_extension", None)
    if ext is not None and (
        isinstance(ext, bool)
        or not isinstance(ext, int | float)
        or not math.isfinite(ext)
        or ext < 0
    ):
        raise MarkerSetError(f"{p}: toe_extension must be a length >= 0 m, got {ext!r}")
    landmarks: dict[str, tuple[Alternative, ...]] = {}
    for section, entries in data.items():
        keys = SEGMENT_KEYS.get(section)
        if keys is None or not isinstance(entries, dict):
            raise MarkerSetError(
                f"{p}: unknown section [{section}] (sections: {', '.join(SEGMENT_KEYS)})"
            )
        for key, value in entries.items():
            if key not in keys:
                raise MarkerSetError(
                    f"{p}: [{section}] has no landmark {key!r} (it takes: {', '.join(keys)})"
                )
            labels = (value,) if isinstance(value, str) else value
            if not labels or not all(isinstance(v, str) and v for v in labels):
                raise MarkerSetError(
                    f"{p}: [{section}] {key} must be a label or a list of labels, got {value!r}"
                )
            side = section.split("_")[0]
            full = key if section in ("pelvis", "trunk") else f"{side[0]}_{key}"
            landmarks[full] = (tuple(labels),)
    if not landmarks:
        raise MarkerSetError(f"{p}: maps no landmark (see devices/mocap/marker_sets.py)")
    return MarkerSet(name, landmarks, None if ext is None else float(ext))


def vertical_axis(landmarks: Mapping[str, FloatArray]) -> tuple[int, float]:
    """(axis index, sign) of the lab's vertical: the dominant axis of mid-ASIS − mean toe
    (the pelvis is ~0.8 m above the forefoot in any standing or walking frame)."""
    up = 0.5 * (landmarks["l_asis"] + landmarks["r_asis"])
    up = up - 0.5 * (landmarks["l_toe"] + landmarks["r_toe"])
    rows = up.reshape(-1, 3)
    rows = rows[np.isfinite(rows).all(axis=1)]
    if len(rows) == 0:  # no frame has both: nothing to tell, keep the file's axes
        return 2, 1.0
    v = np.median(rows, axis=0)
    axis = int(np.argmax(np.abs(v)))
    return axis, -1.0 if v[axis] < 0 else 1.0


def to_z_up(axis: int, sign: float) -> FloatArray:
    """The proper rotation (3, 3) taking the lab vertical (``axis``, ``sign``) to +z; a
    quarter or half turn about a lab axis (+y up: (x, y, z) → (x, −z, y))."""
    r = {
        (2, 1.0): np.eye(3),
        (2, -1.0): np.diag([1.0, -1.0, -1.0]),
        (1, 1.0): np.array([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]]),
        (1, -1.0): np.array([[1.0, 0, 0], [0, 0, 1.0], [0, -1.0, 0]]),
        (0, 1.0): np.array([[0, 0, -1.0], [0, 1.0, 0], [1.0, 0, 0]]),
        (0, -1.0): np.array([[0, 0, 1.0], [0, 1.0, 0], [-1.0, 0, 0]]),
    }
    return r[(axis, sign)]
