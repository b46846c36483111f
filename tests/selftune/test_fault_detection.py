"""Fault detection (thesis §3.3.2): the k_st ceiling (Eq. 3.25) and the force-trend slope."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import linregress

from robot_side.controllers.fault_detection import (
    ForceSlopeDetector,
    SlopeParams,
    stiffness_ceiling,
)


def test_eq_3_25_gives_the_thesis_ceiling_for_material_1() -> None:
    # §3.3.2: k_st,exploration,1 = 1100 N/m (Table 3.1, "rounded"), p = 0.3 → 1433 N/m. The
    # 1433 of the text is Eq. 3.25 on the unrounded value, 1433 / 1.3 = 1102.3 N/m, which
    # Table 3.1 shows rounded to 1100; with the rounded value the ceiling is 1430.
    assert stiffness_ceiling(1100.0, 0.3) == pytest.approx(1430.0)
    k_explored = 1433.0 / 1.3
    assert round(k_explored, -1) == 1100.0
    assert round(stiffness_ceiling(k_explored, 0.3)) == 1433
    assert stiffness_ceiling(1650.0, 0.0) == 1650.0
    assert stiffness_ceiling(1650.0, 0.5) == pytest.approx(2475.0)
    for p in (-0.01, 0.51, math.nan):
        with pytest.raises(ValueError, match="p must"):
            stiffness_ceiling(1100.0, p)
    with pytest.raises(ValueError):
        stiffness_ceiling(0.0, 0.3)


def test_the_slope_is_the_least_squares_line_of_the_last_window() -> None:
    rng = np.random.default_rng(6)
    dt = 1e-3
    t = np.arange(3000) * dt
    f = 2.0 - 8.0 * t + 0.5 * np.sin(7 * t) + rng.normal(0, 0.3, t.size)
    det = ForceSlopeDetector(SlopeParams(window=500, every=50))
    seen = 0
    for i in range(t.size):
        det.push(float(t[i]), float(f[i]))
        if i + 1 >= 500 and (i + 1 - 500) % 50 == 0:
            ref = linregress(t[i - 499 : i + 1], f[i - 499 : i + 1]).slope
            assert det.slope == pytest.approx(ref, rel=1e-9, abs=1e-9)
            seen += 1
    assert seen == (3000 - 500) // 50 + 1


def test_no_slope_before_the_window_is_full() -> None:
    det = ForceSlopeDetector()
    for i in range(499):
        assert det.push(i * 1e-3, -100.0 * i) is False
    assert math.isnan(det.slope)
    assert det.push(0.499, -49.9) is True  # the 500th sample: −100 N/s < −15 N/s


@pytest.mark.parametrize(("rate", "fault"), [(-14.0, False), (-16.0, True), (20.0, False)])
def test_fault_iff_the_slope_is_below_m_fault(rate: float, fault: bool) -> None:
    det = ForceSlopeDetector()
    hits = [det.push(i * 1e-3, rate * i * 1e-3) for i in range(2000)]
    assert any(hits) is fault
    assert det.slope == pytest.approx(rate)


def test_a_contact_is_detected_within_half_a_second() -> None:
    """A rigid contact at t_c: the force along the motion falls at 60 N/s (a 600 N/m spring
    met at 10 cm/s). With the regression on the last 0.5 s every 50 ms, the fault comes
    within 0.5 s; with the thesis' non-overlapping 500-sample windows it can come later."""
    t_c = 2.333
    for every, bound in ((50, 0.5), (500, 1.0)):
        det = ForceSlopeDetector(SlopeParams(every=every))
        t_fault = None
        for i in range(5000):
            t = i * 1e-3
            f = -3.0 - 60.0 * max(0.0, t - t_c)
            if det.push(t, f):
                t_fault = t
                break
        assert t_fault is not None and t_c < t_fault <= t_c + bound
        if every == 50:
            assert t_fault - t_c < 0.35


@pytest.mark.parametrize("kw", [{"window": 2}, {"every": 0}, {"m_fault": 15.0}])
def test_slope_params_are_validated(kw: dict) -> None:
    with pytest.raises(ValueError):
        SlopeParams(**kw)
