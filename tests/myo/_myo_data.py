"""Paths of the Myo test data (tests/data/emg/myo_readings, MIT; see tests/data/emg/SOURCE.md)."""

from pathlib import Path

DATA = Path(__file__).parents[1] / "data" / "emg" / "myo_readings" / "12345-1"
LABELS = "0=rest,1=wave_in,2=wave_out,7=fist"
