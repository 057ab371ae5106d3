"""calibra cure DATASET --out DIR: smooth, resample and trim every episode into a new dataset."""

from pathlib import Path
from typing import Annotated

import typer

from calibra.cli import common, render
from calibra.reports.side_by_side import before_after
from calibra.transforms import cure as remedies
from calibra.transforms.cure_dataset import FORMATS, MEANT, CureOptions
from calibra.transforms.cure_dataset import cure as run_cure


def _meant(rows: list[dict], chosen: list[str]) -> list[dict]:
    """The metrics the chosen remedies are meant to move, then any other that left its interval."""
    meant = [m for r in chosen for m in MEANT[r]]
    first = [r for m in meant for r in rows if r["metric"] == m]
    return first + [r for r in rows if r["metric"] not in meant and r["against_interval"] in ("worse", "outside")]


@common.handle_errors
@common.dataset_options()
def cure(
    dataset: common.Source,
    out: Annotated[Path, typer.Option("--out", "-o", help="The cured dataset's folder (new or empty).")],
    remedy: Annotated[str, typer.Option(
        "--remedy", help="Any of smooth, interpolate, trim, comma-separated (applied in that order).")]
        = ",".join(remedies.REMEDIES),
    window: Annotated[int | None, typer.Option(
        "--window", help=f"smooth: the Savitzky-Golay window in frames, odd (default {remedies.WINDOW_S} s of "
                         "frames at the episode's rate, e.g. 7 at 30 Hz).")] = None,
    order: Annotated[int, typer.Option("--order", min=1, help="smooth: the polynomial order.")] = remedies.ORDER,
    every_frame: Annotated[bool, typer.Option(
        "--smooth-every-frame", help="smooth: replace every frame by the fit, not only the spikes.")] = False,
    spike_mads: Annotated[float, typer.Option(
        "--spike-mads", min=1.0,
        help="smooth: a spike is this many robust deviations of the frame-to-frame steps off its "
             "neighbours (and 5% of the dimension's range).")]
        = remedies.SPIKE_MADS,
    hz: Annotated[float | None, typer.Option(
        "--hz", help="interpolate: the grid's rate (default: each episode's declared rate).")] = None,
    interpolant: Annotated[str, typer.Option(
        "--interpolant", help=f"interpolate: {', '.join(remedies.INTERPOLANTS)} for the joints.")] = "linear",
    quat_dims: Annotated[str | None, typer.Option(
        "--quat-dims", help="interpolate: first action dimension of each quaternion block, SLERPed (e.g. 3).")]
        = None,
    trim_threshold: Annotated[float, typer.Option(
        "--trim-threshold", min=0.0, max=1.0,
        help="trim: static means slower than this fraction of the episode's 90th-percentile speed.")]
        = remedies.TRIM_THRESHOLD,
    min_length: Annotated[int, typer.Option(
        "--min-length", min=2, help="trim: never keep fewer frames than this.")] = remedies.MIN_LENGTH,
    out_format: Annotated[str, typer.Option(
        "--out-format", help="lerobot (v3.0, audited against the source) or npz (actions, states, "
                             "timestamps per episode).")] = "lerobot",
    json_out: common.JsonFlag = False,
    src: common.SourceArgs | None = None,
) -> None:
    """Repair each episode's motion and clock into a new dataset: smooth removes spikes with a
    Savitzky-Golay fit per action and state dimension (grippers left alone, angles unwrapped),
    interpolate resamples onto a uniform grid at the declared rate (dropped frames filled, jitter
    gone; grippers held, quaternions SLERPed), trim cuts static starts and ends. Writes
    cure_manifest.json, audits the output and prints each metric meant to move, before and after,
    against the source's 95% interval. The source is never modified.

    Example: calibra cure ../shared/data/lerobot_v30_piper_act_grape --out grape_cured
    """
    if out_format not in FORMATS:
        raise typer.BadParameter(f"'{out_format}' is not one of {', '.join(FORMATS)}", param_hint="--out-format")
    if interpolant not in remedies.INTERPOLANTS:
        raise typer.BadParameter(f"'{interpolant}' is not one of {', '.join(remedies.INTERPOLANTS)}",
                                 param_hint="--interpolant")
    chosen = [r.strip() for r in remedy.split(",") if r.strip()]
    bad = [r for r in chosen if r not in remedies.REMEDIES]
    if bad or not chosen:
        raise typer.BadParameter(f"'{remedy}': choose from {', '.join(remedies.REMEDIES)}", param_hint="--remedy")
    chosen = [r for r in remedies.REMEDIES if r in chosen]
    options = CureOptions(remedies=chosen, window=window, order=order, smooth_every_frame=every_frame,
                          spike_mads=spike_mads, hz=hz, interpolant=interpolant,
                          quat_dims=common.parse_dims(quat_dims, "--quat-dims") or [],
                          trim_threshold=trim_threshold, min_length=min_length)
    with common.opened(dataset, src, quiet=json_out) as ds, common.progress(not json_out) as step:
        result = run_cure(ds, out, options, out_format, lambda done, total: step("curing", done, total))
        if out_format == "lerobot":
            with common.opened(str(out), common.SourceArgs(src.workspace), quiet=True) as new:
                result["metrics"] = before_after(ds, new)
    if json_out:
        common.print_json(result)
        return
    n_eps = len(result["per_episode"])
    common.out.print(f"cured {n_eps} episodes ({', '.join(chosen)}): {result['frames_before']} frames -> "
                     f"{result['frames_after']}; {len(result['episodes_skipped'])} skipped (missing values)",
                     highlight=False)
    for key, why in result["features_dropped"].items():
        common.out.print(f"feature {key} dropped: {why}", highlight=False)
    if "metrics" in result:
        rows = [[r["metric"], render.fmt(r["before"]), f"[{render.fmt(r['ci_low'])}, {render.fmt(r['ci_high'])}]",
                 render.fmt(r["after"]), r["against_interval"] or "-"] for r in _meant(result["metrics"], chosen)]
        common.print_table(["metric", "before", "source 95% interval", "after", "after vs interval"], rows,
                           title="The metrics the remedies are meant to move (and any other that left its interval)")
    common.out.print(f"written to {out} (per-episode frames, trims and spikes in {out}/cure_manifest.json)",
                     highlight=False)
