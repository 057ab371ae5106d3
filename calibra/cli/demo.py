"""calibra demo: build the demo dataset, audit it, and show which planted defects were flagged."""

import time
from pathlib import Path
from typing import Annotated

import typer
from rich.table import Table

from calibra.cli import common, render
from calibra.dataset import open_dataset
from calibra.reports.planted import planted_recall
from calibra.synth.demo import build_demo


@common.handle_errors
def demo(
    episodes: Annotated[int, typer.Option(min=2, help="Number of episodes.")] = 60,
    frames: Annotated[int, typer.Option(min=20, help="Mean frames per episode.")] = 250,
    dim: Annotated[int, typer.Option(min=2, help="Action/state width (last is the gripper).")] = 7,
    fps: Annotated[float, typer.Option(min=1.0, help="Control rate.")] = 50.0,
    seed: Annotated[int, typer.Option(help="Random seed.")] = 0,
    image_bytes: Annotated[int, typer.Option(min=0, help="Embedded image bytes per frame.")] = 0,
    out: Annotated[Path | None, typer.Option(help="Write the dataset here instead of the workspace.")] = None,
    json_out: common.JsonFlag = False,
    workspace: common.Workspace = None,
) -> None:
    """Generate the demo dataset (a simulated 7-DoF arm at 50 Hz with planted defects) and audit it.

    Example: calibra demo --episodes 200 --json
    """
    started = time.perf_counter()
    with common.progress(not json_out) as step:
        step("simulating the demo dataset")
        root = build_demo(workspace, episodes, frames, dim, fps, seed, image_bytes, out)
        ds = open_dataset(root, workspace, on_step=step)
        report = ds.audit()
        report["planted_defects"] = planted_recall(ds.con, root)
        ds.close()
    report["elapsed_s"] = time.perf_counter() - started
    if json_out:
        common.print_json(report)
        return
    render.print_audit(common.out, report)
    t = Table(title="Planted defects and the flags that name them", title_justify="left")
    for col in ("defect", "episodes", "flagged", "by"):
        t.add_column(col)
    for row in report["planted_defects"]:
        t.add_row(row["defect"], str(row["planted"]), str(row["flagged"]), row["flagged_by"] or "—")
    common.out.print(t)
    common.out.print(f"[dim]demo dataset: {root}[/]")
