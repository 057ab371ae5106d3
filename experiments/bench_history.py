"""Benchmark the history of scheduled audits: `calibra run` over a project of four real datasets,
N times, then `calibra history` on the accumulated runs.

The project (written in a scratch folder) holds the Piper grape set, the SO-101 record set, the
Indy7 dataset.hdf5 and the Bridge debug set (--fps 5) from --data, with metric, change and SQL
checks. Each command runs in its own child process (wall time, peak RSS). `calibra history` is
timed after the first run, after 10 and after all N, against `calibra --version` in the same run
(the interpreter and import floor every command pays). Prints one JSON document.

    python experiments/bench_history.py --data ../shared/data --runs 100
"""

import argparse
import statistics
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _report import emit, machine, params  # noqa: E402
from bench_audit import measure  # noqa: E402  (one way of measuring, shared by the benches)

PROJECT = """name: bench
workspace: ws
checks:
  - check: nan_count == 0
  - check: p90(jitter_cv) < 0.5
    severity: warn
  - check: verdict != NOT_CERTIFIED
    severity: warn
  - change: metric_moved
  - change: new_critical_flags
  - change: episodes_removed
datasets:
  grape: {{source: {data}/lerobot_v30_piper_act_grape}}
  so101: {{source: {data}/lerobot_v30_so101_record_test, reference: lerobot_v30_so101_record_test}}
  indy7: {{source: {data}/isaaclab_hdf5_indy7_reach/datasets/dataset.hdf5}}
  bridge:
    source: {data}/rlds_bridge_v2_octo_debug
    options: {{fps: 5}}
"""
CHECK = """-- name: short_episodes
-- severity: warn
SELECT episode_index, n_frames FROM episode_metrics WHERE n_frames < 5
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=Path("../shared/data"), help="the shared datasets")
    parser.add_argument("--runs", type=int, default=100, help="how many runs to record")
    parser.add_argument("--scratch", type=Path, default=None, help="where the project goes (default: a temp dir)")
    parser.add_argument("--out", type=Path, default=None, help="also write the JSON here")
    args = parser.parse_args()
    scratch = args.scratch or Path(tempfile.mkdtemp(prefix="calibra_bench_history_"))
    project = scratch / "project"
    (project / "checks").mkdir(parents=True, exist_ok=True)
    (project / "calibra.yml").write_text(PROJECT.format(data=args.data.resolve()))
    (project / "checks" / "short.sql").write_text(CHECK)
    calibra = [sys.executable, "-m", "calibra"]
    run = [*calibra, "run", str(project), "--json"]
    history = [*calibra, "history", "grape", "--project", str(project)]
    runs, history_at = [], {}
    for i in range(1, args.runs + 1):
        runs.append(measure(run))
        if i in (1, 10, args.runs):
            history_at[i] = {"history": measure(history), "history_json": measure([*history, "--json"]),
                             "version": measure([*calibra, "--version"])}
    warm = [r["wall_s"] for r in runs[1:] if r.get("rc") in (0, 1)]
    last = history_at[args.runs]
    report = {
        "experiment": "bench_history", "machine": machine(), "params": params(args),
        "runs_recorded": sum(r.get("rc") in (0, 1) for r in runs),
        "first_run": runs[0],
        "later_runs_wall_s": {"median": statistics.median(warm) if warm else None,
                              "max": max(warm) if warm else None},
        "history": {str(n): {"wall_s": h["history"].get("wall_s"), "json_wall_s": h["history_json"].get("wall_s"),
                             "peak_rss_mb": h["history"].get("peak_rss_mb"),
                             "calibra_version_wall_s": h["version"].get("wall_s"),
                             "ratio_to_version": (h["history"]["wall_s"] / h["version"]["wall_s"]
                                                  if h["history"].get("wall_s") and h["version"].get("wall_s")
                                                  else None)}
                    for n, h in history_at.items()},
        "history_under_1s_after_all_runs": bool(last["history"].get("wall_s") and last["history"]["wall_s"] < 1.0),
        "failed": [r for r in runs if r.get("rc") not in (0, 1)][:3],
    }
    emit(report, args.out)


if __name__ == "__main__":
    main()
