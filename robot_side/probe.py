"""The stiffness probe: does the controller render the stiffness it is told?

With the base locked (an admittance base has no static stiffness) the arm is held by the
Cartesian impedance in MuJoCo; small static forces f_i are applied at the EE along several
directions (each with its opposite, to cancel second-order effects), the steady-state EE
displacements d_i are measured, and the 3x3 translational stiffness is identified by least
squares from f_i = K d_i: K = F Dᵀ (D Dᵀ)⁻¹, then symmetrized.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from robot_side.controllers.whole_body_impedance import ImpedanceConfig
from robot_side.core import RobotConfig, RobotCore

DIRECTIONS = np.array(
    [[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 0], [1, 0, 1], [0, 1, 1]], dtype=np.float64
)


@dataclass(frozen=True, slots=True)
class ProbeResult:
    commanded: np.ndarray  # 3x3 N/m
    measured: np.ndarray  # 3x3 N/m
    displacements: np.ndarray  # (n, 3) m
    forces: np.ndarray  # (n, 3) N

    @property
    def relative_error(self) -> float:
        """‖K_measured − K_commanded‖_F / ‖K_commanded‖_F."""
        return float(
            np.linalg.norm(self.measured - self.commanded) / np.linalg.norm(self.commanded)
        )


def parse_k(values: list[float]) -> np.ndarray:
    """Three diagonal values or nine row-major values (N/m) -> 3x3 stiffness."""
    if len(values) == 3:
        return np.diag(values).astype(np.float64)
    if len(values) == 9:
        return np.asarray(values, dtype=np.float64).reshape(3, 3)
    raise ValueError(f"--k takes 3 (diagonal) or 9 (row-major) values, got {len(values)}")


def probe_stiffness(
    k3: np.ndarray,
    *,
    displacement: float = 0.01,
    settle: float = 1.5,
    rotational: float = 50.0,
    scene: str = "empty",
    sink: Any | None = None,
) -> ProbeResult:
    """Identify the rendered translational stiffness for the commanded 3x3 ``k3`` (N/m).

    Each probe force is sized to displace the EE by about ``displacement`` (m) and held for
    ``settle`` s of simulation time. ``sink`` (a :class:`hitl.feedback.RerunSink`) records the
    probe in Rerun every 10 ms.
    """
    k3 = np.asarray(k3, dtype=np.float64)
    if k3.shape != (3, 3) or not np.allclose(k3, k3.T) or np.linalg.eigvalsh(k3)[0] <= 0:
        raise ValueError("K must be a symmetric positive-definite 3x3 matrix (N/m)")
    K = np.zeros((6, 6))
    K[:3, :3] = k3
    K[3:, 3:] = np.eye(3) * rotational
    cfg = RobotConfig(scene=scene, base_locked=True, impedance=ImpedanceConfig(k_default=K))
    core = RobotCore(cfg)
    core.ctrl.set_stiffness(K)
    viz = None
    if sink is not None and sink.enabled:
        from robot_side.viz import RobotViz

        viz = RobotViz(sink, core.world)

    def run(seconds: float) -> None:
        if viz is None:
            core.run(seconds)
            return
        for k in range(int(round(seconds * core.cfg.rate_hz))):
            core.tick()
            if k % 10 == 0:
                viz.log(core.snapshot())

    run(0.5)
    core.reset_equilibrium()
    run(0.5)
    p0 = core.snapshot().ee_pos
    forces, disps = [], []
    for d in DIRECTIONS:
        u = d / np.linalg.norm(d)
        mag = displacement * float(u @ k3 @ u)
        for sign in (1.0, -1.0):
            f = sign * mag * u
            core.world.apply_ee_wrench(f)
            run(settle)
            forces.append(f)
            disps.append(core.snapshot().ee_pos - p0)
        core.world.apply_ee_wrench(np.zeros(3))
        run(settle * 0.5)
    Fm = np.array(forces).T
    Dm = np.array(disps).T
    Km = Fm @ Dm.T @ np.linalg.inv(Dm @ Dm.T)
    Km = 0.5 * (Km + Km.T)
    return ProbeResult(commanded=k3, measured=Km, displacements=Dm.T, forces=Fm.T)
