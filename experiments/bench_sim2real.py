"""Benchmark sim2real against one cold audit, in the same run: a generated LeRobot dataset (by
default 2,000 episodes x 500 frames x 14-D, 1 M frames) and a copy of it with action noise
(written by `calibra corrupt --action-noise`), each command in its own child process (wall time,
peak RSS).

  audit_cold     `calibra audit DATASET` on an empty workspace: the baseline
  sim2real_cold  `calibra sim2real COPY DATASET` on an empty workspace: both landed and audited,
                 then compared
  sim2real_warm  the same again: only the comparison (the queries over both catalogs)

Prints one JSON document, with each time as a ratio of the cold audit.

    python experiments/bench_sim2real.py --episodes 2000 --frames 500
"""

import argparse
import os
import shutil
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from _report import emit, machine, params  # noqa: E402
from bench_audit import measure  # noqa: E402  (one way of measuring, shared by the benches)

from calibra.synth import simulate_dataset, write_lerobot_v21  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=2000)
    parser.add_argument("--frames", type=int, default=500)
    parser.add_argument("--dim", type=int, default=14)
    parser.add_argument("--data", type=Path, default=None, help="use this LeRobot dataset instead of generating one")
    parser.add_argument("--scratch", type=Path, default=None)
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()
    scratch = args.scratch or Path(tempfile.mkdtemp(prefix="calibra_bench_sim2real_"))
    data = args.data
    if data is None:
        data = scratch / "real"
        if not data.exists():
            write_lerobot_v21(simulate_dataset(args.episodes, args.frames, args.dim, 50.0, 0, defects={}), data)
    copy = scratch / "sim"
    calibra = [sys.executable, "-m", "calibra"]
    if not copy.exists():
        env = {**os.environ, "CALIBRA_HOME": str(scratch / "ws_copy")}
        measure([*calibra, "corrupt", str(data), "--action-noise", "0.1", "--out", str(copy), "--json"], env)
    results = {}
    for name, cmd in (("audit_cold", [*calibra, "audit", str(data), "--json"]),
                      ("sim2real_cold", [*calibra, "sim2real", str(copy), str(data), "--json"]),
                      ("sim2real_warm", [*calibra, "sim2real", str(copy), str(data), "--json"])):
        workspace = scratch / ("ws_audit" if name == "audit_cold" else "ws_pair")
        if name != "sim2real_warm":
            shutil.rmtree(workspace, ignore_errors=True)
        results[name] = measure(cmd, {**os.environ, "CALIBRA_HOME": str(workspace)})
    base = results["audit_cold"].get("wall_s")
    report = {"experiment": "bench_sim2real", "machine": machine(), "params": params(args),
              "frames_per_side": args.episodes * args.frames if args.data is None else None,
              "results": results,
              "ratio_to_cold_audit": {k: (v.get("wall_s") / base if base and v.get("wall_s") else None)
                                      for k, v in results.items()}}
    emit(report, args.out)


if __name__ == "__main__":
    main()
