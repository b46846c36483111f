"""Paths of the real recordings copied into tests/data/emg (see SOURCE.md there)."""

from pathlib import Path

DATA = Path(__file__).resolve().parents[1] / "data" / "emg"
C3D = DATA / "pyomeca_biceps_triceps" / "markers_analogs.c3d"
KTK_CSV = DATA / "kineticstoolkit_biceps" / "emg_biceps_brachii.csv"
MYO_TXT = DATA / "myo_readings" / "12345-1_7_first2000.txt"
