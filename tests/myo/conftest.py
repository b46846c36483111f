from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

DATA = Path(__file__).parents[1] / "data" / "emg" / "myo_readings" / "12345-1"
LABELS = "0=rest,1=wave_in,2=wave_out,7=fist"


@pytest.fixture(scope="session")
def myo_records():
    from devices.myo.recording import parse_label_map, read_emg_csv

    m = parse_label_map(LABELS)
    return [read_emg_csv(DATA / f"{k}.txt", m) for k in (0, 1, 2, 7)]
