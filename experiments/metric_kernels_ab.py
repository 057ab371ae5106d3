"""Every Python metric's time, this checkout against an earlier commit, and whether any value moved.

Each side runs in a process of its own, from its own code (the earlier commit is checked out into
a temporary git worktree): it lands the dataset in a scratch workspace, reads the frames into the
engine's chunks once, then times every Python metric over every chunk as the engine runs them
(one metric after another on each chunk, derivatives shared within the chunk), on one thread. The
sides alternate for ``--rounds`` rounds and the best time of each is kept, so the machine's noise
reaches both. The values of every metric on every episode are compared bit for bit.

glibc's mmap threshold is raised in both: on the main thread numpy's chunk-sized temporaries are
otherwise handed back to the kernel and faulted in again on every call (a third of the time on
this machine), which the engine's worker threads do not pay.

    python experiments/metric_kernels_ab.py /path/to/lerobot_dataset --against 07576f9 --out ab.json
"""

import argparse
import os
import pickle
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))

from _report import emit, machine  # noqa: E402

MALLOC = {"MALLOC_MMAP_THRESHOLD_": str(2**28), "MALLOC_TRIM_THRESHOLD_": str(2**30)}


def side(data: str, workspace: str, out: str) -> None:
    """One side's run, in this process, with whichever calibra is first on sys.path."""
    import numpy as np

    import calibra
    from calibra.engine import kernels, macros
    from calibra.engine.materialise import options_of
    from calibra.metrics.frames import Constants

    python = [m for m in macros.scan().values() if m.is_python]
    with calibra.open(data, workspace=workspace) as ds:
        con, info = ds._cat.con, ds.info
        row = con.sql("SELECT action_low, action_high, state_low, state_high FROM dataset_constants").fetchall()[0]
        constants = Constants(*(None if v is None else np.asarray(v) for v in row))
        options = options_of(info)
        chunks = list(kernels.read_chunks(con, kernels.ROLES, None))
    seconds = {m.name: 0.0 for m in python}
    values: dict[str, list] = {m.name: [] for m in python}
    for chunk in chunks:
        shared: dict = {}
        for m in python:
            start = time.perf_counter()
            column = kernels.run_metrics(chunk, [m], options, constants, cache=shared)[m.name]
            seconds[m.name] += time.perf_counter() - start
            values[m.name].append(np.where(column.valid.reshape((-1,) + (1,) * (column.values.ndim - 1)),
                                           column.values, np.nan))
    ids = np.concatenate([c.ids for c in chunks])
    with open(out, "wb") as fh:
        pickle.dump({"frames": int(sum(c.t.size for c in chunks)), "seconds": seconds, "ids": ids,
                     "values": {k: np.concatenate(v) for k, v in values.items()}}, fh)


def _run_side(code_root: Path, data: str, scratch: Path, label: str, round_: int) -> dict:
    out = scratch / f"{label}_{round_}.pkl"
    env = {**os.environ, **MALLOC, "PYTHONPATH": str(code_root)}
    subprocess.run([sys.executable, str(Path(__file__).resolve()), "--side", data, "--workspace",
                    str(scratch / f"ws_{label}"), "--side-out", str(out)], cwd=code_root, env=env, check=True)
    with open(out, "rb") as fh:
        return pickle.load(fh)


def compare(data: str, against: str, rounds: int) -> dict:
    import numpy as np

    with tempfile.TemporaryDirectory(prefix="calibra_ab_") as tmp:
        scratch = Path(tmp)
        worktree = scratch / "earlier"
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", "-q", str(worktree), against],
                       check=True)
        try:
            runs = {"earlier": [], "this": []}
            for r in range(rounds):
                runs["earlier"].append(_run_side(worktree, data, scratch, "earlier", r))
                runs["this"].append(_run_side(ROOT, data, scratch, "this", r))
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(worktree)], check=False)
    earlier, this = runs["earlier"][0], runs["this"][0]
    same_episodes = bool(np.array_equal(earlier["ids"], this["ids"]))
    per_million = 1e3 * 1e6 / max(this["frames"], 1)
    metrics = {}
    for name in sorted(set(earlier["seconds"]) & set(this["seconds"]),
                       key=lambda n: -min(r["seconds"][n] for r in runs["earlier"])):
        before = min(r["seconds"][name] for r in runs["earlier"]) * per_million
        after = min(r["seconds"][name] for r in runs["this"]) * per_million
        a, b = earlier["values"][name], this["values"][name]
        metrics[name] = {"earlier_ms_per_million_frames": round(before, 1),
                         "this_ms_per_million_frames": round(after, 1),
                         "speed_up": round(before / after, 2) if after else None,
                         "same_values": bool(same_episodes and a.shape == b.shape
                                             and np.array_equal(a, b, equal_nan=True))}
    total = {k: round(sum(m[k] for m in metrics.values()), 1)
             for k in ("earlier_ms_per_million_frames", "this_ms_per_million_frames")}
    total["speed_up"] = round(total["earlier_ms_per_million_frames"] / total["this_ms_per_million_frames"], 2)
    return {"dataset": data, "frames": this["frames"], "against": against, "rounds": rounds,
            "every_value_the_same": all(m["same_values"] for m in metrics.values()),
            "total": total, "metrics": metrics}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("data", nargs="?", help="a dataset calibra can land")
    ap.add_argument("--against", default="HEAD", help="the earlier commit (default HEAD: what is not committed)")
    ap.add_argument("--rounds", type=int, default=2, help="alternate the two sides this many times, keep the best")
    ap.add_argument("--out", type=Path, help="also write the JSON here")
    ap.add_argument("--side", help=argparse.SUPPRESS)
    ap.add_argument("--workspace", help=argparse.SUPPRESS)
    ap.add_argument("--side-out", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.side:
        side(args.side, args.workspace, args.side_out)
        return
    if not args.data:
        ap.error("give the dataset to time")
    emit({"machine": machine(), **compare(args.data, args.against, args.rounds)}, args.out)


if __name__ == "__main__":
    main()
