"""EMG tele-impedance: raw EMG -> envelopes -> co-contraction a_cc -> Cartesian stiffness
(thesis §4.2.1, Eq. 4.4), plus the manipulation-mode hand motion planner. See README.md."""

from devices.emg.calibration import EmgCalibration, calibrate_emg
from devices.emg.cocontraction import cocontraction_index
from devices.emg.device import EmgDevice, EmgLiveMyo, EmgReplay, EmgSynthetic, self_calibration
from devices.emg.planner import HandMotionPlanner
from devices.emg.processing import (
    CausalEnvelope,
    EnvelopeConfig,
    envelope_group_delay,
    zero_phase_envelope,
)
from devices.emg.stiffness import (
    FullStiffnessModel,
    StiffnessShaper,
    calibrate_tele_impedance,
    simple_stiffness,
)

__all__ = [
    "CausalEnvelope",
    "EmgCalibration",
    "EmgDevice",
    "EmgLiveMyo",
    "EmgReplay",
    "EmgSynthetic",
    "EnvelopeConfig",
    "FullStiffnessModel",
    "HandMotionPlanner",
    "StiffnessShaper",
    "calibrate_emg",
    "calibrate_tele_impedance",
    "cocontraction_index",
    "envelope_group_delay",
    "self_calibration",
    "simple_stiffness",
    "zero_phase_envelope",
]
