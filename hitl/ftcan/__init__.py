"""CAN codecs of force/torque sensors, shared by the operator-side handle device and the robot
side's simulated sensor: DBC files (``jr3.dbc``, ``ati_netcanoem.dbc``, ``handle.dbc``) decoded
and encoded with cantools, ATI calibration XML, and python-can log reading.

Robot side (simulated sensor -> frames): ``Jr3Encoder(Jr3Config()).encode(wrench, t)`` or
``AtiEncoder(AtiConfig(calibration=...)).encode(wrench, t)`` and
``SwitchEncoder().encode(clamped, t)``; each returns ``can.Message`` objects.
Operator side (frames -> samples): ``FtCanDecoder("jr3" | "ati", ...).feed(msg)``.
"""

from hitl.ftcan.calibration import AtiCalibration
from hitl.ftcan.codec import (
    SWITCH_ID,
    AtiConfig,
    AtiEncoder,
    FtCanDecoder,
    Jr3Config,
    Jr3Encoder,
    Sample,
    SwitchEncoder,
    SwitchSample,
    WrenchSample,
)

__all__ = [
    "SWITCH_ID",
    "AtiCalibration",
    "AtiConfig",
    "AtiEncoder",
    "FtCanDecoder",
    "Jr3Config",
    "Jr3Encoder",
    "Sample",
    "SwitchEncoder",
    "SwitchSample",
    "WrenchSample",
]
