"""Does calibra cure repair what calibra corrupt breaks, and leave clean data as good as it was?

For each real LeRobot dataset named: plant dropped frames, action spikes and timestamp jitter in
a copy (calibra corrupt's writer), cure the copy with the default remedies, and compare both with
the original's 95% intervals:

- dropout_rate and jitter_cv of the cured copy are within the original's interval (or outside it
  by less than the metric's negligible difference), or better;
- jerk_spike_rate loses at least half of what the spikes added;
- no metric that the corruption left within its interval is pushed to its worse side by the cure
  (a metric without a better direction: outside the interval at all, unless a remedy is meant to move it).

Then the no-harm check on each dataset as it is: a behaviour-cloning MLP (experiments/ablation_benchmark.py's
learner) trained on the cured dataset and one trained on the source, both tested on the source's
held-out episodes; the cured one's action MSE must be within 5% of the source's (mean over seeds).
The check binds on the clean sets, those `calibra certify` certifies outright; on the others the
figure is reported, since there the cure removes what the held-out source episodes still contain.
Prints one JSON document.

    python experiments/cure_proof.py --data ../shared/data --out experiments/results/cure_proof.json
"""

import argparse
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from _report import emit, machine, params  # noqa: E402
from ablation_benchmark import bc_mse, episodes_of  # noqa: E402

import calibra  # noqa: E402
from calibra.reports.side_by_side import before_after  # noqa: E402
from calibra.synth.corrupt import Corruption, write_corrupted  # noqa: E402
from calibra.transforms.cure_dataset import MEANT, CureOptions, cure  # noqa: E402

DATASETS = ("lerobot_v21_unitree_g1_inspire", "lerobot_v30_piper_act_grape", "lerobot_v30_lingzu_bimanual_open50")
NO_HARM = 0.05  # the cured dataset's held-out MSE may be at most 5% above the source's
GOOD = ("within", "negligible", "better")


def _cured(source: Path, out: Path, workspace: Path) -> dict:
    with calibra.open(source, workspace=workspace) as ds:
        return cure(ds, out, CureOptions())


def repair(root: Path, corruption: Corruption, scratch: Path, workspace: Path) -> dict:
    """Corrupt a copy, cure it, and score the three criteria against the original's intervals."""
    with calibra.open(root, workspace=workspace) as original:
        info = original.info
        broken = scratch / f"{root.name}.corrupted"
        write_corrupted(root, broken, corruption, [Path(f) for f in info["steps"]["files"]], info["action_key"],
                        info["state_key"])
        cured_path = scratch / f"{root.name}.cured"
        manifest = _cured(broken, cured_path, workspace)
        with calibra.open(broken, workspace=workspace) as c, calibra.open(cured_path, workspace=workspace) as k:
            corrupted = {r["metric"]: r for r in before_after(original, c)}
            cured = {r["metric"]: r for r in before_after(original, k)}
    meant = {m for ms in MEANT.values() for m in ms}
    clock = {m: cured[m]["against_interval"] for m in ("dropout_rate", "jitter_cv")}
    o, a = cured["jerk_spike_rate"]["before"], cured["jerk_spike_rate"]["after"]
    added = corrupted["jerk_spike_rate"]["after"] - o
    left = a - o
    pushed = [m for m, r in cured.items() if corrupted[m]["against_interval"] in ("within", "negligible")
              and (r["against_interval"] == "worse" or (r["against_interval"] == "outside" and m not in meant))]
    return {
        "clock_within": clock, "clock_ok": all(v in GOOD for v in clock.values()),
        "jerk_spike_rate": {"original": o, "corrupted": corrupted["jerk_spike_rate"]["after"], "cured": a,
                            "share_of_added_removed": 1 - left / added if added > 0 else None},
        "jerk_ok": added > 0 and left <= 0.5 * added,
        "pushed_out": pushed, "none_pushed_out": not pushed,
        "frames": {"original": info["n_frames"], "cured": manifest["frames_after"]},
        "metrics": {m: {"original": cured[m]["before"], "interval": [cured[m]["ci_low"], cured[m]["ci_high"]],
                        "corrupted": corrupted[m]["after"], "corrupted_vs_interval": corrupted[m]["against_interval"],
                        "cured": cured[m]["after"], "cured_vs_interval": cured[m]["against_interval"]}
                    for m in cured},
    }


