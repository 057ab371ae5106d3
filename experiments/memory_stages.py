"""Where a cold `calibra audit` reaches its peak memory: the exact peak resident memory of each
stage (landing, the frames pass, the per-episode table, the control mode read, the pairs step,
the catalog), read from the kernel's high-water mark (VmHWM), which is reset when each stage starts
(/proc/self/clear_refs). A sampler of the resident size misses short spikes; this does not. The
audit runs in this process, as `calibra audit DATA --json` would, in an empty workspace. Linux only.

    python experiments/memory_stages.py /path/to/lerobot_dataset --out stages.json

A stage's peak includes what the stages before it left resident. `report` is what follows the
catalog: the audit's own queries and its JSON.
"""

import argparse
import functools
import io
import os
import shutil
import sys
import tempfile
import time
from contextlib import redirect_stdout
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
sys.path.insert(0, str(HERE))

from _report import emit, machine, params  # noqa: E402


def high_water_mb() -> float:
    with open("/proc/self/status") as status:
        for line in status:
            if line.startswith("VmHWM"):
                return int(line.split()[1]) / 1024
    raise RuntimeError("no VmHWM in /proc/self/status")


def reset_high_water() -> None:
    with open("/proc/self/clear_refs", "w") as refs:
        refs.write("5")


class Stages:
    """Peak and time per wrapped function; a stage's peak excludes the stages nested in it."""

    def __init__(self) -> None:
        self.peaks: dict[str, float] = {}
        self.seconds: dict[str, float] = {}
        self.open: list[str] = []

    def close_segment(self) -> None:
        if self.open:
            label = self.open[-1]
            self.peaks[label] = max(self.peaks.get(label, 0.0), high_water_mb())
        reset_high_water()

    def wrap(self, owner, name: str, label: str | None = None) -> None:
        function, label = getattr(owner, name), label or name

        @functools.wraps(function)
        def timed(*args, **kwargs):
            self.close_segment()
            self.open.append(label)
            started = time.perf_counter()
            try:
                return function(*args, **kwargs)
            finally:
                self.close_segment()
                self.open.pop()
                self.seconds[label] = self.seconds.get(label, 0.0) + time.perf_counter() - started

        setattr(owner, name, timed)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("data", type=Path, help="the dataset to audit")
    ap.add_argument("--workspace", type=Path, help="an empty workspace to audit in (default: a temporary one)")
    ap.add_argument("--out", type=Path, help="also write the JSON here")
    ap.add_argument("--workers", type=int, help="threads computing the Python metrics (default: the engine's)")
    ap.add_argument("--chunk-frames", type=int, help="frames per chunk of the frames pass (default: the engine's)")
    args = ap.parse_args()
    if not Path("/proc/self/clear_refs").exists():
        sys.exit("memory_stages.py needs Linux's /proc/self/clear_refs")
    workspace = args.workspace or Path(tempfile.mkdtemp(prefix="calibra-memory-stages-"))
    if workspace.exists() and any(workspace.iterdir()):
        sys.exit(f"{workspace} is not empty: the audit must be cold")
    os.environ["CALIBRA_HOME"] = str(workspace)

    from calibra.cli import main as cli

    cli._tune_malloc()  # before anything loads pyarrow, as the command does
    import calibra.adapters.lerobot as lerobot
    import calibra.engine.open as engine
    from calibra.engine import kernels, materialise

    materialise.WORKERS = args.workers or materialise.WORKERS
    kernels.CHUNK_FRAMES = args.chunk_frames or kernels.CHUNK_FRAMES
    stages = Stages()
    stages.wrap(engine.landing, "land")
    for name in ("_read_footers", "_episode_frames"):
        stages.wrap(lerobot, name, f"land: {name.strip('_').replace('_', ' ')}")
    stages.wrap(engine.catalog, "define_landing")
    stages.wrap(engine, "materialise")
    stages.wrap(materialise.PythonPass, "run", "frames pass")
    stages.wrap(materialise, "_python_frame", "per-episode table")
    stages.wrap(materialise, "write_dataset_metrics")
    stages.wrap(engine.control_mode, "read", "control mode read")
    stages.wrap(engine.pairs, "write_pairs", "pairs")
    stages.wrap(engine.catalog, "define_metric_views")
    stages.wrap(engine.catalog, "publish")
    started = time.perf_counter()
    code = 0
    try:
        with redirect_stdout(io.StringIO()):  # the audit's JSON: this script prints its own
            sys.argv = ["calibra", "audit", str(args.data), "--json"]
            cli.run()
    except SystemExit as exc:
        code = exc.code or 0
    finally:
        if args.workspace is None:
            shutil.rmtree(workspace, ignore_errors=True)
    stages.peaks["report"] = high_water_mb()
    emit({"params": params(args), "machine": machine(), "exit_code": code,
          "workers": materialise.WORKERS, "chunk_frames": kernels.CHUNK_FRAMES,
          "seconds": round(time.perf_counter() - started, 2),
          "peak_mb": max(stages.peaks.values()),
          "stages": {k: {"peak_mb": round(v, 1), **({"seconds": round(stages.seconds[k], 2)}
                                                    if k in stages.seconds else {})}
                     for k, v in stages.peaks.items()}}, args.out)


if __name__ == "__main__":
    main()
