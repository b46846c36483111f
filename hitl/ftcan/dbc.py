"""The project's DBC files, loaded once with cantools: ``jr3.dbc`` (JR3 behind the
jr3-mbed-firmware-can interface, node 1), ``ati_netcanoem.dbc`` (ATI NETCANOEM, base 0x20) and
``handle.dbc`` (the handle's push switch)."""

from __future__ import annotations

from functools import cache
from importlib import resources
from pathlib import Path
from typing import Any

DBC_DIR = Path(str(resources.files("hitl") / "ftcan"))


@cache
def database(name: str) -> Any:
    """The cantools database of ``name`` (``jr3``, ``ati_netcanoem`` or ``handle``)."""
    import cantools

    path = DBC_DIR / f"{name}.dbc"
    if not path.is_file():
        raise FileNotFoundError(f"no DBC file {path}")
    return cantools.database.load_file(str(path), strict=True)
