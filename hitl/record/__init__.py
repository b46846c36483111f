"""Recording and replay of sessions: MCAP files of the bus, replays that the robot cannot tell
from a live operator. See ``hitl/record/README.md``.

* :class:`Recorder` / :class:`SessionWriter` (:mod:`hitl.record.recorder`): write a session;
* :class:`CrashSafeWriter` (:mod:`hitl.record.mcap_writer`): the MCAP file writer, a complete
  indexed file after every chunk;
* :func:`load` / :class:`Session` (:mod:`hitl.record.reader`): read one back; a damaged file
  raises :class:`DamagedRecording` unless ``salvage=True`` (:mod:`hitl.record.mcap_scan` is the
  bounded reader below it);
* :func:`recover` (:mod:`hitl.record.recover`): a complete, indexed copy of a damaged file;
* :func:`schedule` / :class:`Replayer` (:mod:`hitl.record.replay`): replay it, in real time or
  lockstep;
* :func:`mcap_to_rrd` (:mod:`hitl.record.export`): the recording itself as a Rerun file;
* :mod:`hitl.record.cli`: ``hitl record``, ``hitl record recover`` and ``hitl replay``.
"""

from hitl.record.mcap_writer import CrashSafeWriter
from hitl.record.reader import DamagedRecording, Record, Session, load
from hitl.record.recorder import Recorder, RecorderConfig, RecordingError, SessionWriter
from hitl.record.recover import recover
from hitl.record.replay import ReplayConfig, Replayer, Schedule, schedule

__all__ = [
    "CrashSafeWriter",
    "DamagedRecording",
    "Record",
    "Recorder",
    "RecorderConfig",
    "RecordingError",
    "ReplayConfig",
    "Replayer",
    "Schedule",
    "Session",
    "SessionWriter",
    "load",
    "recover",
    "schedule",
]
