"""Benchmark a cold and a warm `calibra audit` against a naive script, calibra's own earlier
code and lerobot-doctor.

Generates a LeRobot v2.1 dataset (default 2,000 episodes x 500 frames x 14-D, with a 4 KB
embedded image column per frame), then, in the same run and on the same files, times and
measures the peak resident memory of:

  calibra_cold   `calibra audit DATA --json` in an empty workspace, every shipped metric
  calibra_warm   the same command again (nothing changed): the median of 5 runs
  calibra_engine_metrics  a cold audit with only the per-frame SQL metrics (n_frames, jitter_cv,
                 dropout_rate, nan_count, frame_index_gaps and the timing view's three): the baseline
  naive          each episode's whole Parquet file read with pyarrow, metrics looped in numpy
  calibra_main   the same cold audit by calibra at --baseline-commit (default 5aa5f0e, the code
                 before the metric-layer rework), installed from this repository's history into
                 its own virtual environment under the scratch folder (skipped with --skip-baseline)
  lerobot_doctor `lerobot-doctor check DATA --json` (PyPI: lerobot-doctor), when installed, or
                 installed into its own virtual environment with --install-doctor

It also embeds what each metric costs (experiments/metric_costs.py: ms per million frames), and
with --scale K repeats the cold audit on a dataset K times as many episodes without the image
column, reporting its time and peak memory against the 1x dataset's cold audit of the same run.

Every command runs in its own child process; peak memory is that child's ru_maxrss. The round
runs twice: with the dataset's pages evicted from the OS page cache before every command
(posix_fadvise DONTNEED: a first look at data on disk), and with the page cache warm (data just
written or read). Prints one JSON document with the figures and the ratios against calibra_cold.

    python experiments/bench_audit.py --episodes 2000 --frames 500 --dim 14 --image-bytes 4096
"""

import argparse
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _report import emit  # noqa: E402

# Runs one command as a grandchild and reports its wall time and peak RSS (kB on Linux).
_MEASURE = """
import json, resource, subprocess, sys, time
t = time.perf_counter()
p = subprocess.run(sys.argv[1:], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
wall = time.perf_counter() - t
rss = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
print(json.dumps({"wall_s": wall, "peak_rss_mb": rss, "rc": p.returncode,
                  "stderr_tail": p.stderr[-2000:].decode(errors="replace")}))
"""

# The script a user would write: read each file whole, compute the metrics with numpy.
_NAIVE = """
import sys, json, glob
import numpy as np, pyarrow.parquet as pq
root, fps = sys.argv[1], float(sys.argv[2])
out = {}
for f in sorted(glob.glob(root + "/data/*/*.parquet")):
    t = pq.read_table(f)                   # every column, images included
    ts = t["timestamp"].to_numpy().astype(np.float64)
    ep = int(t["episode_index"][0].as_py())
    dt = np.diff(ts)
    missing = np.maximum(np.round(dt * fps) - 1, 0).sum()
    out[ep] = {"n_frames": len(ts), "jitter_cv": float(dt.std(ddof=1) / dt.mean()),
               "dropout_rate": float(missing / (len(ts) + missing))}
print(json.dumps({"episodes": len(out)}))
"""


def measure(cmd: list[str], env=None) -> dict:
    p = subprocess.run([sys.executable, "-c", _MEASURE, *cmd], capture_output=True, text=True, env=env)
    if p.returncode != 0:
        return {"rc": p.returncode, "error": p.stderr[-2000:]}
    return json.loads(p.stdout)


def evict(root: Path) -> None:
    """Drop the dataset's file pages from the OS page cache, so the next read comes from disk."""
    for f in root.rglob("*"):
        if f.is_file():
            fd = os.open(f, os.O_RDONLY)
            try:
                os.posix_fadvise(fd, 0, 0, os.POSIX_FADV_DONTNEED)
            finally:
                os.close(fd)


