"""Turn ablation_benchmark.py's JSON into the table: per strategy, the mean (and, as the ratios are
heavy-tailed where a tiny coreset makes the MLP extrapolate wildly, the median) improvement in
held-out action MSE over random at the same keep fraction, the mean rank among strategies, and
win / tie / loss against random from paired t-tests over the seeds (scipy, p < 0.05), per dataset
and keep.

    python experiments/aggregate_ablation.py experiments/results/ablation.json [--markdown]
"""

import argparse
import json
from pathlib import Path

import numpy as np
from scipy import stats

ALPHA = 0.05


def aggregate(report: dict) -> dict:
    per_strategy: dict[str, dict] = {}
    cells = []
    for dataset, entry in report["datasets"].items():
        runs = entry.get("runs")
        if not runs:
            continue
        strategies = [s for s in runs if s != "full"]
        keeps = sorted({k for s in strategies for k in runs[s]}, key=float)
        for keep in keeps:
            table = {s: np.array(runs[s][keep]) for s in strategies if keep in runs[s]}
            if "random" not in table:
                continue
            seeds = len(table["random"])
            ranks = np.array([stats.rankdata([table[s][i] for s in table]) for i in range(seeds)])  # 1 = best
            for j, s in enumerate(table):
                p = per_strategy.setdefault(s, {"improvement": [], "rank": [], "win": 0, "tie": 0, "loss": 0})
                improvement = (table["random"] - table[s]) / table["random"]
                p["improvement"].append(float(improvement.mean()))
                p["rank"].append(float(ranks[:, j].mean()))
                if s != "random":
                    t = stats.ttest_rel(table[s], table["random"])
                    if np.isfinite(t.pvalue) and t.pvalue < ALPHA:
                        p["win" if table[s].mean() < table["random"].mean() else "loss"] += 1
                    else:
                        p["tie"] += 1
            cells.append({"dataset": dataset, "keep": float(keep), "seeds": seeds,
                          "full": float(np.mean(runs["full"]["1.0"])),
                          **{s: float(v.mean()) for s, v in table.items()}})
    summary = {s: {"mean_improvement_over_random": float(np.mean(p["improvement"])),
                   "median_improvement_over_random": float(np.median(p["improvement"])),
                   "mean_rank": float(np.mean(p["rank"])), "win": p["win"], "tie": p["tie"], "loss": p["loss"],
                   "cells": len(p["rank"])}
               for s, p in per_strategy.items()}
    return {"summary": dict(sorted(summary.items(), key=lambda kv: kv[1]["mean_rank"])), "cells": cells}


def markdown(result: dict) -> str:
    lines = ["| strategy | MSE improvement over random: mean | median | mean rank | win / tie / loss vs random |",
             "| --- | ---: | ---: | ---: | --- |"]
    for s, r in result["summary"].items():
        wtl = "—" if s == "random" else f"{r['win']} / {r['tie']} / {r['loss']}"
        lines.append(f"| {s} | {100 * r['mean_improvement_over_random']:+.1f}% | "
                     f"{100 * r['median_improvement_over_random']:+.1f}% | {r['mean_rank']:.2f} | {wtl} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("results", type=Path)
    parser.add_argument("--markdown", action="store_true", help="print the Markdown table instead of JSON")
    args = parser.parse_args()
    result = aggregate(json.loads(args.results.read_text()))
    print(markdown(result) if args.markdown else json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
