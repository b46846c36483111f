"""The MuJoCo synthetic operator: physics ground truth vs the estimator (quasi-static)."""

from __future__ import annotations

import numpy as np

from devices.mocap.synthetic import Phase, SyntheticOperator, lean_script


def hold_mask(op: SyntheticOperator, frames, settle_after_ramp: float = 0.7) -> np.ndarray:
    """Frames inside each phase's hold (after its ramp + settle_after_ramp s)."""
    t = np.array([f.t for f in frames])
    mask = np.zeros(len(t), dtype=bool)
    start = 0.0
    for p in op.script:
        mask |= (t >= start + p.ramp + settle_after_ramp) & (t < start + p.duration)
        start += p.duration
    return mask


def test_quasi_static_estimate_within_2cm_of_physical_cop(lean_run):
    """Standing and leaning (forward/back/left/right, held): |p_est − p_physical| < 2 cm,
    p_physical = Σ f_n p / Σ f_n of the foot–floor contacts (MuJoCo)."""
    op, frames, results = lean_run
    mask = hold_mask(op, frames)
    err = np.array([r.cop - f.cop for f, r in zip(frames, results, strict=True)])[mask]
    assert mask.sum() > 600  # ~8.5 s of holds at 80 Hz
    assert np.linalg.norm(err, axis=1).max() < 0.02
    # the physics: weight is carried by the feet (75 kg) and the leans were real
    fn = np.array([f.normal_force for f in frames])[mask]
    np.testing.assert_allclose(fn, 74.94 * 9.81, rtol=0.02)
    cop_x = np.array([f.cop[0] for f in frames])[mask]
    assert cop_x.max() - cop_x.min() > 0.12


def test_still_operator_does_not_move_the_base(lean_run):
    """Quiet stance with sway (first phase): CoP inside the dead-zone, τ = 0."""
    _, frames, results = lean_run
    still = [r for f, r in zip(frames, results, strict=True) if f.t < 2.0 and f.t > 0.5]
    assert still and all(np.all(r.tau == 0) and np.all(r.delta == 0) for r in still)


def test_forward_lean_torque_is_300_times_physical_overshoot(lean_run):
    """Held forward lean: τ_x(base) ≈ 300 · d, d = physical CoP − front edge of the
    dead-zone built from the model's true feet; tolerance = 300 N/m × the 2 cm CoP bound's
    measured error (here ~1 cm) → 3 N."""
    op, frames, results = lean_run
    mask = hold_mask(op, frames)
    fwd = np.array([f.phase == "forward" for f in frames]) & mask
    assert fwd.sum() > 50
    for f, r in zip(
        np.array(frames, dtype=object)[fwd], np.array(results, dtype=object)[fwd], strict=True
    ):
        front = r.dead_zone[:, 0].max()
        d_true = f.cop[0] - front
        assert d_true > 0.005
        assert abs(r.tau_base[0] - 300.0 * d_true) < 3.0
    back = np.array([f.phase == "back" for f in frames]) & mask
    assert all(results[i].tau_base[0] < 0 for i in np.flatnonzero(back))


def test_deterministic_given_seed():
    script = [Phase(1.0, 0.3, name="stand"), Phase(1.0, 0.5, lean=0.05, name="forward")]
    a = [f.cop for f in SyntheticOperator(script, seed=7).frames()]
    b = [f.cop for f in SyntheticOperator(script, seed=7).frames()]
    c = [f.cop for f in SyntheticOperator(script, seed=8).frames()]
    assert np.array_equal(np.array(a), np.array(b))
    assert not np.array_equal(np.array(a), np.array(c))


def test_lean_script_is_quasi_static():
    """Ramps are slow: peak CoM acceleration ≤ 0.3 m/s² → dynamic CoP term ≤ 3 cm."""
    total = sum(p.duration for p in lean_script())
    assert total > 20.0
    for p in lean_script():
        amp = max(abs(p.lean), abs(p.shift)) * 1.0  # ~1 m CoM height
        assert amp * 0.5 * (np.pi / max(p.ramp, 1e-9)) ** 2 <= 0.3
