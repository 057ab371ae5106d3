"""A watch session: the recording folder's files followed (OS file events through watchdog
where it is installed, polling otherwise), and, each time what changed is complete, the folder
landed again (incrementally: only the new episodes are computed) and each new episode given its
verdict by calibra.reports.episode_verdict, the same rules and thresholds as certify.

Events go to ``emit(kind, data)``: started, waiting (a file is not finished: said once per file
and reason), verdict, error (the folder could not be landed as it stands), stale, summary.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import duckdb

from calibra.dataset import open_dataset
from calibra.errors import CalibraError
from calibra.lazy import pa
from calibra.reports.episode_verdict import LEROBOT_TOLERANCE_S, drop_command
from calibra.watch import files

META_PATIENCE_S = 2.0  # how long meta/ may disagree with the data while nothing is written


@dataclass
class WatchOptions:
    workspace: str | None = None
    action_key: str | None = None
    state_key: str | None = None
    source_options: dict = field(default_factory=dict)
    policy: str | None = None
    control_mode: str | None = None
    tolerance_s: float = LEROBOT_TOLERANCE_S
    settle_s: float = 0.2  # a file unchanged this long, and reading as finished, is complete
    poll_s: float = 0.2  # how often to look without file events
    stale_after_s: float | None = 600.0
    from_start: bool = False  # a verdict for the episodes already there, too


def _observer(root: Path, wake: threading.Event):
    """A watchdog observer that sets ``wake`` on any change under ``root``; None without watchdog."""
    try:
        from watchdog.events import FileSystemEventHandler
        from watchdog.observers import Observer
    except ImportError:
        return None
    if not root.is_dir():
        return None  # a file, or a folder not there yet: polled (the session tries again once it exists)

    class Wake(FileSystemEventHandler):
        def on_any_event(self, event):
            wake.set()

    observer = Observer()
    observer.schedule(Wake(), str(root), recursive=True)
    observer.daemon = True
    observer.start()
    return observer


class Session:
    def __init__(self, root: Path, options: WatchOptions, emit):
        self.root, self.options, self.emit = Path(root), options, emit
        self.seen: set[tuple[str, int]] = set()  # (source file, place in it) of each episode judged
        self.verdicts: list[dict] = []
        self.wake = threading.Event()
        self.stop = threading.Event()
        self._said: set[tuple] = set()
        self._changed_at: dict[Path, float] = {}
        self._last: dict = {}
        self._landed: dict | None = None
        self.started_at = time.monotonic()
        self.last_episode_at = self.started_at
        self._stale_said = False

    def _verdicts(self, fresh: bool) -> None:
        o = self.options
        ds = open_dataset(str(self.root), o.workspace, o.action_key, o.state_key,
                          source_options=o.source_options)
        try:
            # An episode is known by where it came from (its file, and its place among that file's
            # episodes), not by its number: a new bag or file that sorts before older ones renumbers them.
            rows = ds.sql("SELECT episode_index, coalesce(source_file, '') AS f, row_number() OVER (PARTITION BY "
                          "source_file ORDER BY episode_index) AS k FROM episodes ORDER BY episode_index").rows()
            new = [e for e, f, k in rows if (f, k) not in self.seen]
            verdicts = ds.episode_verdicts(new, o.policy, o.control_mode, o.tolerance_s)
        finally:
            ds.close()  # before the next landing replaces the catalog (DuckDB keeps one per path)
        self.seen.update((f, k) for _, f, k in rows)
        if fresh:  # the recorder's silence counts from the first look's end, not from before its landing
            self.last_episode_at = time.monotonic()
        if fresh and not o.from_start:
            counts = {v: sum(1 for x in verdicts if x["verdict"] == v) for v in ("PASS", "WARN", "FAIL")}
            self.emit("started", {"path": str(self.root), "existing": len(new), "existing_verdicts": counts})
            return
        if fresh:
            self.emit("started", {"path": str(self.root), "existing": 0, "existing_verdicts": {}})
        for v in verdicts:
            self.verdicts.append(v)
            self.emit("verdict", v)
        if verdicts:
            self.last_episode_at, self._stale_said = time.monotonic(), False

    def _say_once(self, kind: str, key: tuple, data: dict) -> None:
        if key not in self._said:
            self._said.add(key)
            self.emit(kind, data)

    def _complete(self, pending: list[Path]) -> bool:
        for p in pending:
            why = files.unfinished(p)
            if why:
                self._say_once("waiting", (p, why), {"file": str(p.relative_to(self.root) if p != self.root else p),
                                                     "why": why})
                return False
        if files.is_lerobot(self.root):
            why = files.lerobot_disagreement(self.root)
            quiet = time.monotonic() - max(self._changed_at.values(), default=0.0)
            if why and quiet < META_PATIENCE_S:
                self._say_once("waiting", ("meta", why), {"file": "meta/", "why": why})
                return False
            # Still disagreeing with nothing written for a while: not a recorder between two
            # writes but the dataset as it is; the landing's findings say what disagrees.
        return True

    def step(self) -> float | None:
        """Look once; land and judge what is complete. Returns how long until a changed file has
        settled, or None when nothing is waiting (then the next look waits for a file event)."""
        now = time.monotonic()
        snap = files.stat(files.recording_files(self.root))
        wall = time.time()
        for p, s in snap.items():
            if p not in self._last:  # first seen: it last changed at its modification time
                self._changed_at[p] = now - max(0.0, wall - s[1] / 1e9)
            elif self._last[p] != s:
                self._changed_at[p] = now
        self._last = snap
        if snap and snap != self._landed:
            pending = [p for p in snap if self._landed is None or self._landed.get(p) != snap[p]]
            settling = [self._changed_at[p] + self.options.settle_s - now for p in pending]
            if max(settling, default=0) > 0:
                return max(settling)
            if self._complete(pending):
                fresh = self._landed is None
                try:
                    self._verdicts(fresh)
                except (CalibraError, duckdb.Error, pa.ArrowException, OSError) as exc:
                    if files.stat(files.recording_files(self.root)) != snap:
                        # The recorder replaced a file while it was read (a v3.0 recorder rewrites
                        # its data file each episode; the landing may say so as bad input): what
                        # was read is void; judge again once it settles.
                        return self.options.poll_s
                    if not isinstance(exc, CalibraError):
                        raise  # nothing moved: a real error
                    self._say_once("error", ("error", str(exc)), {"error": str(exc)})
                self._landed = snap
            else:
                return self.options.poll_s  # complete in size, not yet in content: look again soon
        elif self._landed is None and not snap:
            self._say_once("waiting", ("nothing",), {"file": str(self.root), "why": "holds no recording yet"})
        stale = self.options.stale_after_s
        if stale and not self._stale_said and now - self.last_episode_at > stale and self._landed is not None:
            self._stale_said = True
            self.emit("stale", {"seconds": round(now - self.last_episode_at, 1)})
        return None

    def run(self, stop_after: int | None = None, timeout_s: float | None = None, until=None) -> dict:
        """Watch until Ctrl-C, ``stop_after`` new verdicts, ``timeout_s`` seconds, ``until()`` is
        true or ``stop`` is set; returns (and emits) the session's summary."""
        observer = _observer(self.root, self.wake)
        interrupted = False
        try:
            while not self.stop.is_set():
                if stop_after is not None and len(self.verdicts) >= stop_after:
                    break
                if timeout_s is not None and time.monotonic() - self.started_at > timeout_s:
                    break
                if until is not None and until(self):
                    break
                self.wake.clear()
                if observer is None and self.root.is_dir():
                    observer = _observer(self.root, self.wake)
                wait = self.step()
                if wait is not None:  # a file is settling: look again when it has
                    time.sleep(max(0.01, wait))
                elif observer is None:
                    time.sleep(self.options.poll_s)
                else:  # file events: sleep until one comes (at most a second, for the staleness guard)
                    self.wake.wait(1.0)
        except KeyboardInterrupt:
            interrupted = True
        finally:
            if observer is not None:
                observer.stop()
        summary = self.summary(interrupted)
        self.emit("summary", summary)
        return summary

    def summary(self, interrupted: bool = False) -> dict:
        by = {v: [x["episode_index"] for x in self.verdicts if x["verdict"] == v] for v in ("PASS", "WARN", "FAIL")}
        return {"path": str(self.root), "seconds": round(time.monotonic() - self.started_at, 1),
                "episodes": len(self.verdicts), "pass": len(by["PASS"]), "warn": len(by["WARN"]),
                "fail": len(by["FAIL"]), "failed_episodes": by["FAIL"], "warned_episodes": by["WARN"],
                "drop_command": drop_command(str(self.root), by["FAIL"]) if by["FAIL"] else None,
                "interrupted": interrupted}
