"""Recording and replay of sessions: MCAP files of the bus, replays that the robot cannot tell
from a live operator. See ``hitl/record/README.md``.

* :class:`Recorder` / :class:`SessionWriter` (:mod:`hitl.record.recorder`): write a session;
* :func:`load` / :class:`Session` (:mod:`hitl.record.reader`): read one back (also truncated);
* :func:`schedule` / :class:`Replayer` (:mod:`hitl.record.replay`): replay it, in real time or
  lockstep;
* :func:`mcap_to_rrd` (:mod:`hitl.record.export`): the recording itself as a Rerun file;
* :mod:`hitl.record.cli`: ``hitl record`` and ``hitl replay``.
"""

from hitl.record.reader import Record, Session, load
from hitl.record.recorder import Recorder, RecorderConfig, RecordingError, SessionWriter
from hitl.record.replay import ReplayConfig, Replayer, Schedule, schedule

__all__ = [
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
    "schedule",
]
