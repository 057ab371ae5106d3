"""The cold audit of a 10 M-frame dataset on the embedded engine and on Ray with two local
workers, in one run, and what the measured per-shard cost projects for 100 M frames.

Generates (or reuses, --data) a LeRobot v2.1 dataset of 20,000 episodes x 500 frames x 14-D
without images, then, each in its own process with an empty workspace: `calibra audit` on the
embedded engine, and the same audit with its per-episode passes as --shards Ray tasks on a local
Ray of --workers CPUs. Reports wall time, the driver's peak memory, each task's time and its
worker's peak memory, compares the two engines' episode_metrics value by value, and projects 100 M
frames on 1, 8 and 64 workers from the measured cost per frame of a task and the driver's own
time (the dataset-level steps, scaled with the episodes). Prints one JSON document.

    python experiments/bench_distributed.py --episodes 20000 --frames 500 --shards 200 --workers 2
"""

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from _report import emit, machine, params  # noqa: E402

# One audit in a fresh process: the engine given, its timings and the peak memory of this process.
_AUDIT = """
import json, resource, sys, time
started = time.perf_counter()
import calibra
from calibra.engine.distributed import RayEngine
data, workspace, engine, shards, workers = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4]), int(sys.argv[5])
ray_engine = None
if engine == "ray":
    import ray
    ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False, configure_logging=False)
    ray_engine = RayEngine(shards=shards).start()
ready = time.perf_counter()
with calibra.open(data, workspace=workspace, engine=ray_engine) as ds:
    report = ds.audit()
out = {"wall_s": time.perf_counter() - started, "engine_start_s": ready - started,
       "driver_peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
       "n_frames": report["dataset"]["n_frames"], "n_episodes": report["dataset"]["n_episodes"]}
if ray_engine is not None:
    tasks = ray_engine.tasks
    out.update(passes_s=ray_engine.pass_seconds, tasks=len(tasks),
               task_s={"min": min(t["seconds"] for t in tasks), "max": max(t["seconds"] for t in tasks),
                       "sum": sum(t["seconds"] for t in tasks)},
               worker_peak_rss_mb=max(t["peak_rss_mb"] for t in tasks))
print(json.dumps(out))
"""


def audit(data: Path, workspace: Path, engine: str, shards: int, workers: int) -> dict:
    shutil.rmtree(workspace, ignore_errors=True)
    p = subprocess.run([sys.executable, "-c", _AUDIT, str(data), str(workspace), engine, str(shards), str(workers)],
                       capture_output=True, text=True)
    at = p.stdout.rfind('{"wall_s"')  # after DuckDB's progress bar, on the same line
    if p.returncode or at < 0:
        return {"error": (p.stderr or p.stdout)[-2000:]}
    return json.loads(p.stdout[at:].splitlines()[0])


def compare_tables(a: Path, b: Path) -> dict:
    """Both engines' episode_metrics: values equal to the last bit, and the largest relative
    difference elsewhere (DuckDB's parallel aggregates can differ in the last bit with the chunks)."""
    import numpy as np
    import pyarrow.parquet as pq

    def table(ws):
        return pq.read_table(next((ws / "datasets").iterdir()) / "episode_metrics.parquet").sort_by("episode_index")

    ta, tb = table(a), table(b)
    out = {"values": 0, "bit_identical": 0, "differing": {}, "max_relative_difference": 0.0}
    for name in ta.column_names:
        x, y = ta[name].to_pylist(), tb[name].to_pylist()
        out["values"] += len(x)
        same = [u == v for u, v in zip(x, y, strict=True)]
        out["bit_identical"] += sum(same)
        if not all(same):
            out["differing"][name] = len(same) - sum(same)
            pairs = np.array([(u, v) for u, v, ok in zip(x, y, same, strict=True)
                              if not ok and isinstance(u, float) and isinstance(v, float)])
            if pairs.size:
                rel = np.abs(pairs[:, 0] - pairs[:, 1]) / np.maximum(np.abs(pairs[:, 0]), 1e-300)
                out["max_relative_difference"] = max(out["max_relative_difference"], float(rel.max()))
    return out


def project(ray: dict, embedded: dict, frames: int, target: int = 100_000_000) -> dict:
    """Seconds for ``target`` frames on 1, 8 and 64 workers: the tasks' measured cost per frame
    spread over the workers, plus the driver's time outside the passes scaled with the data."""
    per_frame = ray["task_s"]["sum"] / frames  # every pass's tasks
    driver = max(ray["wall_s"] - ray["engine_start_s"] - sum(ray["passes_s"]), 0.0)
    scale = target / frames
    return {"model": "driver_s * scale + per_frame_s * target / workers", "per_frame_s": per_frame,
            "driver_s_measured": driver, "embedded_s_projected": embedded["wall_s"] * scale,
            **{f"{w}_workers_s": driver * scale + per_frame * target / w for w in (1, 8, 64)}}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=20_000)
    parser.add_argument("--frames", type=int, default=500)
    parser.add_argument("--dim", type=int, default=14)
    parser.add_argument("--shards", type=int, default=200)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--data", type=Path, default=None, help="reuse (or create) the generated dataset here")
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()

    from calibra.synth.demo import build_demo

    scratch = Path(tempfile.mkdtemp(prefix="calibra_bench_distributed_"))
    try:
        data = args.data or scratch / "dataset"
        started = time.perf_counter()
        build_demo(n_episodes=args.episodes, n_frames=args.frames, dim=args.dim, image_bytes=0, out=data)
        generated_s = time.perf_counter() - started
        embedded = audit(data, scratch / "ws_embedded", "embedded", args.shards, args.workers)
        ray = audit(data, scratch / "ws_ray", "ray", args.shards, args.workers)
        result = {"experiment": "bench_distributed", "machine": machine(), "params": params(args),
                  "generate_s": generated_s, "embedded": embedded, "ray": ray}
        if "error" not in embedded and "error" not in ray:
            result["episode_metrics_compared"] = compare_tables(scratch / "ws_embedded", scratch / "ws_ray")
            result["ray_vs_embedded_time"] = ray["wall_s"] / embedded["wall_s"]
            result["projection_100m_frames"] = project(ray, embedded, embedded["n_frames"])
        emit(result, args.out)
    finally:
        shutil.rmtree(scratch, ignore_errors=True)


if __name__ == "__main__":
    os.environ.setdefault("RAY_DEDUP_LOGS", "0")
    main()
