"""calibra watch PATH: a verdict for each episode within seconds of its recorder saving it."""

import re
import sys
import threading
from pathlib import Path
from typing import Annotated

import typer

from calibra.cli import common
from calibra.errors import BadInput
from calibra.exit_codes import ExitCode
from calibra.policies import POLICY_NAMES
from calibra.reports.audit import check_policy
from calibra.reports.episode_verdict import LEROBOT_TOLERANCE_S
from calibra.reports.jsonable import to_json
from calibra.watch.files import HDF5_SUFFIXES

DURATION = re.compile(r"^(?P<n>\d+(\.\d+)?)(?P<unit>s|m|h)?$")
UNIT_S = {"s": 1, "m": 60, "h": 3600, None: 1}
STYLE = {"PASS": "green", "WARN": "yellow", "FAIL": "bold red"}


def parse_duration(text: str | None, flag: str) -> float | None:
    """10m, 30s, 1h or seconds; 0 or off for none."""
    if text is None or text in ("0", "off", "never"):
        return None
    m = DURATION.match(text.strip())
    if not m:
        raise BadInput(text, f"{flag} takes a duration such as 30s, 10m or 1h (or off)")
    return float(m.group("n")) * UNIT_S[m.group("unit")]


def _clock(seconds: float) -> str:
    m, s = divmod(int(seconds), 60)
    return f"{m}m {s}s" if m else f"{s}s"


def line(v: dict) -> str:
    """``[N] episode PASS | WARN | FAIL — metric = value``."""
    head = v["headline"]
    if head is not None:
        detail = head["message"]
    else:
        rate = f", {v['rate_hz']:.3g} Hz" if v["rate_hz"] else ""
        near = f", nearest episode at {v['nearest_distance']:.3g}" if v["nearest_distance"] is not None else ""
        detail = f"{v['n_frames']} frames{rate}{near}"
    more = f" (+{len(v['checks']) - 1} more)" if len(v["checks"]) > 1 else ""
    return f"[{v['episode_index']}] episode {v['verdict']} — {detail}{more}"


class Printer:
    """Renders the session's events: lines on the terminal, or JSON lines; verdicts also to the log."""

    def __init__(self, json_out: bool, remediate: bool, log_file: Path | None):
        self.json_out, self.remediate = json_out, remediate
        self.log = open(log_file, "a", encoding="utf-8") if log_file else None  # noqa: SIM115 - closed in close()
        self.worst = ExitCode.OK

    def __call__(self, kind: str, data: dict) -> None:
        if kind == "verdict":
            self.worst = max(self.worst, {"PASS": ExitCode.OK, "WARN": ExitCode.WARN, "FAIL": ExitCode.FAIL}[
                data["verdict"]])
            if self.log:
                self.log.write(to_json(data, indent=None) + "\n")
                self.log.flush()
        if self.json_out:
            sys.stdout.write(to_json({"event": kind, **data}, indent=None) + "\n")
            sys.stdout.flush()
            return
        out = common.out
        if kind == "started":
            c = data["existing_verdicts"]
            there = (f"{data['existing']} episodes already there ({c['PASS']} PASS, {c['WARN']} WARN, {c['FAIL']} FAIL)"
                     if data["existing"] else "no episode judged yet")
            out.print(f"watching {data['path']}: {there}; each new episode gets a verdict when it is saved "
                      "(Ctrl-C ends)", highlight=False, soft_wrap=True)
        elif kind == "verdict":
            out.print(f"[{STYLE[data['verdict']]}]{line(data)}[/]", highlight=False, soft_wrap=True)
            if self.remediate and data["verdict"] != "PASS":
                for step in data["remediation"]:
                    out.print(f"      → {step}", highlight=False, soft_wrap=True)
                out.print(f"      → to drop it afterwards: {data['drop_command']}", highlight=False, soft_wrap=True)
        elif kind == "waiting":
            out.print(f"[dim]waiting: {data['file']} {data['why']}[/]", highlight=False, soft_wrap=True)
        elif kind == "error":
            out.print(f"[red]cannot land the folder as it stands:[/] {data['error']} (watching on)", highlight=False,
                      soft_wrap=True)
        elif kind == "stale":
            out.print(f"[yellow]warning:[/] no new episode for {_clock(data['seconds'])}: is the recorder still "
                      "running?", highlight=False)
        elif kind == "summary":
            failed = f" (episodes {', '.join(map(str, data['failed_episodes']))})" if data["failed_episodes"] else ""
            out.print(f"session: {data['episodes']} episodes in {_clock(data['seconds'])} — {data['pass']} PASS, "
                      f"{data['warn']} WARN, {data['fail']} FAIL{failed}", highlight=False, soft_wrap=True)
            if data["drop_command"]:
                out.print(f"drop the failed ones: {data['drop_command']}", highlight=False, soft_wrap=True)

    def close(self) -> None:
        if self.log:
            self.log.close()