def run_round(data: Path, scratch: Path, doctor: str | None, naive: bool, cold_cache: bool,
              baseline: list[str] | None = None) -> dict:
    def timed(cmd, env=None):
        if cold_cache:
            evict(data)
        return measure(cmd, env)

    workspace = scratch / ("workspace_cold_cache" if cold_cache else "workspace_warm_cache")
    shutil.rmtree(workspace, ignore_errors=True)
    calibra = [sys.executable, "-m", "calibra", "audit", str(data), "--json"]
    env = calibra_env(workspace)
    results = {"calibra_cold": timed(calibra, env), "calibra_warm": warm_runs(timed, calibra, env)}
    shutil.rmtree(workspace, ignore_errors=True)
    results["calibra_engine_metrics"] = timed(calibra, {**env, "CALIBRA_MACROS": str(engine_macros(scratch))})
    if naive:
        results["naive"] = timed([sys.executable, "-c", _NAIVE, str(data), "50"])
    if baseline:
        shutil.rmtree(workspace, ignore_errors=True)
        results["calibra_main"] = timed([*baseline, "audit", str(data), "--json"], env)
    if doctor:
        results["lerobot_doctor"] = timed([doctor, "check", str(data), "--json"])
    cold = results["calibra_cold"]
    for name, r in results.items():
        if r.get("rc") == 0:
            r.pop("stderr_tail", None)
        if r.get("rc") == 0 and name != "calibra_cold" and cold.get("rc") == 0:
            r["time_vs_calibra_cold"] = r["wall_s"] / cold["wall_s"]
            r["memory_vs_calibra_cold"] = r["peak_rss_mb"] / cold["peak_rss_mb"]
    base = results["calibra_engine_metrics"]
    if cold.get("rc") == 0 and base.get("rc") == 0:  # a failed run has no time worth a ratio
        cold["time_vs_engine_metrics"] = cold["wall_s"] / base["wall_s"]
    shutil.rmtree(workspace, ignore_errors=True)
    return results


WARM_RUNS = 5  # the warm audit takes half a second: its median of a few runs, this machine being noisy


