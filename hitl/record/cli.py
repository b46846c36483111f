"""``hitl record`` and ``hitl replay``: the command line of :mod:`hitl.record`.

``register(subparsers)`` adds both commands to the ``hitl`` parser (``hitl/cli.py`` calls it);
``python -m hitl.record.cli record|replay ...`` runs them on their own. Helpers for the other
commands: :func:`add_record_flag` + :func:`recorder_for` (``hitl operator --record F``),
:func:`start_recorder` (a recorder with its own bus session, e.g. inside ``hitl demo``) and
:func:`run_with_robot` (a replay against a robot process it starts, e.g. ``hitl demo
--replay``, and what ``hitl replay --save`` runs).
"""

from __future__ import annotations

import argparse
import json
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from hitl import bus as busmod
from hitl import feedback as fb
from hitl.record.recorder import Recorder, RecorderConfig, RecordingError, check_writable

DEFAULT_NODE = "replay"
REALTIME_SLACK_S = 60.0
"""Real-time runs: the robot's --duration exceeds the session by this much (s)."""


# ------------------------------------------------------------------ helpers
def add_record_flag(parser: argparse.ArgumentParser) -> None:
    """``--record FILE.mcap`` on another command (operator, demo)."""
    parser.add_argument(
        "--record",
        metavar="FILE.mcap",
        default=None,
        help="record every message on hitl/<robot>/** to an MCAP file",
    )


def recorder_for(
    args: argparse.Namespace, bus: Any, session: dict[str, Any] | None = None
) -> Recorder | None:
    """A started recorder on ``bus`` when ``args.record`` is set, else None. Raises
    :class:`RecordingError` (unwritable path, full disk) before anything is recorded."""
    path = getattr(args, "record", None)
    if not path:
        return None
    return Recorder(bus, path, session=session).start()


def start_recorder(
    config: busmod.BusConfig,
    path: str | Path,
    *,
    robot: str = "moca",
    session: dict[str, Any] | None = None,
    recorder_config: RecorderConfig | None = None,
    node: str = "recorder",
) -> Recorder:
    """A started recorder with its own bus session (closed by ``Recorder.stop``). The path and
    the free space are checked before the bus is joined."""
    check_writable(Path(path), (recorder_config or RecorderConfig()).min_free_bytes)
    bus = busmod.Bus(config, robot=robot, node=node)
    try:
        rec = Recorder(bus, path, session=session, config=recorder_config, owns_bus=True)
    except BaseException:
        bus.close()
        raise
    return rec.start()


def load_for_replay(path: str | Path, salvage: bool = False) -> Any:
    """The session at ``path`` for a replay, with the warnings a user should see on stderr:
    what a salvage lost, a recording its recorder did not finish, another robot model.
    Raises :class:`hitl.record.reader.DamagedRecording` (one line) for a damaged file unless
    ``salvage``."""
    from hitl.record.reader import load

    session = load(path, salvage=salvage)
    if session.error:
        print(f"hitl replay: salvage: {session.error}", file=sys.stderr)
    elif not session.finished:
        print(
            f"hitl replay: warning: {path} was not finished by its recorder (killed?): "
            "what it received in its last second may be missing",
            file=sys.stderr,
        )
    if warn := session.model_mismatch():
        print(f"hitl replay: warning: {warn}", file=sys.stderr)
    return session


def robot_args_for(session_config: dict[str, Any]) -> list[str]:
    """``hitl robot`` flags that rebuild the recorded robot (scene, base start pose, null-space
    stiffness)."""
    out: list[str] = []
    if session_config.get("scene"):
        out += ["--scene", str(session_config["scene"])]
    base = session_config.get("base_start")
    if base is not None:
        out += ["--base-start", *(str(float(x)) for x in base)]
    if session_config.get("k_null") is not None:
        out += ["--k-null", str(float(session_config["k_null"]))]
    return out