def _stream_into(path: Path, fps: float, session, failure: list) -> threading.Thread:
    """Read stdin's JSON lines into a recording at ``path`` on a thread of its own."""
    from calibra.watch.stream import StreamRecorder

    recorder = StreamRecorder(path, fps)
    session.recorder = recorder

    def read() -> None:
        try:
            for text in sys.stdin:
                recorder.feed(text)
            recorder.close()
        except Exception as exc:  # noqa: BLE001 - raised again on the main thread, where the command reports it
            failure.append(exc)
        finally:
            session.stream_done = True
            session.wake.set()

    thread = threading.Thread(target=read, daemon=True)
    thread.start()
    return thread


@common.handle_errors
@common.dataset_options()
def watch(
    path: Annotated[Path, typer.Argument(help="The recording folder (LeRobot v2.1 / v3.0, HDF5 files, MCAP bags), "
                                              "or with --stream the folder to record into.")],
    remediate: Annotated[bool, typer.Option("--remediate", help="Say what to do about each WARN / FAIL, and the "
                                                                "command that drops the episode.")] = False,
    log_file: Annotated[Path | None, typer.Option("--log-file", help="Append one JSON object per verdict "
                                                                     "to this file.")] = None,
    json_out: common.JsonFlag = False,
    stream: Annotated[bool, typer.Option("--stream", help="Read episodes as JSON lines from stdin (frames "
                                                          "{episode, t, action, state} or whole episodes) and "
                                                          "record them into PATH.")] = False,
    stream_fps: Annotated[float, typer.Option("--stream-fps", min=0.001, help="With --stream: the declared "
                                                                              "rate.")] = 30.0,
    stale_after: Annotated[str, typer.Option("--stale-after", help="Warn once when no new episode comes for "
                                                                   "this long (30s, 10m, 1h; off).")] = "10m",
    settle_s: Annotated[float, typer.Option("--settle-s", min=0.0, help="A file unchanged this long (and "
                                                                        "reading as finished) is complete.")] = 0.2,
    from_start: Annotated[bool, typer.Option("--from-start", help="Also judge the episodes already "
                                                                  "there.")] = False,
    stop_after: Annotated[int | None, typer.Option("--stop-after", min=1, help="Stop after this many "
                                                                               "verdicts.")] = None,
    timeout: Annotated[str | None, typer.Option("--timeout", help="Stop after this long (30s, 10m).")] = None,
    policy: Annotated[str | None, typer.Option(help=f"{POLICY_NAMES}: that family's "
                                                    "thresholds.")] = None,
    control_mode: common.ControlMode = None,
    tolerance_s: Annotated[float, typer.Option("--tolerance-s", min=0.0, help="LeRobot's timestamp tolerance: "
                                                                              "timestamps further from the "
                                                                              "frame_index / fps grid "
                                                                              "warn.")] = LEROBOT_TOLERANCE_S,
    src: common.SourceArgs | None = None,
) -> None:
    """Watch a recording folder and give each new episode PASS / WARN / FAIL within seconds of
    its file being complete: certify's rules on that episode, its rate against the declared fps,
    its timestamps against LeRobot's tolerance_s, near-duplicates. Ctrl-C ends with a summary.

    Exit code: 0 when every verdict was PASS, 1 with a WARN, 2 with a FAIL.

    Example: calibra watch ~/.cache/huggingface/lerobot/me/pick_cube --remediate --log-file session.jsonl
    """
    from calibra.watch.session import Session, WatchOptions

    check_policy(policy)
    if src.engine not in (None, "embedded"):
        raise BadInput("--engine", "calibra watch runs on the embedded engine (one episode at a time)")
    if stream and path.exists() and any(path.iterdir()):
        raise BadInput(path, "exists and is not empty: --stream records into a new folder")
    if not stream and not path.exists() and not path.parent.is_dir():
        raise BadInput(path, "neither exists nor has a folder to appear in")
    if not stream and path.is_file() and path.suffix.lower() not in (*HDF5_SUFFIXES, ".mcap"):
        raise BadInput(path, "is a file calibra watch does not follow: name a recording folder, an HDF5 file "
                             "or an MCAP bag")
    options = WatchOptions(src.workspace, src.action_key, src.state_key, src.options, policy, control_mode,
                           tolerance_s, settle_s, stale_after_s=parse_duration(stale_after, "--stale-after"),
                           from_start=from_start or stream)
    limit = parse_duration(timeout, "--timeout")
    printer = Printer(json_out, remediate, log_file)
    session = Session(path, options, printer)
    failure: list = []
    until = None
    try:
        if stream:
            session.stream_done = False
            _stream_into(path, stream_fps, session, failure)

            def until(s) -> bool:  # the input ended and every recorded episode has its verdict
                return bool(failure) or (s.stream_done and len(s.verdicts) >= len(s.recorder.written))

        session.run(stop_after, limit, until)
    finally:
        printer.close()
    if failure:
        raise failure[0]
    raise typer.Exit(int(printer.worst))
