"""Severity sweep: how each metric's dataset mean moves as each defect grows from 0 to 20%.

For every defect kind, a corrupted copy is written at each severity (`calibra corrupt`'s writer)
and audited; the curve of every metric (mean and 95% bootstrap interval) is recorded. Severity is
the fraction of frames dropped or spiked, the timestamp noise as a fraction of the frame period,
or the fraction of each episode a joint is frozen for. Prints JSON; with --png (matplotlib) also
plots the metric meant for each defect.

    python experiments/sensitivity.py --out experiments/out/sensitivity --png
"""

import argparse
import json
import shutil
import tempfile
from pathlib import Path

SEVERITIES = (0.0, 0.025, 0.05, 0.1, 0.15, 0.2)
MEANT = {"drop_frames": "dropout_rate", "inject_spikes": "jerk_spike_rate",
         "jitter": "jitter_cv", "freeze_joint": "stuck_joint_fraction"}


def corruption_for(kind: str, severity: float, fps: float, seed: int):
    from calibra.synth.corrupt import Corruption

    if kind == "drop_frames":
        return Corruption(drop_frames=severity, seed=seed)
    if kind == "inject_spikes":
        return Corruption(inject_spikes=severity, seed=seed)
    if kind == "jitter":
        return Corruption(add_jitter_ms=severity * 1000.0 / fps, seed=seed)
    return Corruption(freeze_joint=0, freeze_fraction=severity, seed=seed)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--dataset", help="a LeRobot dataset (default: a clean generated one)")
    ap.add_argument("--episodes", type=int, default=40)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, help="write sensitivity.json (and .png) here")
    ap.add_argument("--png", action="store_true", help="plot with matplotlib")
    args = ap.parse_args()

    import calibra
    from calibra.synth import simulate_dataset, write_lerobot_v21
    from calibra.synth.corrupt import write_corrupted

    scratch = Path(tempfile.mkdtemp(prefix="calibra_sensitivity_"))
    workspace = scratch / "workspace"
    source = Path(args.dataset) if args.dataset else write_lerobot_v21(
        simulate_dataset(args.episodes, 250, 7, 50.0, args.seed, defects={}), scratch / "clean")
    with calibra.open(source, workspace=workspace) as ds:
        info = ds.info
    curves = {}
    for kind in MEANT:
        curves[kind] = {}
        for severity in SEVERITIES:
            if severity == 0:
                target = source
            else:
                target = scratch / f"{kind}_{severity}"
                write_corrupted(Path(info["root"]), target, corruption_for(kind, severity, info["fps"], args.seed),
                                [Path(f) for f in info["steps"]["files"]], info["action_key"], info["state_key"])
            with calibra.open(target, workspace=workspace) as ds:
                curves[kind][severity] = {r["metric"]: {"mean": r["mean"], "ci_low": r["ci_low"],
                                                        "ci_high": r["ci_high"]}
                                          for r in ds.sql("SELECT * FROM dataset_metrics").to_dicts()}
    result = {"dataset": str(source) if args.dataset else f"generated clean, {args.episodes} episodes",
              "severities": list(SEVERITIES), "meant": MEANT, "curves": curves}
    if args.out:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "sensitivity.json").write_text(json.dumps(result, indent=2))
        if args.png:
            plot(result, args.out / "sensitivity.png")
    print(json.dumps(result, indent=2))
    shutil.rmtree(scratch, ignore_errors=True)


def plot(result: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(result["meant"]), figsize=(4 * len(result["meant"]), 3.2))
    for ax, (kind, metric) in zip(axes, result["meant"].items(), strict=True):
        xs = result["severities"]
        points = [result["curves"][kind][s][metric] for s in xs]
        ax.plot(xs, [p["mean"] for p in points], marker="o")
        ax.fill_between(xs, [p["ci_low"] for p in points], [p["ci_high"] for p in points], alpha=0.25)
        ax.set_title(f"{kind}\n→ {metric}", fontsize=9)
        ax.set_xlabel("severity")
    fig.tight_layout()
    fig.savefig(path, dpi=120)


if __name__ == "__main__":
    main()
