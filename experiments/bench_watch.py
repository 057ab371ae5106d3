"""Seconds from an episode's file becoming complete to its verdict from `calibra watch`, on a
recording folder that already holds --episodes episodes (LeRobot v2.1, 2-core machine).

A recorder (this process) writes --new more episodes one at a time, --gap seconds apart, the way
LeRobot's does (frames' Parquet, then meta/ lines, then info.json); each episode is complete when
its info.json is in place. `calibra watch --json` runs in its own process; each verdict line is
timed as it arrives. In the same run, for scale: `calibra audit` of the same folder after the
last episode (the one-shot command that watch replaces), in a fresh process.

    python experiments/bench_watch.py --episodes 500 --new 20
"""

import argparse
import json
import shutil
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from _report import emit, machine, params  # noqa: E402


def _quantile(values: list[float], q: float) -> float:
    s = sorted(values)
    return s[min(len(s) - 1, int(q * len(s)))]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--episodes", type=int, default=500, help="episodes already in the folder")
    ap.add_argument("--new", type=int, default=20, help="episodes recorded while watch runs")
    ap.add_argument("--frames", type=int, default=300)
    ap.add_argument("--dim", type=int, default=7)
    ap.add_argument("--fps", type=float, default=30.0)
    ap.add_argument("--gap", type=float, default=3.0, help="seconds between two new episodes")
    ap.add_argument("--out", type=Path, help="also write the JSON here")
    args = ap.parse_args()
    from calibra.synth import simulate_dataset
    from calibra.synth.lerobot_writer import LeRobotV21Writer

    scratch = Path(tempfile.mkdtemp(prefix="calibra-bench-watch-"))
    root, workspace = scratch / "recording", scratch / "ws"
    episodes = simulate_dataset(args.episodes + args.new, args.frames, args.dim, args.fps, seed=5,
                                defects={"jerk_spikes": 0.05, "dropped_frames": 0.05})
    writer = LeRobotV21Writer(root, args.fps, args.dim)
    for ep in episodes[:args.episodes]:
        writer.add(ep)
    watch = subprocess.Popen([sys.executable, "-m", "calibra", "watch", str(root), "--workspace", str(workspace),
                              "--json", "--stale-after", "off", "--stop-after", str(args.new)],
                             stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    arrived: dict[int, float] = {}
    verdicts: dict[int, str] = {}
    started = threading.Event()
    startup: list[float] = []
    t0 = time.perf_counter()

    def read() -> None:
        for text in watch.stdout:
            event = json.loads(text)
            if event["event"] == "started":
                startup.append(time.perf_counter() - t0)
                started.set()
            elif event["event"] == "verdict":
                arrived[event["episode_index"]] = time.perf_counter()
                verdicts[event["episode_index"]] = event["verdict"]

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    try:
        if not started.wait(600):
            raise SystemExit("calibra watch did not start within 600 s")
        complete: dict[int, float] = {}
        for ep in episodes[args.episodes:]:
            writer.add(ep)
            complete[ep.index] = time.perf_counter()
            time.sleep(args.gap)
        watch.wait(120)
        reader.join(10)
        latency = [arrived[e] - complete[e] for e in complete if e in arrived]
        audit_started = time.perf_counter()
        subprocess.run([sys.executable, "-m", "calibra", "audit", str(root), "--workspace", str(scratch / "ws_audit"),
                        "--json"], capture_output=True, check=False)
        audit_s = time.perf_counter() - audit_started
    finally:
        if watch.poll() is None:
            watch.kill()
        shutil.rmtree(scratch, ignore_errors=True)
    report = {
        "params": params(args), "machine": machine(),
        "watch_start_s": round(startup[0], 2) if startup else None,
        "episodes_judged": len(latency), "episodes_recorded": args.new,
        "verdicts": {v: sum(1 for x in verdicts.values() if x == v) for v in ("PASS", "WARN", "FAIL")},
        "latency_s": {"median": round(statistics.median(latency), 3), "p95": round(_quantile(latency, 0.95), 3),
                      "max": round(max(latency), 3)} if latency else None,
        "cold_audit_of_the_folder_s": round(audit_s, 2),
        "note": "latency: from the episode's info.json being in place to its verdict line on watch's stdout; "
                "watch wakes on the file events (watchdog) and waits 0.2 s for a file to settle before reading it",
    }
    emit(report, args.out)


if __name__ == "__main__":
    main()