def no_harm(root: Path, scratch: Path, workspace: Path, seeds: int, steps: int) -> dict:
    """Held-out action MSE of BC trained on the cured dataset against BC trained on the source."""
    cured_path = scratch / f"{root.name}.clean_cured"
    manifest = _cured(root, cured_path, workspace)
    with calibra.open(root, workspace=workspace) as ds:
        source = episodes_of(ds)
        verdict = ds.certify()["verdict"]
    with calibra.open(cured_path, workspace=workspace) as ds:
        by_new = episodes_of(ds)
    cured = {int(old): by_new[new] for old, new in manifest["episode_map"].items() if new in by_new}
    ids = np.array(sorted(set(source) & set(cured)))
    runs = {"source": [], "cured": []}
    for seed in range(seeds):
        rng = np.random.default_rng(seed)
        test_ids = set(rng.choice(ids, size=max(1, len(ids) // 5), replace=False).tolist())
        train = [int(e) for e in ids if e not in test_ids]
        test = [source[e] for e in sorted(test_ids)]
        runs["source"].append(bc_mse([source[e] for e in train], test, steps, np.random.default_rng(1000 + seed)))
        runs["cured"].append(bc_mse([cured[e] for e in train], test, steps, np.random.default_rng(1000 + seed)))
    src, cur = float(np.mean(runs["source"])), float(np.mean(runs["cured"]))
    return {"certify": verdict, "binding": verdict == "CERTIFIED", "heldout_mse": {"source": src, "cured": cur},
            "ratio": cur / src, "ok": cur <= (1 + NO_HARM) * src, "per_seed": runs}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=Path(__file__).resolve().parents[2] / "shared" / "data")
    parser.add_argument("--datasets", nargs="+", default=list(DATASETS))
    parser.add_argument("--drop-frames", type=float, default=0.1)
    parser.add_argument("--inject-spikes", type=float, default=0.02)
    parser.add_argument("--add-jitter-ms", type=float, default=3.0)
    parser.add_argument("--seeds", type=int, default=3, help="BC trainings per side for the no-harm check")
    parser.add_argument("--steps", type=int, default=1500, help="gradient steps per BC training")
    parser.add_argument("--workspace", type=Path, default=None)
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()

    started = time.perf_counter()
    corruption = Corruption(drop_frames=args.drop_frames, inject_spikes=args.inject_spikes,
                            add_jitter_ms=args.add_jitter_ms, seed=0)
    scratch = Path(tempfile.mkdtemp(prefix="calibra_cure_proof_"))
    workspace = args.workspace or scratch / "workspace"
    results = {}
    try:
        for name in args.datasets:
            root = args.data / name
            if not root.exists():
                results[name] = {"skipped": f"{root} is absent"}
                continue
            results[name] = {"repair": repair(root, corruption, scratch, workspace),
                             "no_harm": no_harm(root, scratch, workspace, args.seeds, args.steps)}
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    done = [r for r in results.values() if "repair" in r]
    emit({"experiment": "cure_proof", "machine": machine(), "params": params(args),
          "elapsed_s": round(time.perf_counter() - started, 1),
          "all_pass": bool(done) and all(r["repair"]["clock_ok"] and r["repair"]["jerk_ok"]
                                         and r["repair"]["none_pushed_out"]
                                         and (r["no_harm"]["ok"] or not r["no_harm"]["binding"]) for r in done),
          "datasets": results}, args.out)


if __name__ == "__main__":
    main()
