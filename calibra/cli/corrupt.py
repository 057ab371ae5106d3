"""calibra corrupt DATASET: plant defects in a copy, audit both, show which metrics react."""

from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table
from rich.text import Text

from calibra.cli import common, render
from calibra.corruption import corrupt as run_corrupt
from calibra.exit_codes import ExitCode
from calibra.synth.corrupt import Corruption


@common.handle_errors
@common.dataset_options()
def corrupt(
    dataset: common.Source,
    drop_frames: Annotated[float, typer.Option(min=0.0, max=0.9, help="Fraction of frames to drop.")] = 0.0,
    inject_spikes: Annotated[float, typer.Option(min=0.0, max=0.5, help="Fraction of frames to spike.")] = 0.0,
    add_jitter_ms: Annotated[float, typer.Option(min=0.0, help="Timestamp noise std, ms.")] = 0.0,
    freeze_joint: Annotated[int | None, typer.Option(min=0, help="State dimension to freeze.")] = None,
    freeze_fraction: Annotated[float, typer.Option(min=0.0, max=1.0,
                                                   help="Share of each episode, from the end, frozen.")] = 0.7,
    action_noise: Annotated[float, typer.Option(min=0.0, help="Action noise, in std of each dimension.")] = 0.0,
    action_bias: Annotated[float, typer.Option(help="Constant action offset, in std of each dimension.")] = 0.0,
    add_latency: Annotated[int, typer.Option(min=0, help="Frames the state arrives late (observation lag).")] = 0,
    rate_factor: Annotated[float, typer.Option(min=0.05, help="The clock runs this many times faster.")] = 1.0,
    out: Annotated[Path | None, typer.Option(help="Folder for the corrupted copy.")] = None,
    seed: Annotated[int, typer.Option(help="Random seed.")] = 0,
    json_out: common.JsonFlag = False,
    src: common.SourceArgs | None = None,
) -> None:
    """Write a corrupted copy of a dataset, audit both, and print Original / Corrupted / Δ and
    whether each metric reacted (moved in its worse direction by more than its 95% interval).
    Exit 0 when every metric meant for a planted defect reacted, 1 when one did not. Give at
    least one defect. A source in another format (HDF5, RLDS, MCAP) is exported as LeRobot first
    and the copy is compared with that export.

    Example: calibra corrupt ../shared/data/lerobot_v21_unitree_g1_inspire --drop-frames 0.1
    --inject-spikes 0.05 --add-jitter-ms 50 --freeze-joint 3
    """
    c = Corruption(drop_frames, inject_spikes, add_jitter_ms, freeze_joint, freeze_fraction, seed, action_noise,
                   action_bias, add_latency, rate_factor)
    with common.progress(not json_out) as step:
        result = run_corrupt(dataset, c, out, src.workspace, on_step=step, source_options=src.options,
                             action_key=src.action_key, state_key=src.state_key)
    if json_out:
        common.print_json(result)
    else:
        t = Table(title="Metric reaction to the planted defects (★ meant for one of them)", title_justify="left")
        for col, justify in (("metric", "left"), ("original", "right"), ("corrupted", "right"),
                             ("Δ", "right"), ("interval", "right"), ("reacted", "center")):
            t.add_column(col, justify=justify, no_wrap=col == "metric")
        for r in result["metrics"]:
            star = "★ " if r["intended_for"] else "  "
            if r["reacted"] is None:
                mark = Text("n/a", style="dim")
            elif r["reacted"]:
                mark = Text("yes", style="bold green" if r["intended_for"] else "yellow")
            else:
                mark = Text("·")
            t.add_row(star + r["metric"], render.fmt(r["original"]), render.fmt(r["corrupted"]),
                      render.fmt(r["delta"]), render.fmt(r["interval_width"]), mark)
        common.out.print(t)
        for defect, checks in result["intended"].items():
            common.out.print(f"{defect}: " + ", ".join(f"{m} {v}" for m, v in checks.items()))
        common.out.print(f"[dim]corrupted copy: {result['corrupted']}[/]")
    raise typer.Exit(ExitCode.OK if result["all_reacted"] else ExitCode.WARN)
