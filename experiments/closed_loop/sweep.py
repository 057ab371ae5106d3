"""The closed loop: does `calibra predict` rank datasets by the success a policy trained on them
reaches in simulation? Metaworld 3 experts record demonstrations with operator-like noise as
LeRobot datasets; each condition (clean, each `calibra corrupt` defect at three severities, a
constant action bias, a share of failed attempts, an action lag, fewer demonstrations) is
landed, predicted by calibra, then a behaviour-cloning MLP is trained on exactly the frames calibra
landed and its success rate measured in closed loop (rollouts on task variations the
demonstrations never saw, several seeds). Reports Spearman and mean absolute error of predict
against the measured rates, (a) uncalibrated, (b) after `calibrate` fitted on the other defect
types only (leave one defect type out), beside two baselines (episode count only, mean episode
length only), and how often the measured rate falls inside the predicted interval. Writes JSON
and a PNG scatter. Needs the closed-loop extra: pip install 'calibra-robotics[closed-loop]'.

    python experiments/closed_loop/sweep.py --seed 100 --rollouts 30 --out experiments/results/closed_loop.json
    python experiments/closed_loop/sweep.py --quick        # one task, three conditions: the harness end to end
    # a change to calibra's metrics or predictor, tried in minutes against the saved run's rates:
    python experiments/closed_loop/sweep.py --seed 100 --rollouts 30 \
        --measured-from experiments/results/closed_loop.json
"""

import argparse
import json
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parents[1]))
sys.path.insert(0, str(HERE.parent))
sys.path.insert(0, str(HERE))

import _metaworld  # noqa: E402
from _report import emit, machine, params  # noqa: E402

from calibra.reports.profile import CONTROL_MODES  # noqa: E402

TASKS = ("reach-v3", "push-v3", "button-press-topdown-v3")
# (defect type, severity label, how): corrupt = calibra.synth.corrupt.Corruption fields
SEVERITIES = {
    "drop_frames": [0.1, 0.3, 0.6],
    "inject_spikes": [0.05, 0.15, 0.3],
    "add_jitter_ms": [3.0, 10.0, 30.0],
    "freeze_joint": [0.3, 0.6, 0.9],  # the fraction of each episode, from its end, the hand's x is frozen for
    "action_bias": [0.25, 0.5, 1.0],  # in standard deviations of each action dimension
    "add_latency": [2, 5, 10],  # frames the state arrives late
    "failed_demos": [0.25, 0.5, 0.75],  # share of demonstrations that are failed attempts
    "fewer_demos": [20, 10, 5],  # demonstrations kept
}
CORRUPT = ("drop_frames", "inject_spikes", "add_jitter_ms", "freeze_joint")  # calibra corrupt's own defects
QUICK = [("clean", None), ("action_bias", 1.0), ("failed_demos", 0.75)]


def conditions(quick: bool) -> list[tuple[str, float | None]]:
    if quick:
        return QUICK
    return [("clean", None)] + [(kind, s) for kind, levels in SEVERITIES.items() for s in levels]


def build(kind: str, severity, clean_root: Path, demos: list, failed: list, out: Path, workspace: Path) -> Path:
    """The condition's dataset: a calibra corrupt copy of the clean recording, or a recording of
    its own (failed attempts mixed in, fewer demonstrations)."""
    from calibra.corruption import corrupt
    from calibra.synth.corrupt import Corruption
    from calibra.synth.lerobot_writer import LeRobotV21Writer

    if kind == "clean":
        return clean_root
    if kind in ("failed_demos", "fewer_demos"):
        if kind == "failed_demos":
            k = int(round(severity * len(demos)))
            chosen = demos[:len(demos) - k] + failed[:k]
        else:
            chosen = demos[:int(severity)]
        writer = LeRobotV21Writer(out, demos[0].timestamp[1] ** -1 if len(demos[0].timestamp) > 1 else 80.0,
                                  chosen[0].action.shape[1], state_dim=chosen[0].state.shape[1],
                                  robot_type="metaworld_sawyer")
        for i, ep in enumerate(chosen):
            ep = type(ep)(i, ep.task, ep.timestamp, ep.action, ep.state, detail=ep.detail)
            writer.add(ep)
        writer.close()
        return out
    fields = {"freeze_joint": {"freeze_joint": 0, "freeze_fraction": severity}}.get(kind, {kind: severity})
    corrupt(str(clean_root), Corruption(seed=7, **fields), out=out, workspace=workspace)
    return out