def run_with_robot(
    path: str | Path,
    *,
    lockstep: bool = True,
    save: str | None = None,
    rerun_flags: Sequence[str] = (),
    speed: float = 1.0,
    only: Sequence[str] | None = None,
    robot: str = "moca",
    node: str = DEFAULT_NODE,
    duration: float | None = None,
    timeout: float = 3600.0,
    progress: bool | None = None,
    record: str | Path | None = None,
    loop: bool = False,
    lookahead: float = 0.05,
    salvage: bool = False,
) -> dict[str, Any]:
    """Replay ``path`` against a ``hitl robot`` process started here on a free loopback port.

    The robot is rebuilt from the session's metadata (scene, base start) and runs for the
    session's length (or ``duration`` s) in lockstep with the replay (default), or in real
    time (then it starts before the replay joins and is stopped with SIGTERM after it).
    ``save`` (an .rrd path) and ``rerun_flags`` go to the robot, so the Rerun output is the
    robot's response with the live view's blueprint. ``record``: also record the replayed
    session (inputs and the robot's response) to this MCAP file. ``loop``: start the session
    over (a new source each pass) until ``duration``. ``salvage``: replay what is readable
    from a damaged file (else it is refused, see :func:`load_for_replay`). Returns {"robot":
    its JSON summary, "replay": replay stats, "recorder": recorder stats or None, "returncode"}.
    """
    from hitl.record.replay import ReplayConfig, Replayer, schedule

    session = load_for_replay(path, salvage)
    plan = schedule(session, only)
    length = duration if duration is not None else plan.duration_s
    endpoint = busmod.free_endpoint()
    tmp = Path(tempfile.mkdtemp(prefix="hitl-replay-"))
    summary_file = tmp / "robot_summary.json"
    cmd = [
        sys.executable,
        "-m",
        "hitl.cli",
        "robot",
        "--listen",
        endpoint,
        "--robot",
        robot,
        "--duration",
        # real time: the robot's clock runs from its start, before the replay joins; it is
        # stopped (SIGTERM) once the replay is over
        f"{length if lockstep else length + REALTIME_SLACK_S:.6f}",
        "--summary-json",
        str(summary_file),
        *robot_args_for(session.config),
    ]
    if lockstep:
        cmd += ["--lockstep", "--lockstep-sources", node]
    if save:
        cmd += ["--save", str(save)]
    cmd += list(rerun_flags)
    if not save and not rerun_flags:
        cmd += ["--headless"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    out_lines: list[str] = []
    reader = threading.Thread(
        target=lambda: out_lines.extend(iter(proc.stdout.readline, "")),  # type: ignore[union-attr]
        daemon=True,
    )
    reader.start()
    rec: Recorder | None = None
    rec_stats = None
    if record is not None:
        try:
            rec = start_recorder(
                busmod.BusConfig.client_default(endpoint),
                record,
                robot=robot,
                session={
                    **session.config,
                    "replay_of": str(path),
                    "clock": "lockstep" if lockstep else "realtime",
                },
            )
        except BaseException:
            proc.kill()
            raise
        rec.wait_for_robot(min(timeout, 120.0))
    bus = busmod.Bus(busmod.BusConfig.client_default(endpoint), robot=robot, node=node)
    try:
        rp = Replayer(
            bus,
            plan,
            ReplayConfig(
                speed=speed,
                lockstep=lockstep,
                loop=loop,
                end_s=length,
                wait_robot=min(timeout, 120.0),
                progress=progress,
                lookahead=lookahead,
            ),
        )
        stats = rp.run()
        if not lockstep and proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    finally:
        bus.close()
        if rec is not None:
            rec_stats = rec.stop().as_dict()
        if proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        reader.join(timeout=10)
    summary = json.loads(summary_file.read_text()) if summary_file.exists() else None
    return {
        "returncode": proc.returncode,
        "robot": summary,
        "replay": stats.as_dict(),
        "recorder": rec_stats,
        "robot_output": "".join(out_lines) if proc.returncode else "",
    }


# ------------------------------------------------------------------ record
def drain_until_quiet(rec: Recorder, quiet_s: float, max_s: float) -> None:
    """Keep receiving until no sample came for ``quiet_s`` (at most ``max_s``): what the robot
    sent before it left may still be on its way (liveliness travels apart from the data)."""
    t_end = time.monotonic() + max_s
    last = -1
    while time.monotonic() < t_end and rec.received != last:
        last = rec.received
        rec.wait_for(last + 1, quiet_s)


def cmd_record(args: argparse.Namespace) -> int:
    out = Path(args.out or time.strftime("session-%Y%m%d-%H%M%S.mcap"))
    session: dict[str, Any] = {"clock": args.clock}
    if args.session_json:
        session.update(json.loads(args.session_json))
    if args.scene:
        session["scene"] = args.scene
    if args.base_start is not None:
        session["base_start"] = list(args.base_start)
    if args.note:
        session["note"] = args.note
    try:
        cfg = RecorderConfig(
            chunk_seconds=args.chunk_seconds,
            compression=args.compression,
            min_free_bytes=int(args.min_free_mb * 2**20),
        )
        rec = start_recorder(
            busmod.config_from_args(args, role="recorder"),
            out,
            robot=args.robot,
            session=session,
            recorder_config=cfg,
            node=args.node,
        )
    except (RecordingError, ValueError) as exc:
        print(f"hitl record: {exc}", file=sys.stderr, flush=True)
        return 2
    stop = threading.Event()

    def _sig(*_: Any) -> None:
        stop.set()

    signal.signal(signal.SIGTERM, _sig)
    signal.signal(signal.SIGINT, _sig)
    print(f"hitl record: recording {rec.key_expr} to {out}", flush=True)
    robot_seen = threading.Event()
    robot_gone = threading.Event()
    if args.until_robot_exits:
        import zenoh

        def _robot(sample: Any) -> None:
            if sample.kind == zenoh.SampleKind.PUT:
                robot_seen.set()
            elif robot_seen.is_set():
                robot_gone.set()
                stop.set()

        rec.bus.subscribe_liveliness("robot", _robot)

    # a write error (disk full) ends the recording at once, not at the end of --duration
    def _watch_writer() -> None:
        rec.finished.wait()
        stop.set()

    threading.Thread(target=_watch_writer, daemon=True).start()
    stop.wait(args.duration)
    if robot_gone.is_set():
        drain_until_quiet(rec, quiet_s=0.5, max_s=10.0)
    try:
        stats = rec.stop()
    except RecordingError as exc:  # the writer said why on stderr when it happened
        print(json.dumps({"out": str(out), "failed": str(exc), **rec.stats.as_dict()}))
        return 1
    print(json.dumps({"out": str(out), **stats.as_dict()}), flush=True)
    return 0


def cmd_recover(args: argparse.Namespace) -> int:
    """``hitl record recover IN OUT``: a complete, indexed copy of a torn or damaged file."""
    from hitl.record.recover import recover

    try:
        rep = recover(args.input, args.output)
    except OSError as exc:
        if isinstance(exc, FileNotFoundError):
            raise
        print(f"hitl: cannot write {args.output}: {exc.strerror or exc}", file=sys.stderr)
        return 1
    if not rep.was_complete:
        print(
            f"hitl record recover: {rep.messages} messages recovered into {rep.out}; lost "
            f"{rep.lost}",
            file=sys.stderr,
        )
    print(json.dumps(rep.as_dict()), flush=True)
    return 0


# ------------------------------------------------------------------ replay
def cmd_replay(args: argparse.Namespace) -> int:
    from hitl.record.reader import load
    from hitl.record.replay import REPLAYED_STREAMS, ReplayConfig, Replayer, schedule

    path = Path(args.session)
    if not path.is_file():
        raise FileNotFoundError(f"session file not found: {path}")
    only = args.only.split(",") if args.only else None
    progress = False if args.no_progress else None
    if args.info:
        s = load(path, salvage=args.salvage)
        if s.error:
            print(f"hitl replay: salvage: {s.error}", file=sys.stderr)
        plan = schedule(s, only, args.timeline)
        info = {
            "file": str(path),
            "complete": s.complete,
            "finished": s.finished,
            "indexed": bool(s.report and s.report.indexed),
            "error": s.error,
            "damage": [d.what for d in s.report.damage] if s.report else [],
            "messages": len(s.records),
            "chunks": len(s.chunks),
            "session": s.config,
            "model": s.metadata.get("hitl.model", {}),
            "software": s.metadata.get("hitl.software", {}),
            "duration_s": round(plan.duration_s, 6),
            "inputs": len(plan.inputs),
            "timelines": plan.timelines,
            "per_key": dict(sorted(s.count().items())),
        }
        print(json.dumps(info, indent=2))
        return 0
    if args.convert:
        from hitl.record.export import mcap_to_rrd

        s = load(path, salvage=args.salvage)  # a damaged file: one line, exit 2
        src = path
        with tempfile.TemporaryDirectory(prefix="hitl-convert-") as tmp:
            if s.error:  # --salvage: convert a recovered copy
                from hitl.record.recover import recover

                print(f"hitl replay: salvage: {s.error}", file=sys.stderr)
                src = recover(path, Path(tmp) / path.name).out
            try:
                out = mcap_to_rrd(src, args.convert)
            except RuntimeError as exc:
                print(f"hitl replay: {exc}", file=sys.stderr)
                return 1
        print(json.dumps({"converted": str(path), "rrd": str(out)}))
        return 0
    if only is not None:
        bad = set(only) - set(REPLAYED_STREAMS)
        if bad:
            print(f"hitl replay: --only: not a replayable stream: {sorted(bad)}", file=sys.stderr)
            return 2
    rerun_flags: list[str] = []
    if args.spawn:
        rerun_flags.append("--spawn")
    if args.rerun_url:
        rerun_flags += ["--rerun-url", args.rerun_url]
    if args.save or rerun_flags:
        res = run_with_robot(
            path,
            lockstep=True,
            save=args.save,
            rerun_flags=rerun_flags,
            only=only,
            robot=args.robot,
            node=args.node,
            duration=args.duration,
            progress=progress,
            lookahead=args.lookahead,
            salvage=args.salvage,
        )
        print(json.dumps({k: v for k, v in res.items() if k != "robot_output"}), flush=True)
        if res["returncode"] != 0:
            print(res["robot_output"], file=sys.stderr)
            return 1
        return 0
    session = load_for_replay(path, args.salvage)
    plan = schedule(session, only, args.timeline)
    bus = busmod.Bus(busmod.config_from_args(args, role="replay"), robot=args.robot, node=args.node)
    rp = Replayer(
        bus,
        plan,
        ReplayConfig(
            speed=args.speed,
            loop=args.loop,
            lockstep=args.lockstep,
            end_s=args.duration,
            wait_robot=args.wait_robot,
            progress=progress,
            lookahead=args.lookahead,
        ),
    )

    def _sig(*_: Any) -> None:
        rp.stop()

    signal.signal(signal.SIGTERM, _sig)
    signal.signal(signal.SIGINT, _sig)
    try:
        stats = rp.run()
    except TimeoutError as exc:
        print(f"hitl replay: {exc}", file=sys.stderr, flush=True)
        return 2
    finally:
        bus.close()
    print(json.dumps(stats.as_dict()), flush=True)
    return 0


# ------------------------------------------------------------------ parser
def _common(p: argparse.ArgumentParser) -> None:
    busmod.add_cli_flags(p)
    p.add_argument("--robot", default="moca", help="robot id in the keys (default: moca)")


def register(subparsers: Any) -> None:
    """Add ``record`` and ``replay`` to an argparse subparsers object."""
    r = subparsers.add_parser("record", help="record hitl/<robot>/** to an MCAP file")
    _common(r)
    r.add_argument("--out", metavar="SESSION.mcap", default=None)
    r.add_argument(
        "--duration", type=float, default=None, help="s of wall time (default: until stopped)"
    )
    r.add_argument(
        "--until-robot-exits",
        action="store_true",
        help="stop when the robot's liveliness token goes away",
    )
    r.add_argument("--clock", choices=["realtime", "lockstep"], default="realtime")
    r.add_argument("--scene", default=None, help="the robot's scene (session metadata)")
    r.add_argument("--base-start", type=float, nargs=3, default=None, metavar=("X", "Y", "YAW"))
    r.add_argument("--note", default=None, help="free text stored with the session")
    r.add_argument(
        "--session-json", default=None, help="JSON object merged into the session metadata"
    )
    r.add_argument(
        "--chunk-seconds",
        type=float,
        default=0.5,
        help="s of data per chunk, and the most a killed recorder loses besides its queue "
        "(default 0.5, at most 1)",
    )
    r.add_argument("--compression", choices=["zstd", "lz4", "none"], default="zstd")
    r.add_argument("--min-free-mb", type=float, default=64.0)
    r.add_argument("--node", default="recorder")
    r.set_defaults(func=cmd_record)
    actions = r.add_subparsers(dest="record_action", metavar="{recover}")
    rc = actions.add_parser(
        "recover",
        help="write a complete, indexed copy of a torn or damaged recording",
        description="Read IN.mcap as far as it is readable (a damaged chunk is skipped whole) "
        "and write every readable message to OUT.mcap with a new index and summary.",
    )
    rc.add_argument("input", metavar="IN.mcap")
    rc.add_argument("output", metavar="OUT.mcap")
    rc.set_defaults(func=cmd_recover)

    p = subparsers.add_parser("replay", help="republish a session's operator streams")
    _common(p)
    fb.add_cli_flags(p)
    p.add_argument("session", metavar="SESSION.mcap")
    p.add_argument("--speed", type=float, default=1.0, help="real-time rate (default 1)")
    p.add_argument("--loop", action="store_true", help="start over at the end (new source)")
    p.add_argument("--only", default=None, metavar="STREAMS", help="e.g. pose,stiffness")
    p.add_argument("--lockstep", action="store_true", help="follow the robot's state/clock")
    p.add_argument(
        "--lookahead",
        type=float,
        default=0.05,
        metavar="S",
        help="lockstep: s published ahead of the robot's clock, each input stamped with its due"
        " time (default 0.05; 0: only up to the clock; must be < 0.1)",
    )
    p.add_argument("--duration", type=float, default=None, help="s of session time to replay")
    p.add_argument("--timeline", choices=["auto", "ack", "receive"], default="auto")
    p.add_argument("--node", default=DEFAULT_NODE, help="node id (acks, liveliness)")
    p.add_argument("--wait-robot", type=float, default=30.0)
    p.add_argument("--info", action="store_true", help="print the session's summary and exit")
    p.add_argument(
        "--salvage",
        action="store_true",
        help="use what is readable from a damaged file (it is refused otherwise) and say "
        "how much was lost",
    )
    p.add_argument(
        "--convert",
        metavar="OUT.rrd",
        default=None,
        help="convert the recording itself to Rerun (rerun mcap convert) and exit",
    )
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(func=cmd_replay)


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="hitl", description="record and replay sessions")
    register(ap.add_subparsers(dest="command", required=True))
    return ap


def main(argv: list[str] | None = None) -> int:
    from hitl.cli import dispatch

    return dispatch(build_parser(), argv)


if __name__ == "__main__":
    sys.exit(main())
