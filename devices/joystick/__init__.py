"""Joystick/gamepad operator device: live (Linux evdev or the ``/dev/input/js*`` joystick API),
replay (an event log) and synthetic (a script or a policy); a TOML mapping of axes to base
velocity or base virtual torque and of buttons to modes, hand and priority presets.

Modules: ``events`` (JoyEvent, AxisRange), ``js_api`` (struct js_event, JsReader),
``evdev_source`` (EvdevReader), ``mapping`` (the mapping file, dead-zones), ``log`` (the event
log), ``sources`` (ReplaySource, SyntheticSource), ``device`` (JoystickDevice, JoystickConfig,
registered as ``joystick``).
"""

from devices.joystick.device import JoystickConfig, JoystickDevice, make_joystick
from devices.joystick.mapping import JoystickMapping, load_mapping

__all__ = ["JoystickConfig", "JoystickDevice", "JoystickMapping", "load_mapping", "make_joystick"]