def measure(root: Path, workspace: Path, task: str, seeds: list[int], rollouts: int, hidden, epochs: int,
            policy: str | None, control_mode: str | None, measured: list[float] | None = None) -> dict:
    """calibra's prediction of the dataset (for ``policy``'s family, and for no family, its actions
    read as ``control_mode`` commands, or as calibra reads them from the frames where None), and
    the success rate of BC policies trained on it;
    ``measured``: those rates, taken from a saved run of the same seed instead (no training, no
    rollouts)."""
    import _bc

    import calibra

    with calibra.open(str(root), workspace=workspace) as ds:
        prediction = ds.predict(policy=policy, control_mode=control_mode)
        unnamed = ds.predict(control_mode=control_mode) if policy is not None else prediction
        lengths = ds.sql("SELECT n_frames FROM episodes")["n_frames"].to_numpy()
        read = ds.info.get("control_mode_read")
        frames = None if measured is not None else ds.sql(
            "SELECT state, action FROM steps ORDER BY episode_index, frame_index")
    if measured is not None:
        rates = list(measured)
    else:
        states = np.array(frames["state"].to_list(), dtype=np.float64)
        actions = np.array(frames["action"].to_list(), dtype=np.float64)
        rates = []
        for seed in seeds:
            act = _bc.train(states, actions, seed, hidden, epochs)
            rates.append(_metaworld.rollouts(task, act, rollouts, seed))
    return {"predicted": prediction["predicted"], "interval": prediction["interval"],
            "control_mode": prediction["control_mode"], "control_mode_read": read and read["mode"],
            "predicted_without_family": unnamed["predicted"],
            "features": prediction["features"], "top_penalties": [p["feature"] for p in prediction["penalties"][:3]],
            "penalised_values": {p["feature"]: p["value"] for p in prediction["penalties"]},
            "n_episodes": int(len(lengths)), "mean_length": float(lengths.mean()), "measured_by_seed": rates,
            "measured": float(np.mean(rates))}


def _spearman(x, y):
    from scipy.stats import spearmanr

    if len(set(np.round(x, 9))) < 2 or len(set(np.round(y, 9))) < 2:
        return None
    return round(float(spearmanr(x, y).statistic), 3)


