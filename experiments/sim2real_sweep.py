"""Severity sweeps for sim2real on real data: copies of a dataset with growing action noise, a
constant action bias, added latency (the state arrives late) and a faster clock, each compared
with the dataset itself. The gap (100 - PAI) should grow with the severity (Spearman per sweep)
and the component meant for the change should move most.

A LeRobot dataset is perturbed in place of a copy; another format is first exported as LeRobot
(the baseline both sides of every comparison come from). Prints one JSON document.

    python experiments/sim2real_sweep.py --data ../shared/data
"""

import argparse
import shutil
import sys
import tempfile
from pathlib import Path

from scipy.stats import spearmanr

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from _report import emit, machine, params  # noqa: E402

import calibra  # noqa: E402
from calibra.reports import sim2real  # noqa: E402
from calibra.synth.corrupt import Corruption, write_corrupted  # noqa: E402

DATASETS = ("isaaclab_hdf5_franka_stack_cube/datasets/dataset.hdf5", "isaaclab_hdf5_indy7_reach/datasets/dataset.hdf5",
            "lerobot_v21_unitree_g1_inspire", "lerobot_v30_piper_act_grape")
# The components by what they measure: a change is meant to move its family most.
FAMILIES = {"distribution": ("action_distribution", "state_distribution", "coverage", "joint"),
            "smoothness": ("smoothness",), "frequency": ("frequency",), "episode_length": ("episode_length",),
            "dynamics": ("dynamics",)}
# sweep -> (the Corruption field, its severities after 0, the family meant to move most)
SWEEPS = {
    "action_noise": ("action_noise", (0.05, 0.1, 0.2, 0.4), "smoothness"),
    "action_bias": ("action_bias", (0.1, 0.25, 0.5, 1.0), "distribution"),
    "latency": ("add_latency", (1, 2, 4, 8), "dynamics"),
    "control_rate": ("rate_factor", (1.25, 1.5, 2.0, 3.0), "frequency"),
}
IDENTITY = {"action_noise": 0.0, "action_bias": 0.0, "add_latency": 0, "rate_factor": 1.0}


def baseline(source: Path, scratch: Path, workspace: Path) -> Path:
    """The dataset as LeRobot: itself, or its export."""
    with calibra.open(source, workspace=workspace) as ds:
        if ds.info["format"] == "lerobot":
            return source
        out = scratch / (str(source.relative_to(source.parents[2]) if len(source.parents) > 2 else source.name)
                         .replace("/", "__") + ".lerobot")
        if not out.exists():
            ds.export([r[0] for r in ds.con.execute("SELECT episode_index FROM episodes").fetchall()], out)
        return out


def sweep(base: Path, name: str, scratch: Path, workspace: Path, levels=None) -> dict:
    field, severities, meant = SWEEPS[name]
    severities = levels or severities
    with calibra.open(base, workspace=workspace) as real:
        info = real.info
        points = [{"severity": 0, **_compare(real, real)}]
        for severity in severities:
            out = scratch / f"{base.name}.{name}.{severity}"  # base names are unique: exports are named by path
            if not out.exists():
                write_corrupted(Path(info["root"]), out, Corruption(**{field: severity}),
                                [Path(f) for f in info["steps"]["files"]], info["action_key"], info["state_key"])
            with calibra.open(out, workspace=workspace) as sim:
                points.append({"severity": severity, **_compare(sim, real)})
    gaps = [100 - p["pai"] for p in points]
    rho = spearmanr([p["severity"] for p in points], gaps).statistic
    drops = {c: (points[0]["scores"][c] or 0) - (points[-1]["scores"][c] or 0)
             for c in points[0]["scores"] if points[0]["scores"][c] is not None and points[-1]["scores"][c] is not None}
    family = {c: f for f, members in FAMILIES.items() for c in members}
    moved_most = family[max(drops, key=drops.get)] if drops else None
    return {"sweep": name, "meant": meant, "points": points, "spearman": float(rho), "moved_most": moved_most,
            "drops": drops, "ok": bool(rho >= 0.9 and moved_most == meant)}


def _compare(sim, real) -> dict:
    r = sim2real.compare(sim, real)
    return {"pai": r["pai"], "risk": r["risk"], "scores": {k: v["score"] for k, v in r["components"].items()}}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=Path("../shared/data"))
    parser.add_argument("--datasets", nargs="*", default=list(DATASETS), help="paths under --data")
    parser.add_argument("--scratch", type=Path, default=None)
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()
    scratch = args.scratch or Path(tempfile.mkdtemp(prefix="calibra_sweep_"))
    workspace = scratch / "workspace"
    results = {}
    for name in args.datasets:
        base = baseline(args.data / name, scratch, workspace)
        results[name] = {s: sweep(base, s, scratch, workspace) for s in SWEEPS}
    report = {"experiment": "sim2real_sweep", "machine": machine(), "params": params(args),
              "results": results,
              "all_ok": all(s["ok"] for r in results.values() for s in r.values())}
    emit(report, args.out)
    if not args.scratch:
        shutil.rmtree(scratch, ignore_errors=True)


if __name__ == "__main__":
    main()
