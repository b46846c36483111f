from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

from _myo_data import DATA, LABELS  # noqa: E402


@pytest.fixture(scope="session")
def myo_records():
    from devices.myo.recording import parse_label_map, read_emg_csv

    m = parse_label_map(LABELS)
    return [read_emg_csv(DATA / f"{k}.txt", m) for k in (0, 1, 2, 7)]
