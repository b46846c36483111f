"""Co-contraction index a_cc from normalized biceps (BB) and triceps (TB) activations.

Definition implemented (dimensionless, in [0, 1])::

    a_cc = min(a_BB, a_TB)

the *common-mode* activation of the antagonist pair: the part of the activation that both
muscles share, i.e. the overlap of the two normalized EMG envelopes (Winter's co-contraction
as the common area of antagonist envelopes, Winter 2009 "Biomechanics and Motor Control of
Human Movement" §9; Rudolph, Axe & Snyder-Mackler 2000, Knee Surg Sports Traumatol Arthrosc
8:262, where the per-sample co-contraction is the lower of the two normalized activities).
Net joint torque follows the *difference* a_BB - a_TB, stiffness the common part (Hogan 1984),
which is what the CMS term of Ajoudani et al. 2018 (IJRR, thesis ref. [3]) scales.

Properties relied upon by the tests: a_cc in [0, 1] when a in [0, 1]; a_cc <= a_m for each
muscle, so it stays low when one muscle works alone (the other near rest) and rises only
when both are active.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


def cocontraction_index(a_biceps: FloatArray | float, a_triceps: FloatArray | float) -> FloatArray:
    """a_cc = min(a_BB, a_TB), inputs clipped to [0, 1] first; NaN counts as 0 (no activity)."""
    ab = np.clip(np.nan_to_num(np.asarray(a_biceps, dtype=float), nan=0.0), 0.0, 1.0)
    at = np.clip(np.nan_to_num(np.asarray(a_triceps, dtype=float), nan=0.0), 0.0, 1.0)
    return np.minimum(ab, at)
