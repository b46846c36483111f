"""Cost of one stiffness-policy tick (PolicyInputs.update + policy.step), per policy.

A synthetic 1 kHz stream: the target moves along x at 1 cm/s with a 1.2 cm lag inside an
expectancy region, the force ramps. Usage: ``python benchmarks/bench_stiffness_policy.py``.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from robot_side.controllers.expectancy import BoxRegion, ExpectancyField  # noqa: E402
from robot_side.controllers.stiffness_policy import (  # noqa: E402
    AxisPolicyConfig,
    OperatorPolicy,
    PolicyInputs,
    SelfTuningAxisPolicy,
    SelfTuningVectorPolicy,
    StiffnessPolicy,
    VectorPolicyConfig,
)


def bench(policy: StiffnessPolicy, n: int = 20000) -> float:
    inp = PolicyInputs()
    R, f, x, xd = np.eye(3), np.zeros(6), np.zeros(3), np.zeros(3)
    t0 = time.perf_counter()
    for i in range(n):
        xd[0] = 1e-5 * i
        x[0] = xd[0] - 0.012
        f[0] = -5.0 - 1e-4 * i
        inp.update(i * 1e-3, 1e-3, x, R, xd, R, f, True)
        policy.step(inp)
    return (time.perf_counter() - t0) / n * 1e6


def main() -> int:
    area = ExpectancyField((BoxRegion("m", [0.1, 0.0, 0.0], [0.5, 0.5, 0.5]),))
    for p in (
        OperatorPolicy(),
        SelfTuningAxisPolicy(AxisPolicyConfig(regions=area)),
        SelfTuningVectorPolicy(VectorPolicyConfig(regions=area)),
    ):
        bench(p, 2000)  # warm-up
        print(f"{p.name:20s} {bench(p):6.1f} us/tick")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
