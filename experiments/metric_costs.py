"""What each metric costs: milliseconds per million frames, on one landed dataset, one core.

Lands (or reuses) the dataset, then times, in this process, with nothing else of calibra running:
  frames_read        DuckDB streaming the frames (episode, frame, timestamp, action, state) flat,
                     cut into chunks of whole episodes: the input of every Python metric
  moments            the per-episode, per-dimension moments the dataset ranges come from
  <python metric>    its definition over every chunk, with its own derivatives (nothing shared)
  python_shared      every Python metric over every chunk as the engine runs them (derivatives
                     shared within a chunk), on one thread
  sql_scan           one SQL pass computing only n_frames: the cost of scanning step_intervals
  <sql metric>       a SQL pass computing that macro alone, less sql_scan
Prints one JSON document (also what experiments/bench_audit.py embeds).

    python experiments/metric_costs.py ../shared/data/lerobot_v30_piper_act_grape
"""

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _report import emit, machine  # noqa: E402


def costs(source: str, repeat: int = 1) -> dict:
    import numpy as np

    import calibra
    from calibra.engine import catalog, kernels, macros
    from calibra.engine.materialise import options_of
    from calibra.metrics.frames import Constants

    registry = macros.scan()
    with calibra.open(source) as ds:
        con, info = ds._cat.con, ds.info
        n_frames = int(info["n_frames"])
        per_million = 1e3 * 1e6 / max(n_frames, 1)  # seconds -> ms per million frames

        def best(fn):
            times = []
            for _ in range(repeat):
                start = time.perf_counter()
                fn()
                times.append(time.perf_counter() - start)
            return min(times)

        out = {}
        chunks = []
        out["frames_read"] = best(lambda: chunks.__setitem__(slice(None), list(
            kernels.read_chunks(con, kernels.ROLES, None))))
        out["moments"] = best(lambda: [kernels.moments(c) for c in chunks])
        options = options_of(info)
        row = con.sql("SELECT action_low, action_high, state_low, state_high FROM dataset_constants").fetchall()[0]
        constants = Constants(*(None if v is None else np.asarray(v) for v in row))
        python = [m for m in registry.values() if m.is_python]
        for m in python:
            out[m.name] = best(lambda m=m: [kernels.run_metrics(c, [m], options, constants) for c in chunks])
        out["python_shared"] = best(lambda: [kernels.run_metrics(c, python, options, constants) for c in chunks])

        def sql_pass(metrics):
            sql = catalog.render("analyzer_pass", view="step_intervals", metrics=metrics, filtered=False)
            return best(lambda: con.sql(sql).fetchall())

        scan = sql_pass([registry["n_frames"]])
        out["sql_scan"] = scan
        for m in registry.values():
            if not m.is_python and m.name != "n_frames":
                out[m.name] = max(sql_pass([m]) - scan, 0.0)
    return {
        "dataset": source, "frames": n_frames, "episodes": int(info["n_episodes"]),
        "ms_per_million_frames": {k: round(v * per_million, 1) for k, v in
                                  sorted(out.items(), key=lambda kv: -kv[1])},
        "language": {m.name: "python" if m.is_python else "sql" for m in registry.values()},
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("source", help="a dataset calibra can land (a folder, a file, a Hub ID)")
    ap.add_argument("--repeat", type=int, default=1, help="time each part this many times, keep the best")
    ap.add_argument("--out", type=Path, help="also write the JSON here")
    args = ap.parse_args()
    emit({"machine": machine(), **costs(args.source, args.repeat)}, args.out)


if __name__ == "__main__":
    main()
