"""ATI calibration (the F/T = calibration matrix × gauges ÷ counts of the NETCANOEM).

The file is ATI-style XML with one row element per output axis, ``<MatrixFX>`` ``<MatrixFY>``
``<MatrixFZ>`` ``<MatrixTX>`` ``<MatrixTY>`` ``<MatrixTZ>`` (six coefficients each, separated
by spaces or commas; element names matched without regard to case, so ``MatrixTz`` reads too),
and ``<CountsPerForce>``, ``<CountsPerTorque>``; optional ``<Serial>``, ``<ForceUnits>``,
``<TorqueUnits>`` (``N``/``N-m`` only: other units are refused rather than silently converted).
The elements may sit at any depth (``<FTSensor><Calibration>...``).

wrench (N, N m) = [M[0:3] sg / counts_per_force ; M[3:6] sg / counts_per_torque],
sg = (sg0..sg5) the signed 16-bit gauge counts in order.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

F = NDArray[np.float64]
AXES = ("FX", "FY", "FZ", "TX", "TY", "TZ")


@dataclass(frozen=True)
class AtiCalibration:
    """matrix (6, 6): rows Fx..Tz, columns sg0..sg5. counts_per_force (counts/N) and
    counts_per_torque (counts/(N m)), > 0."""

    matrix: F
    counts_per_force: float
    counts_per_torque: float
    serial: str = ""

    def __post_init__(self) -> None:
        m = np.asarray(self.matrix, dtype=np.float64)
        if m.shape != (6, 6) or not np.all(np.isfinite(m)):
            raise ValueError("calibration matrix must be 6x6 and finite")
        if not (self.counts_per_force > 0 and self.counts_per_torque > 0):
            raise ValueError("CountsPerForce and CountsPerTorque must be > 0")
        if np.linalg.matrix_rank(m) < 6:
            raise ValueError("calibration matrix is singular")
        object.__setattr__(self, "matrix", m)

    @property
    def divisor(self) -> F:
        """(6,) counts per unit: cpf for the forces, cpt for the torques."""
        return np.array([self.counts_per_force] * 3 + [self.counts_per_torque] * 3)

    def wrench(self, gauges: F) -> F:
        """(6,) or (n, 6) gauges (counts) -> wrench (N, N m), sensor frame."""
        g = np.asarray(gauges, dtype=np.float64)
        return (g @ self.matrix.T) / self.divisor

    def gauges(self, wrench: F) -> F:
        """Inverse: the gauge counts (not rounded) that give ``wrench``."""
        w = np.asarray(wrench, dtype=np.float64)
        return np.asarray(np.linalg.solve(self.matrix, (w * self.divisor).T).T, dtype=np.float64)

    def to_xml(self) -> str:
        rows = "\n".join(
            f"    <Matrix{a}>{' '.join(f'{v:.9g}' for v in self.matrix[i])}</Matrix{a}>"
            for i, a in enumerate(AXES)
        )
        return (
            '<?xml version="1.0" encoding="utf-8"?>\n'
            f'<FTSensor Serial="{self.serial}">\n  <Calibration>\n'
            f"    <Serial>{self.serial}</Serial>\n"
            "    <ForceUnits>N</ForceUnits>\n    <TorqueUnits>N-m</TorqueUnits>\n"
            f"{rows}\n"
            f"    <CountsPerForce>{self.counts_per_force:.9g}</CountsPerForce>\n"
            f"    <CountsPerTorque>{self.counts_per_torque:.9g}</CountsPerTorque>\n"
            "  </Calibration>\n</FTSensor>\n"
        )

    @classmethod
    def load(cls, path: str | Path) -> AtiCalibration:
        p = Path(path)
        if not p.is_file():
            raise FileNotFoundError(f"calibration file not found: {p}")
        try:
            root = ET.fromstring(p.read_text())
        except ET.ParseError as exc:
            raise ValueError(f"{p}: not XML ({exc})") from None
        return cls.from_element(root, str(p))

    @classmethod
    def from_element(cls, root: ET.Element, where: str = "calibration") -> AtiCalibration:
        found: dict[str, str] = {}
        for el in root.iter():
            tag = el.tag.split("}")[-1].lower()
            if tag not in found and el.text is not None:
                found[tag] = el.text.strip()

        def need(tag: str) -> str:
            if tag.lower() not in found:
                raise ValueError(f"{where}: missing <{tag}>")
            return found[tag.lower()]

        rows = []
        for a in AXES:
            txt = need(f"Matrix{a}")
            try:
                row = [float(v) for v in re.split(r"[\s,]+", txt) if v]
            except ValueError:
                raise ValueError(f"{where}: <Matrix{a}> holds a non-number") from None
            if len(row) != 6:
                raise ValueError(f"{where}: <Matrix{a}> has {len(row)} values, expected 6")
            rows.append(row)
        for tag, ok in (("ForceUnits", "n"), ("TorqueUnits", "n-m")):
            if tag.lower() in found and found[tag.lower()].lower() not in (ok, ok.replace("-", "")):
                raise ValueError(f"{where}: <{tag}> {found[tag.lower()]!r} (only N and N-m)")
        try:
            cpf, cpt = float(need("CountsPerForce")), float(need("CountsPerTorque"))
        except ValueError as exc:
            if "missing" in str(exc):
                raise
            raise ValueError(f"{where}: counts are not numbers") from None
        return cls(np.array(rows), cpf, cpt, found.get("serial", root.get("Serial", "") or ""))
