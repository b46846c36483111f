"""Motion-capture adapter: CoP-driven locomotion and arm-gesture mode switch (thesis §4.2.1).

Modules: ``trial`` (MocapTrial, ForcePlate, MocapFileError), ``c3d_reader``, ``trc_reader``,
``bvh_reader``, ``mvnx_reader``, ``marker_sets`` (which labels are which landmarks: Plug-in
Gait, Helen Hayes, ISB/CAST, or a TOML map), ``keypoints`` (canonical body points per source),
``com`` (de Leva segment model, SESC), ``support`` (support polygon, dead-zone, ΔC_P),
``filters``, ``cop`` (CopPipeline, Eq. 4.3), ``mode_switch``, ``synthetic`` (MuJoCo operator),
``xsens_stream`` (MVN UDP protocol), ``devices`` (MocapReplay, MocapSynthetic, MocapLive),
``cop_cli`` (``hitl cop``).
"""

from devices.mocap.cop import CopConfig, CopPipeline, CopResult
from devices.mocap.devices import MocapLive, MocapReplay, MocapSynthetic
from devices.mocap.mode_switch import ModeSwitchConfig, ModeSwitchDetector
from devices.mocap.trial import ForcePlate, MocapTrial

__all__ = [
    "CopConfig",
    "CopPipeline",
    "CopResult",
    "ForcePlate",
    "MocapLive",
    "MocapReplay",
    "MocapSynthetic",
    "MocapTrial",
    "ModeSwitchConfig",
    "ModeSwitchDetector",
]