def _loo_linear(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Leave-one-out predictions of y from one feature by a straight line (a baseline's MAE)."""
    out = np.empty(len(y))
    for i in range(len(y)):
        keep = np.arange(len(y)) != i
        slope, intercept = np.polyfit(x[keep], y[keep], 1) if len(set(x[keep])) > 1 else (0.0, y[keep].mean())
        out[i] = np.clip(slope * x[i] + intercept, 0, 1)
    return out


def leave_one_type_out(rows: list[dict], policy: str | None, control_mode: str | None,
                       same_task: bool = False) -> tuple[list[float | None], list[list[float] | None], str | None]:
    """Each condition predicted after calibrate fitted on the other defect types' outcomes (a clean
    condition: on every other condition); ``same_task``: on those of its own task only, as a lab
    calibrates on its own robot and task's history."""
    from calibra.project import outcomes as outcome_store
    from calibra.reports.calibrate import MIN_OUTCOMES, calibrate
    from calibra.reports.predict import estimate

    kinds = sorted({r["defect"] for r in rows if r["defect"] != "clean"})
    groups = sorted({r["task"] for r in rows}) if same_task else [None]
    folds = [[i for i, r in enumerate(rows) if r["defect"] == kind and task in (None, r["task"])]
             for kind in kinds for task in groups]
    folds = [f for f in folds if f] + [[i] for i, r in enumerate(rows) if r["defect"] == "clean"]
    predicted: list = [None] * len(rows)
    intervals: list = [None] * len(rows)
    for held in folds:
        others = [r for i, r in enumerate(rows) if i not in held
                  and (not same_task or r["task"] == rows[held[0]]["task"])]
        if len(others) < MIN_OUTCOMES:
            return predicted, intervals, (f"{len(others)} conditions outside a defect type: calibrate needs "
                                          f"{MIN_OUTCOMES}")
        home = Path(tempfile.mkdtemp(prefix="calibra-lodo-"))
        try:
            for r in others:
                outcome_store.record(home, {"dataset": r["name"], "source": r["name"], "fingerprint": None,
                                            "policy": policy, "measured": r["measured"], "predicted": r["predicted"],
                                            "predictor_version": "heuristic-1", "features": r["features"],
                                            "control_mode": r.get("control_mode", control_mode),
                                            "note": "closed loop"})
            calibrate(home, policy)
            for i in held:
                e = estimate(rows[i]["features"], home, policy,
                             control_mode=rows[i].get("control_mode", control_mode))
                predicted[i], intervals[i] = e["predicted"], e["interval"]
        finally:
            shutil.rmtree(home, ignore_errors=True)
    return predicted, intervals, None


def calibrate_rows(rows: list[dict], policy: str | None, control_mode: str | None) -> tuple[list, list, str | None]:
    """Each row's calibrated prediction, fitted on the other defect types of every task and of its
    own task only (``predicted_calibrated``, ``interval_calibrated``, ``predicted_calibrated_on_task``);
    returns the first, its intervals, and why calibration was skipped (None when it ran)."""
    calibrated, intervals, why_not = leave_one_type_out(rows, policy, control_mode)
    on_task = leave_one_type_out(rows, policy, control_mode, same_task=True)[0]
    for r, c, ci, t in zip(rows, calibrated, intervals, on_task, strict=True):
        r["predicted_calibrated"], r["interval_calibrated"], r["predicted_calibrated_on_task"] = c, ci, t
    return calibrated, intervals, why_not


def summarise(rows: list[dict], calibrated, cal_intervals) -> dict:
    y = np.array([r["measured"] for r in rows])
    p = np.array([r["predicted"] for r in rows])
    inside = [lo <= m <= hi for (lo, hi), m in zip((r["interval"] for r in rows), y, strict=True)]
    out = {"n_conditions": len(rows),
           "uncalibrated": {"spearman": _spearman(p, y), "mae": round(float(np.mean(np.abs(p - y))), 3),
                            "inside_interval": round(float(np.mean(inside)), 3)}}
    if all(r.get("predicted_without_family") is not None for r in rows):
        q = np.array([r["predicted_without_family"] for r in rows])
        out["uncalibrated_without_family"] = {"spearman": _spearman(q, y),
                                              "mae": round(float(np.mean(np.abs(q - y))), 3)}
    if all(c is not None for c in calibrated):
        c = np.array(calibrated)
        inside_c = [lo <= m <= hi for (lo, hi), m in zip(cal_intervals, y, strict=True)]
        out["calibrated_leave_one_type_out"] = {"spearman": _spearman(c, y),
                                                "mae": round(float(np.mean(np.abs(c - y))), 3),
                                                "inside_interval": round(float(np.mean(inside_c)), 3)}
    for name, key in (("episode_count_only", "n_episodes"), ("mean_length_only", "mean_length")):
        x = np.array([r[key] for r in rows], dtype=np.float64)
        out[name] = {"spearman": _spearman(x, y), "mae_leave_one_out_line": round(float(np.mean(
            np.abs(_loo_linear(x, y) - y))), 3) if len(rows) > 2 else None}
    # Within one task (the figure to beat is within one dataset's corruption severities): the clean
    # condition and calibra corrupt's defects, then every condition of the task.
    tasks = sorted({r["task"] for r in rows})
    for label, kinds in (("corrupt_severities", ("clean", *CORRUPT)), ("all_conditions", None)):
        of_task = {task: [r for r in rows if r["task"] == task and (kinds is None or r["defect"] in kinds)]
                   for task in tasks}
        for which, key in (("uncalibrated", "predicted"), ("calibrated", "predicted_calibrated"),
                           ("calibrated_on_the_task", "predicted_calibrated_on_task"),
                           ("uncalibrated_without_family", "predicted_without_family")):
            found = {task: _spearman(np.array([r[key] for r in mine]), np.array([r["measured"] for r in mine]))
                     for task, mine in of_task.items() if len(mine) > 2 and all(r.get(key) is not None for r in mine)}
            if found:
                out[f"spearman_within_task_{label}_{which}"] = found
        # The ceiling any predictor meets on these conditions: how well one seed's measured rates
        # rank the mean of the other seeds' (the measurement's own noise, at the run's rollouts a seed).
        out[f"spearman_within_task_{label}_one_seed_against_the_others"] = {
            task: _spearman(np.array([r["measured_by_seed"][0] for r in mine]),
                            np.array([np.mean(r["measured_by_seed"][1:]) for r in mine]))
            for task, mine in of_task.items() if len(mine) > 2 and all(len(r["measured_by_seed"]) > 1 for r in mine)}
    return out


def scatter(rows: list[dict], calibrated, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    kinds = sorted({r["defect"] for r in rows})
    colours = {k: plt.cm.tab10(i % 10) for i, k in enumerate(kinds)}
    panels = [("uncalibrated", [r["predicted"] for r in rows])]
    if all(c is not None for c in calibrated):
        panels.append(("calibrated, leave one defect type out", calibrated))
    fig, axes = plt.subplots(1, len(panels), figsize=(6 * len(panels), 5.5), squeeze=False)
    for ax, (title, pred) in zip(axes[0], panels, strict=True):
        for k in kinds:
            idx = [i for i, r in enumerate(rows) if r["defect"] == k]
            ax.scatter([pred[i] for i in idx], [rows[i]["measured"] for i in idx], label=k, color=colours[k], s=28)
        ax.plot([0, 1], [0, 1], color="grey", lw=0.8, ls="--")
        ax.set(xlim=(0, 1), ylim=(0, 1), xlabel="calibra predict", ylabel="measured success (closed loop)",
               title=title)
    axes[0][-1].legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _packages() -> dict[str, str | None]:
    """The versions that decide the measured rates: a new simulator, learner or numpy may move them
    at the same seed (the rates of two runs compare only where these agree)."""
    from importlib.metadata import PackageNotFoundError, version

    out = {}
    for name in ("metaworld", "mujoco", "gymnasium", "scikit-learn", "numpy"):
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            out[name] = None
    return out


def _saved_rates(args) -> dict[str, list[float]]:
    """Condition name -> measured rates by seed, from a saved run made with the same recording
    and measuring parameters (anything else would pair rates with other datasets)."""
    report = json.loads(args.measured_from.read_text())
    same = ("seed", "demos", "seeds", "rollouts", "quick", "tasks")
    differ = [k for k in same if report["params"].get(k) != getattr(args, k)]
    saved, now = report.get("packages") or {}, _packages()  # runs before the field held none
    differ += [f"{k} ({saved[k]} there, {now.get(k)} here)" for k in saved if saved[k] != now.get(k)]
    if differ:
        sys.exit(f"{args.measured_from}: made with other {', '.join(differ)}; its rates are not this run's")
    return {r["name"]: r["measured_by_seed"] for r in report["conditions"]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="one task, three conditions, one seed, 5 rollouts")
    ap.add_argument("--tasks", nargs="*", default=None)
    ap.add_argument("--demos", type=int, default=40)
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--rollouts", type=int, default=20)
    ap.add_argument("--policy", default="bc", help="the family calibra predicts for (default bc: single-step "
                                                    "behaviour cloning, the policy this sweep trains); 'none' for none")
    ap.add_argument("--control-mode", choices=[*CONTROL_MODES, "read"], default=_metaworld.CONTROL_MODE,
                    help="how calibra reads the actions (default velocity: Metaworld's actions move the "
                         "end effector's mocap target by a delta each step); read: as calibra reads the "
                         "mode from each condition's frames, what a user who passes no --control-mode gets")
    ap.add_argument("--seed", type=int, default=0, help="first seed: the demonstrations, training and rollouts all "
                                                        "draw from it, so another value is a fresh sweep")
    ap.add_argument("--out", type=Path, help="also write the JSON here (and the PNG beside it)")
    ap.add_argument("--from-json", type=Path, help="redo the calibration, summary and PNG of a saved run's "
                                                   "measurements (no simulation)")
    ap.add_argument("--measured-from", type=Path,
                    help="record, land and predict every condition again, but take the success rates from this "
                         "saved run instead of training and rolling out: with the same --seed, --demos, --seeds "
                         "and --rollouts the recordings, hence the rates, are the same. For trying a change to "
                         "calibra's metrics or predictor in minutes; the figures to report come from a full run")
    args = ap.parse_args()
    if args.from_json:  # the measurements kept; the calibration and everything after it done again
        report = json.loads(args.from_json.read_text())
        rows = report["conditions"]
        policy = report["params"].get("policy")  # runs before --policy predicted for no family
        policy = None if policy in (None, "none") else policy
        mode = report["params"].get("control_mode", "position")  # runs before the flag scored as position
        mode = None if mode == "read" else mode  # each row holds the mode read from its frames
        calibrated, cal_intervals, report["calibration_skipped"] = calibrate_rows(rows, policy, mode)
        report["summary"] = summarise(rows, calibrated, cal_intervals)
        png = (args.out or args.from_json).with_suffix(".png")
        scatter(rows, calibrated, png)
        report["scatter_png"] = str(png)
        emit(report, args.out or args.from_json)
        return

    policy = None if args.policy == "none" else args.policy
    mode = None if args.control_mode == "read" else args.control_mode  # None: calibra reads it from the frames
    saved = _saved_rates(args) if args.measured_from else None
    tasks = args.tasks or (TASKS[:1] if args.quick else TASKS)
    demos_n, seeds, rollouts = (12, 1, 5) if args.quick else (args.demos, args.seeds, args.rollouts)
    hidden, epochs = ((64, 64), 60) if args.quick else ((128, 128), 100)
    scratch = Path(tempfile.mkdtemp(prefix="calibra-closed-loop-"))
    workspace = scratch / "ws"
    started = time.perf_counter()
    rows = []
    try:
        for task in tasks:
            from calibra.synth.lerobot_writer import LeRobotV21Writer

            demos = _metaworld.record(task, demos_n, seed=args.seed)
            failed = _metaworld.record(task, demos_n, seed=args.seed + 1, failed=True)
            clean = scratch / f"{task}-clean"
            writer = LeRobotV21Writer(clean, _metaworld.FPS, demos[0].action.shape[1],
                                      state_dim=demos[0].state.shape[1], robot_type="metaworld_sawyer")
            for ep in demos:
                writer.add(ep)
            writer.close()
            for kind, severity in conditions(args.quick):
                name = f"{task}:{kind}" + ("" if severity is None else f"={severity:g}")
                root = build(kind, severity, clean, demos, failed, scratch / name.replace(":", "-"), workspace)
                took = time.perf_counter()
                row = {"name": name, "task": task, "defect": kind, "severity": severity,
                       **measure(root, workspace, task, list(range(args.seed, args.seed + seeds)), rollouts,
                                 hidden, epochs, policy, mode, None if saved is None else saved[name])}
                row["seconds"] = round(time.perf_counter() - took, 1)
                rows.append(row)
                print(f"{name}: predicted {row['predicted']:.2f}, measured {row['measured']:.2f} "
                      f"({row['seconds']} s)", file=sys.stderr, flush=True)
        calibrated, cal_intervals, why_not = calibrate_rows(rows, policy, mode)
        report = {"params": params(args), "machine": machine(), "packages": _packages(), "tasks": list(tasks),
                  "demos_per_condition": demos_n, "seeds": seeds, "rollouts_per_seed": rollouts,
                  "policy": f"behaviour cloning, MLP {hidden}, {epochs} epochs (scikit-learn)",
                  "summary": summarise(rows, calibrated, cal_intervals), "calibration_skipped": why_not,
                  "wall_s": round(time.perf_counter() - started, 1),
                  "conditions": rows}
        if args.out:
            scatter(rows, calibrated, args.out.with_suffix(".png"))
            report["scatter_png"] = str(args.out.with_suffix(".png"))
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    emit(report, args.out)


if __name__ == "__main__":
    main()
