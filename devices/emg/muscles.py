"""Straight-line muscle paths, the muscle Jacobian J_musc and the synergy stiffness K_syn.

Each muscle i runs in a straight line from an origin point (fixed in one body) to an
insertion point (fixed in a distal body) of :class:`~devices.emg.arm_model.HumanArm`; its
length l_i(q) = |p_ins(q) - p_orig(q)| and its row of the muscle Jacobian is

    J_musc[i] = dl_i/dq = u_i^T (J_ins(q) - J_orig(q)),   u_i = (p_ins - p_orig)/l_i,

i.e. minus the moment arms (Jacobian of muscle length; An et al. 1984, Delp & Loan 1995).
Joint stiffness from muscle stiffness (the CMS+CDS core of Eq. 4.4, thesis; Ajoudani et al.
2018): K_q = J_musc^T (a_cc K_syn) J_musc.

Attachment points: 20 muscles after the Stanford upper-extremity model (Holzbaur, Murray &
Delp 2005, Ann Biomed Eng 33:829) as distributed in OpenSim's ``arm26`` (elbow muscles: the
triceps long-head origin and olecranon insertion, the biceps radial-tuberosity insertion and
short-head coracoid origin are the arm26 coordinates converted to Σ_S, x_S = x, y_S = -z,
z_S = y, relative to the GH centre). The shoulder, forearm and wrist points are simplified
single-line approximations placed at the same anatomical landmarks (the published model
wraps these muscles over surfaces and via points, which a straight line cannot reproduce);
they are scaled with the segment lengths. They are approximations for stiffness *geometry*,
not a validated musculoskeletal model.

K_syn (N/m, diagonal): short-range muscle stiffness k_i = γ F_max,i / l_opt,i with
γ = 23.4 (Cui, Perreault, Maas & Sandercock 2008, J Neurophysiol 99:1207: short-range
stiffness scales with F_max / L_opt), F_max and l_opt from Holzbaur et al. 2005 (Table 1;
rounded). a_cc = 1 then gives endpoint stiffnesses of a few hundred to ~2000 N/m, the range
measured in co-contracting arms (Mussa-Ivaldi et al. 1985; Perreault et al. 2001).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from devices.emg.arm_model import HumanArm

FloatArray = NDArray[np.float64]

#: reference segment lengths (m) the attachment coordinates below are given at (arm26)
REF_UPPER_ARM = 0.290
REF_FOREARM = 0.240


@dataclass(frozen=True, slots=True)
class Muscle:
    """Straight-line muscle: name, origin (body, point m), insertion (body, point m), F_max (N),
    optimal fibre length l_opt (m). Points in the body frame at the reference lengths."""

    name: str
    origin_body: str
    origin: tuple[float, float, float]
    insertion_body: str
    insertion: tuple[float, float, float]
    f_max: float
    l_opt: float


# fmt: off
MUSCLES: tuple[Muscle, ...] = (
    # shoulder (thorax/scapula -> humerus)
    Muscle("DELT_ant", "thorax", (0.030, 0.030, 0.020), "humerus", (0.010, -0.010, -0.120), 1142.6, 0.098),  # noqa: E501
    Muscle("DELT_mid", "thorax", (0.000, -0.020, 0.030), "humerus", (0.000, -0.015, -0.120), 1142.6, 0.108),  # noqa: E501
    Muscle("DELT_post", "thorax", (-0.045, 0.010, 0.020), "humerus", (-0.010, -0.010, -0.120), 259.9, 0.137),  # noqa: E501
    Muscle("PECM", "thorax", (0.070, 0.120, -0.040), "humerus", (0.012, 0.000, -0.060), 364.4, 0.144),  # noqa: E501
    Muscle("LAT", "thorax", (-0.090, 0.100, -0.200), "humerus", (0.005, 0.012, -0.060), 389.1, 0.254),  # noqa: E501
    Muscle("INFSP", "thorax", (-0.070, 0.060, -0.040), "humerus", (-0.015, -0.020, 0.000), 1210.8, 0.132),  # noqa: E501
    Muscle("SUBSC", "thorax", (-0.040, 0.080, -0.050), "humerus", (0.020, 0.010, -0.005), 1377.8, 0.105),  # noqa: E501
    Muscle("SUPSP", "thorax", (-0.040, 0.050, 0.040), "humerus", (0.000, -0.022, 0.015), 487.8, 0.068),  # noqa: E501
    Muscle("CORB", "thorax", (0.022, 0.035, -0.005), "humerus", (0.005, 0.010, -0.140), 242.5, 0.093),  # noqa: E501
    # elbow (arm26 / Holzbaur coordinates where given)
    Muscle("BIC", "thorax", (0.0222, 0.0353, -0.0053), "radius", (0.0075, -0.0218, -0.0484), 1059.9, 0.124),  # noqa: E501
    Muscle("TRI_long", "thorax", (-0.0361, 0.0228, -0.0067), "ulna", (-0.0219, 0.0008, 0.0105), 798.5, 0.134),  # noqa: E501
    Muscle("TRI_lat", "humerus", (-0.0060, -0.0043, -0.1265), "ulna", (-0.0219, 0.0008, 0.0105), 624.3, 0.114),  # noqa: E501
    Muscle("BRA", "humerus", (0.0100, 0.0040, -0.1740), "ulna", (0.0100, -0.0010, -0.0300), 987.3, 0.086),  # noqa: E501
    Muscle("BRD", "humerus", (0.0150, -0.0150, -0.2200), "radius", (0.0100, -0.0250, -0.2200), 261.3, 0.173),  # noqa: E501
    # forearm rotation
    Muscle("PT", "humerus", (0.0050, 0.0300, -0.2800), "radius", (0.0100, -0.0150, -0.1100), 566.2, 0.049),  # noqa: E501
    Muscle("SUP", "ulna", (-0.0150, -0.0100, -0.0300), "radius", (0.0150, -0.0100, -0.0500), 476.0, 0.033),  # noqa: E501
    # wrist (humerus epicondyles -> hand)
    Muscle("FCR", "humerus", (0.0050, 0.0250, -0.2850), "hand", (0.0150, -0.0100, -0.0200), 74.0, 0.063),  # noqa: E501
    Muscle("FCU", "humerus", (0.0000, 0.0300, -0.2850), "hand", (0.0120, 0.0220, -0.0100), 128.9, 0.051),  # noqa: E501
    Muscle("ECRL", "humerus", (0.0050, -0.0300, -0.2600), "hand", (-0.0120, -0.0150, -0.0200), 304.9, 0.081),  # noqa: E501
    Muscle("ECU", "humerus", (-0.0050, -0.0250, -0.2850), "hand", (-0.0120, 0.0220, -0.0100), 93.2, 0.062),  # noqa: E501
)
# fmt: on

GAMMA_SRS = 23.4
"""Dimensionless short-range-stiffness scale γ (Cui et al. 2008): k = γ F_max / l_opt."""

SYNERGY_SCALE = 0.1
"""Common scale c of K_syn (dimensionless). With c = 1 the straight-line model gives joint
stiffnesses above 1000 Nm/rad at a_cc = 1 (larger than measured, ~50-200 Nm/rad at the elbow),
because straight lines overestimate moment arms and all muscles are assumed fully
co-activated; c = 0.1 brings the a_cc = 1 endpoint stiffness to 0.1-5 kN/m. Not identifiable
from the literature for this simplified model: ``calibrate_tele_impedance`` refits it."""


def k_syn_default(
    muscles: tuple[Muscle, ...] = MUSCLES, gamma: float = GAMMA_SRS, scale: float = SYNERGY_SCALE
) -> FloatArray:
    """Diagonal K_syn (m x m, N/m): c γ F_max,i / l_opt,i."""
    return np.diag([scale * gamma * m.f_max / m.l_opt for m in muscles])


class MuscleSet:
    """Muscle paths scaled to an arm; computes lengths and J_musc (m x 7, m/rad)."""

    def __init__(self, arm: HumanArm, muscles: tuple[Muscle, ...] = MUSCLES) -> None:
        self.arm = arm
        self.muscles = muscles
        g = arm.geometry
        s_u = g.upper_arm / REF_UPPER_ARM
        s_f = g.forearm / REF_FOREARM

        def scaled(body: str, p: tuple[float, float, float]) -> np.ndarray:
            v = np.array(p, float)
            if body == "humerus":
                return v * s_u
            if body in ("ulna", "radius"):
                return v * s_f
            return v

        self._pts = [
            (
                m.origin_body,
                scaled(m.origin_body, m.origin),
                m.insertion_body,
                scaled(m.insertion_body, m.insertion),
            )
            for m in muscles
        ]

    def lengths(self, q: FloatArray) -> FloatArray:
        """Muscle-path lengths (m,) in m at q."""
        self.arm.update(q)
        return np.array(
            [
                np.linalg.norm(self.arm.point(bi, pi) - self.arm.point(bo, po))
                for bo, po, bi, pi in self._pts
            ]
        )

    def jacobian(self, q: FloatArray, update: bool = True) -> FloatArray:
        """J_musc (m, 7) = dl/dq (m/rad); row i = u_i^T (J_ins - J_orig)."""
        if update:
            self.arm.update(q)
        rows = []
        for bo, po, bi, pi in self._pts:
            d = self.arm.point(bi, pi) - self.arm.point(bo, po)
            u = d / np.linalg.norm(d)
            rows.append(u @ (self.arm.point_jacobian(bi, pi) - self.arm.point_jacobian(bo, po)))
        return np.array(rows)
