"""The common in-memory form of a motion-capture trial, whatever file or stream it came from.

Frame convention (every reader converts to it): a right-handed, **Z-up ground frame**, the floor
at (about) z = 0, lengths in **metres**, forces in N, times in s from the first frame.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


class MocapFileError(ValueError):
    """A motion-capture file cannot be used: not the format it claims, truncated, or lacking
    what the pipeline needs. The message is one line starting with the file's name, with a hint
    where one helps (the CLI prints it as ``hitl: <message>`` and exits 2)."""


@dataclass(slots=True)
class ForcePlate:
    """One force plate, resampled to nothing: it keeps its own (analog) rate.

    corners: (4, 3) m, ground frame, the plate's working-surface corners (C3D order).
    force: (N, 3) N, ground reaction force *on the subject*, ground frame (Fz > 0 when loaded).
    cop: (N, 2) m, centre of pressure on the plate surface, ground frame (NaN when unloaded).
    free_moment: (N,) N m, vertical free moment about the CoP (Tz).
    rate: Hz of ``force``/``cop``.
    """

    corners: FloatArray
    force: FloatArray
    cop: FloatArray
    free_moment: FloatArray
    rate: float

    def contains(self, xy: FloatArray, margin: float = 0.0) -> NDArray[np.bool_]:
        """Whether points ``xy`` (N, 2) m lie inside the plate's corners, within ``margin`` m."""
        c = self.corners[:, :2]
        centre = c.mean(axis=0)
        inside = np.ones(len(xy), dtype=bool)
        for i in range(4):
            a, b = c[i], c[(i + 1) % 4]
            edge = b - a
            normal = np.array([edge[1], -edge[0]]) / np.hypot(*edge)
            if np.dot(centre - a, normal) > 0:  # make the normal point outwards
                normal = -normal
            inside &= (xy - a) @ normal <= margin
        return inside


@dataclass(slots=True)
class MocapTrial:
    """A recorded trial: named 3-D points (markers, joint centres or segment origins).

    time: (T,) s, from the first frame. points: name -> (T, 3) m, Z-up ground frame, NaN where
    missing. rate: Hz of the points. plates: the force plates (possibly none).
    body_mass: kg when the file states it (C3D PROCESSING:Bodymass), else None.
    stature: m when the file states it, else None. source: file path or description.
    com: (T, 3) m when the source gives its own centre of mass (Xsens), else None.
    """

    time: FloatArray
    points: dict[str, FloatArray]
    rate: float
    plates: list[ForcePlate] = field(default_factory=list)
    body_mass: float | None = None
    stature: float | None = None
    source: str = ""
    com: FloatArray | None = None
    orientations: dict[str, FloatArray] | None = None
    """Segment name -> (T, 4) unit quaternions (w, x, y, z), ground frame (Xsens, BVH)."""
    foot_contacts: NDArray[np.bool_] | None = None
    """(T, 4) Xsens foot contacts (LeftFoot_Heel, LeftFoot_Toe, RightFoot_Heel, RightFoot_Toe)."""
    marker_set: str | None = None
    """The marker set that named the landmarks (C3D, TRC), or None."""
    up_axis: str = "+z"
    """The file's own vertical axis before it was turned Z-up (TRC files are often +y)."""

    @property
    def n_frames(self) -> int:
        return len(self.time)

    def frame(self, i: int) -> dict[str, FloatArray]:
        """The points of frame ``i`` as name -> (3,) m."""
        return {k: v[i] for k, v in self.points.items()}

    def plate_force_at_frames(self) -> tuple[FloatArray, FloatArray]:
        """Total vertical force (T,) N and combined measured CoP (T, 2) m at the point frames.

        The combined CoP of several plates is the Fz-weighted average of the plates' CoPs
        (exact for coplanar plate surfaces: the moments of the vertical forces add up). Plate
        samples are averaged over each point frame's analog sub-samples. NaN where unloaded.
        """
        n = self.n_frames
        fz_total = np.zeros(n)
        weighted = np.zeros((n, 2))
        for plate in self.plates:
            ratio = max(1, round(plate.rate / self.rate))
            m = min(n, len(plate.force) // ratio)
            fz = plate.force[: m * ratio, 2].reshape(m, ratio)
            cop = np.nan_to_num(plate.cop[: m * ratio]).reshape(m, ratio, 2)
            fz_pos = np.clip(fz, 0.0, None)
            fz_total[:m] += fz_pos.sum(axis=1) / ratio
            weighted[:m] += (cop * fz_pos[..., None]).sum(axis=1) / ratio
        with np.errstate(invalid="ignore", divide="ignore"):
            cop_all = weighted / fz_total[:, None]
        cop_all[fz_total <= 1e-6] = np.nan
        return fz_total, cop_all


def combined_cop(forces: list[FloatArray], cops: list[FloatArray]) -> FloatArray:
    """Fz-weighted average of several plates' CoPs: p = Σ Fz_i p_i / Σ Fz_i (m, ground frame).

    forces: list of (N, 3) N; cops: list of (N, 2) m. NaN where no plate is loaded.
    """
    fz = np.stack([np.clip(f[:, 2], 0.0, None) for f in forces])
    p = np.stack([np.nan_to_num(c) for c in cops])
    total = fz.sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        out = (fz[..., None] * p).sum(axis=0) / total[:, None]
    out[total <= 1e-6] = np.nan
    return out