def warm_runs(timed, cmd, env) -> dict:
    """The warm audit WARM_RUNS times: the median run's figures, with every run's time."""
    runs = [timed(cmd, env) for _ in range(WARM_RUNS)]
    ok = sorted((r for r in runs if r.get("rc") == 0), key=lambda r: r["wall_s"])
    if not ok:
        return runs[0]
    return {**ok[len(ok) // 2], "runs_s": [round(r["wall_s"], 3) for r in runs]}


def calibra_env(workspace: Path) -> dict:
    """The environment calibra runs in: its own workspace, and Python caching bytecode as after a
    pip install (the baseline's virtual environment has it from pip; a PYTHONDONTWRITEBYTECODE
    set on this machine would make calibra alone compile its modules on every run)."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    return {**env, "CALIBRA_HOME": str(workspace)}


ENGINE_METRICS = ("integrity/n_frames", "integrity/non_increasing_steps", "integrity/nan_count",
                  "integrity/frame_index_gaps", "temporal/jitter_cv",
                  "temporal/dropout_rate", "temporal/median_dt_s", "temporal/grid_offset_s")


def engine_macros(scratch: Path) -> Path:
    """A macros/ folder holding only the engine issue's metrics."""
    from calibra.resources import data_dir

    folder = scratch / "engine_macros"
    for name in ENGINE_METRICS:
        source = next(data_dir("macros").glob(f"{name}.*"))  # a .sql macro or a .py metric
        target = folder / source.relative_to(data_dir("macros"))
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(source, target)
    return folder


def find_doctor(explicit: str | None, install: bool, scratch: Path) -> str | None:
    found = explicit or shutil.which("lerobot-doctor") or os.environ.get("LEROBOT_DOCTOR")
    if found or not install:
        return found
    venv = scratch / "venv_doctor"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    p = subprocess.run([str(venv / "bin" / "pip"), "install", "--quiet", "lerobot-doctor"], capture_output=True)
    return str(venv / "bin" / "lerobot-doctor") if p.returncode == 0 else None


def install_baseline(commit: str, scratch: Path) -> list[str] | str:
    """calibra as of ``commit`` (from this checkout's history) in its own venv: its command, or why not."""
    repo = Path(__file__).resolve().parents[1]
    source, venv = scratch / f"calibra_{commit}", scratch / f"venv_{commit}"
    source.mkdir(parents=True, exist_ok=True)
    archive = subprocess.run(["git", "-C", str(repo), "archive", commit], capture_output=True)
    if archive.returncode != 0:
        return f"git archive {commit} failed: {archive.stderr.decode()[-300:]}"
    subprocess.run(["tar", "-x", "-C", str(source)], input=archive.stdout, check=True)
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    p = subprocess.run([str(venv / "bin" / "pip"), "install", "--quiet", str(source)], capture_output=True)
    if p.returncode != 0:
        return f"pip install of {commit} failed: {p.stderr.decode()[-300:]}"
    # Its console script, not `python -m calibra`: -m puts the working directory first on sys.path,
    # so run from this checkout it imported this checkout's calibra, not the baseline (the figures
    # "at 5aa5f0e" of earlier runs were this code's).
    return [str(venv / "bin" / "calibra")]


def metric_costs(data: Path, scratch: Path) -> dict:
    """experiments/metric_costs.py on the benchmark dataset, in its own process."""
    script = Path(__file__).resolve().parent / "metric_costs.py"
    env = {**os.environ, "CALIBRA_HOME": str(scratch / "workspace_costs")}
    p = subprocess.run([sys.executable, str(script), str(data)], capture_output=True, text=True, env=env)
    return json.loads(p.stdout) if p.returncode == 0 else {"error": p.stderr[-1000:]}


def scale_round(args, scratch: Path, base: dict) -> dict:
    """The cold audit on a dataset ``args.scale`` times as large (no image column), against ``base``."""
    from calibra.synth.demo import build_demo

    data = scratch / "dataset_scaled"
    build_demo(n_episodes=args.episodes * args.scale, n_frames=args.frames, dim=args.dim, seed=args.seed,
               image_bytes=0, out=data)
    out = {"episodes": args.episodes * args.scale, "frames_per_episode": args.frames, "image_bytes_per_frame": 0}
    for label, cold_cache in (("page_cache_evicted", True), ("page_cache_warm", False)):
        workspace = scratch / f"workspace_scaled_{label}"
        shutil.rmtree(workspace, ignore_errors=True)
        if cold_cache:
            evict(data)
        r = measure([sys.executable, "-m", "calibra", "audit", str(data), "--json"], calibra_env(workspace))
        one = base.get(label, {}).get("calibra_cold", {})
        if r.get("rc") == 0 and one.get("rc") == 0:
            r.pop("stderr_tail", None)
            r["time_vs_1x_cold"] = r["wall_s"] / one["wall_s"]
            r["memory_vs_1x_cold"] = r["peak_rss_mb"] / one["peak_rss_mb"]
        out[label] = r
        shutil.rmtree(workspace, ignore_errors=True)
    shutil.rmtree(data, ignore_errors=True)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--episodes", type=int, default=2000)
    ap.add_argument("--frames", type=int, default=500)
    ap.add_argument("--dim", type=int, default=14)
    ap.add_argument("--image-bytes", type=int, default=4096)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--data", type=Path, help="reuse (or create) the generated dataset here")
    ap.add_argument("--doctor", help="path to the lerobot-doctor executable (default: on PATH)")
    ap.add_argument("--skip-doctor", action="store_true")
    ap.add_argument("--install-doctor", action="store_true", help="pip install lerobot-doctor into a scratch venv")
    ap.add_argument("--baseline-commit", default="5aa5f0e", help="earlier calibra to time beside this one")
    ap.add_argument("--skip-baseline", action="store_true")
    ap.add_argument("--scale", type=int, default=0, help="also audit a dataset this many times as large")
    ap.add_argument("--out", type=Path, help="also write the JSON here")
    ap.add_argument("--skip-naive", action="store_true")
    ap.add_argument("--keep", action="store_true", help="keep the generated dataset")
    ap.add_argument("--warm-cache-only", action="store_true", help="skip the evicted-page-cache round")
    args = ap.parse_args()

    from calibra.synth.demo import build_demo

    scratch = Path(tempfile.mkdtemp(prefix="calibra_bench_"))
    data = args.data or scratch / "dataset"
    t = time.perf_counter()
    if not (args.data and (data / "meta" / "info.json").exists()):  # --data of an earlier run is reused
        build_demo(n_episodes=args.episodes, n_frames=args.frames, dim=args.dim, seed=args.seed,
                   image_bytes=args.image_bytes, out=data)
    generate_s = time.perf_counter() - t
    size_mb = sum(f.stat().st_size for f in data.rglob("*") if f.is_file()) / 2**20

    doctor = None if args.skip_doctor else find_doctor(args.doctor, args.install_doctor, scratch)
    baseline = None if args.skip_baseline else install_baseline(args.baseline_commit, scratch)
    baseline_note = baseline if isinstance(baseline, str) else None
    baseline = baseline if isinstance(baseline, list) else None
    rounds = {}
    if not args.warm_cache_only:
        rounds["page_cache_evicted"] = run_round(data, scratch, doctor, not args.skip_naive, cold_cache=True,
                                                 baseline=baseline)
    rounds["page_cache_warm"] = run_round(data, scratch, doctor, not args.skip_naive, cold_cache=False,
                                          baseline=baseline)
    doctor_note = None if doctor else ("--skip-doctor" if args.skip_doctor else
                                       "lerobot-doctor not installed (pip install lerobot-doctor, or --install-doctor)")
    costs = metric_costs(data, scratch)
    scaled = scale_round(args, scratch, rounds) if args.scale else None
    emit({
        "dataset": {"episodes": args.episodes, "frames_per_episode": args.frames, "dim": args.dim,
                    "image_bytes_per_frame": args.image_bytes, "size_mb": round(size_mb, 1),
                    "generate_s": round(generate_s, 1)},
        "machine": {"cpus": os.cpu_count(), "python": platform.python_version(), "platform": platform.platform()},
        "lerobot_doctor_skipped": doctor_note,
        "baseline": None if args.skip_baseline else {"commit": args.baseline_commit, "error": baseline_note},
        "results": rounds,
        "metric_costs": costs,
        "scaled": scaled,
    }, args.out)
    if not args.keep:
        shutil.rmtree(scratch, ignore_errors=True)


if __name__ == "__main__":
    main()
